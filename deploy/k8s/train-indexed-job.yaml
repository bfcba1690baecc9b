# deploy/k8s/train-indexed-job.yaml: the Slurm sweep as a Kubernetes
# Indexed Job. Pod i trains the i-th spec file (sorted) with
# `pendulumd train` and imports the model with `pendulumctl import`; it runs
# deploy/slurm/train-array.sh itself, which takes its index from
# JOB_COMPLETION_INDEX (set by Kubernetes for Indexed Jobs).
#
#   kubectl create configmap pendulumd-sweep-task --from-file=deploy/slurm/train-array.sh
#   kubectl create configmap pendulumd-sweep-specs --from-file=sweep/    # the *.json specs
#   kubectl create secret generic pendulumd-token --from-file=token=/path/to/token
#   # set completions/parallelism to the number of spec files, then:
#   kubectl apply -f deploy/k8s/train-indexed-job.yaml
#   kubectl wait --for=condition=complete job/pendulumd-sweep --timeout=24h
#
# The image is the one built from deploy/Dockerfile (it has pendulumd,
# pendulumctl and bash). Models and checkpoints go to an emptyDir: a pod
# that is retried starts its training again; mount a PersistentVolumeClaim
# at /work instead to resume from checkpoints across retries.
apiVersion: batch/v1
kind: Job
metadata:
  name: pendulumd-sweep
  labels:
    app.kubernetes.io/name: pendulumd-sweep
spec:
  completionMode: Indexed
  completions: 4 # = number of spec files
  parallelism: 4 # pods at once
  backoffLimitPerIndex: 2 # retries of one spec; the others go on
  maxFailedIndexes: 10
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels:
        app.kubernetes.io/name: pendulumd-sweep
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: train
          image: registry.lab.example/pendulumd:latest
          command: ["bash", "/opt/sweep/train-array.sh", "/specs"]
          env:
            - name: PENDULUMD_URL
              value: http://pendulumd.pendulumd.svc.cluster.local:8080
            - name: PENDULUMD_TOKEN
              valueFrom:
                secretKeyRef:
                  name: pendulumd-token
                  key: token
            - name: SWEEP_NAME
              value: sweep1
            - name: OUT_DIR
              value: /work
            - name: SLURM_CPUS_PER_TASK # train-array.sh's BLAS thread count
              value: "1"
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              cpu: "1"
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: task
              mountPath: /opt/sweep
              readOnly: true
            - name: specs
              mountPath: /specs
              readOnly: true
            - name: work
              mountPath: /work
      volumes:
        - name: task
          configMap:
            name: pendulumd-sweep-task
        - name: specs
          configMap:
            name: pendulumd-sweep-specs
        - name: work
          emptyDir: {}
