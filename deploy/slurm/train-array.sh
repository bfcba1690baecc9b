#!/bin/bash
# deploy/slurm/train-array.sh: one PINN training per spec file of a sweep,
# as a Slurm job array; each finished model is imported into the daemon.
#
#   n=$(ls sweep/*.json | wc -l)
#   sbatch --array=0-$((n - 1)) --export=ALL,PENDULUMD_URL=https://pendulumd.lab.example \
#          deploy/slurm/train-array.sh sweep/
#
# Task i trains the i-th spec file of SWEEP_DIR in sorted order, with
# `pendulumd train` on the compute node (no daemon needed there), then
# `pendulumctl import`s the model as SWEEP_NAME-<spec file name>. Safe to
# requeue or rerun: a model the daemon already has is skipped, a model file
# already trained is only imported, and an interrupted training resumes
# from its checkpoint.
#
# The same script runs a Kubernetes Indexed Job (deploy/k8s/): the index
# comes from SLURM_ARRAY_TASK_ID or else JOB_COMPLETION_INDEX.
#
# Environment:
#   PENDULUMD_URL, PENDULUMD_TOKEN  the daemon to import into (pendulumctl reads them;
#                                   keep the token out of the command line)
#   PENDULUMD_TOKEN_FILE  or: a file whose first line is the token (chmod 600)
#   SWEEP_NAME     model name prefix (default: the sweep folder's name)
#   OUT_DIR        models, checkpoints, reports (default: SWEEP_DIR/models)
#   PENDULUMD, PENDULUMCTL  the binaries (default: from PATH)
#   IMPORT_TRIES   attempts when the daemon is unreachable (default 5, 30 s apart)
#
#SBATCH --job-name=pendulumd-sweep
#SBATCH --cpus-per-task=1
#SBATCH --mem=1G
#SBATCH --time=04:00:00
#SBATCH --requeue
#SBATCH --signal=B:TERM@120
#SBATCH --output=pendulumd-sweep-%A_%a.out
set -euo pipefail

SWEEP_DIR=${1:?usage: train-array.sh SWEEP_DIR (a folder of training spec .json files)}
TASK=${SLURM_ARRAY_TASK_ID:-${JOB_COMPLETION_INDEX:?set SLURM_ARRAY_TASK_ID (or JOB_COMPLETION_INDEX)}}
SWEEP_NAME=${SWEEP_NAME:-$(basename "$(cd "$SWEEP_DIR" && pwd)")}
OUT_DIR=${OUT_DIR:-$SWEEP_DIR/models}
PENDULUMD=${PENDULUMD:-pendulumd}
PENDULUMCTL=${PENDULUMCTL:-pendulumctl}
IMPORT_TRIES=${IMPORT_TRIES:-5}
THREADS=${SLURM_CPUS_PER_TASK:-1}

log() { echo "event=$1 task=$TASK ${2:-}" >&2; }

if [ -n "${PENDULUMD_TOKEN_FILE:-}" ]; then
    PENDULUMD_TOKEN=$(head -n 1 "$PENDULUMD_TOKEN_FILE")
    export PENDULUMD_TOKEN
fi

# The spec of this task: sorted, so that index i means the same file in every task.
# -L: a Kubernetes ConfigMap volume holds its files as symlinks
mapfile -t specs < <(find -L "$SWEEP_DIR" -maxdepth 1 -name '*.json' -type f | LC_ALL=C sort)
if [ "$TASK" -ge "${#specs[@]}" ]; then
    log no_spec "count=${#specs[@]} hint=\"--array=0-$((${#specs[@]} - 1))\""
    exit 2
fi
spec=${specs[$TASK]}
# Model names allow A-Z a-z 0-9 . _ - and 64 characters.
name=$(printf '%s-%s' "$SWEEP_NAME" "$(basename "$spec" .json)" | tr -c 'A-Za-z0-9._-' '-' | cut -c1-64)
model="$OUT_DIR/$name.pndmodel"
mkdir -p "$OUT_DIR"
log start "spec=$spec name=$name"

# Already in the daemon (a rerun after a successful import): nothing to do.
# Exit 1 (not found) is the normal case; 3 (unreachable) is retried at import.
if "$PENDULUMCTL" status "$name" > /dev/null 2>&1; then
    log already_imported "name=$name"
    exit 0
fi

# Train unless an earlier attempt finished the file. SIGTERM (Slurm's
# warning before the time limit, or a preemption) reaches pendulumd, which
# checkpoints; the requeued task resumes from there.
if [ ! -s "$model" ]; then
    resume=()
    [ -s "$OUT_DIR/$name.ckpt" ] && resume=(--resume "$OUT_DIR/$name.ckpt")
    "$PENDULUMD" train "$spec" --out "$model.part" --threads "$THREADS" \
        --checkpoint "$OUT_DIR/$name.ckpt" "${resume[@]}" > "$OUT_DIR/$name.report.json" &
    child=$!
    trap 'kill -TERM "$child" 2> /dev/null' TERM INT
    rc=0
    wait "$child" || rc=$?
    # wait returns early when a trapped signal arrives: wait for the checkpoint
    while kill -0 "$child" 2> /dev/null; do wait "$child" || rc=$?; done
    trap - TERM INT
    if [ "$rc" -ne 0 ]; then
        log train_failed "rc=$rc"
        exit "$rc"
    fi
    mv "$model.part" "$model" # whole or absent: a crash never leaves half a model to import
    rm -f "$OUT_DIR/$name.ckpt"
    log trained "model=$model"
fi

# Import, retrying only while the daemon is unreachable (exit 3); a refusal
# (exit 1: name taken, bad file, bad token) will not change by retrying.
for try in $(seq 1 "$IMPORT_TRIES"); do
    rc=0
    "$PENDULUMCTL" import "$model" --name "$name" || rc=$?
    if [ "$rc" -eq 0 ]; then
        log imported "name=$name"
        exit 0
    fi
    if [ "$rc" -ne 3 ] || [ "$try" -ge "$IMPORT_TRIES" ]; then break; fi
    log import_retry "try=$try"
    sleep "${IMPORT_RETRY_S:-30}"
done
log import_failed "rc=$rc name=$name model=$model"
exit "$rc"
