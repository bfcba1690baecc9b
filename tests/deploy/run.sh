#!/bin/sh
# tests/deploy/run.sh BUILD_DIR: what of deploy/ can run on this machine.
#   - the Slurm array script's per-task body, run locally with
#     SLURM_ARRAY_TASK_ID (and JOB_COMPLETION_INDEX, as the Kubernetes
#     Indexed Job runs it) against a real daemon: the model is trained with
#     `pendulumd train`, imported with `pendulumctl import`, and a rerun is
#     a no-op; an unreachable daemon keeps the model file for the retry;
#   - `systemd-analyze verify` on the unit, shellcheck on the script, nginx -t
#     on the proxy example, the manifest as YAML: each when the tool is
#     installed, else skipped with a note;
#   - the env example documents exactly the daemon's settings; the
#     Dockerfile's runtime packages exist in Debian.
# Docker cannot run here: the Dockerfile gets static checks only.
# PENDULUMD_TRAINER overrides the binary used for `pendulumd train`.
# Prints "N passed, N failed" last.
set -u
BUILD="$1"
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
DEPLOY="$ROOT/deploy"
TASK="$DEPLOY/slurm/train-array.sh"
TMP=$(mktemp -d)
DPID=
. "$ROOT/tests/ctl/lib.sh"
trap 'stop_daemon; rm -rf "$TMP"' EXIT
trap 'exit 1' INT TERM HUP PIPE
skip() { echo "skip $1: $2"; }
BUILD=$(cd "$BUILD" && pwd)
TRAINER=${PENDULUMD_TRAINER:-$BUILD/pendulumd}

# ---- static checks ------------------------------------------------------------------

if command -v systemd-analyze > /dev/null 2>&1; then
    # verify wants ExecStart's binary to exist: point it at this build
    sed "s|/usr/local/bin/pendulumd|$BUILD/pendulumd|" "$DEPLOY/pendulumd.service" > "$TMP/pendulumd.service"
    if systemd-analyze verify "$TMP/pendulumd.service" > "$TMP/verify" 2>&1 && [ ! -s "$TMP/verify" ]; then
        ok systemd_unit_verifies
    else
        bad systemd_unit_verifies "$(cat "$TMP/verify")"
    fi
    # The daemon's own calls must not be in the deny list: setpriority (the
    # training threads' nice 10), and what serving needs.
    denied=$(sed -n 's/^SystemCallFilter=~//p' "$DEPLOY/pendulumd.service")
    hits=""
    for g in $denied; do
        for call in setpriority accept4 bind listen fsync pwrite64 futex clone3 sched_getaffinity; do
            case "$g" in
            @*) systemd-analyze syscall-filter "$g" 2> /dev/null | grep -qx "    $call" && hits="$hits $g:$call" ;;
            *) [ "$g" = "$call" ] && hits="$hits $call" ;;
            esac
        done
    done
    [ -z "$hits" ] && ok unit_allows_daemon_syscalls || bad unit_allows_daemon_syscalls "denied:$hits"
else
    skip systemd_unit_verifies "systemd-analyze not installed"
fi
missing=""
for k in DynamicUser=yes StateDirectory=pendulumd ProtectSystem=strict NoNewPrivileges=yes Restart=on-failure; do
    grep -q "^$k" "$DEPLOY/pendulumd.service" || missing="$missing $k"
done
[ -z "$missing" ] && ok unit_hardening_present || bad unit_hardening_present "missing:$missing"

"$BUILD/pendulumd" serve --help | grep -o 'PENDULUMD_[A-Z_]*' | sort -u > "$TMP/vars.daemon"
grep -o '^#*PENDULUMD_[A-Z_]*' "$DEPLOY/pendulumd.env.example" | tr -d '#' | sort -u > "$TMP/vars.example"
if cmp -s "$TMP/vars.daemon" "$TMP/vars.example"; then ok env_example_matches_daemon
else bad env_example_matches_daemon "$(diff "$TMP/vars.daemon" "$TMP/vars.example" | tr '\n' ' ')"; fi

if command -v shellcheck > /dev/null 2>&1; then
    shellcheck -s bash "$TASK" > "$TMP/sc" 2>&1 && ok shellcheck_task_script || bad shellcheck_task_script "$(head -c 1500 "$TMP/sc")"
else
    skip shellcheck_task_script "shellcheck not installed"
fi

if command -v nginx > /dev/null 2>&1; then
    printf 'pid %s/nginx.pid;\nerror_log stderr;\nevents {}\nhttp {\n include %s;\n}\n' "$TMP" \
        "$DEPLOY/nginx/pendulumd.conf" > "$TMP/nginx.conf"
    nginx -t -q -c "$TMP/nginx.conf" -p "$TMP" > "$TMP/ng" 2>&1 && ok nginx_config || bad nginx_config "$(cat "$TMP/ng")"
else
    skip nginx_config "nginx not installed"
fi

if /usr/bin/python3 -c 'import yaml' 2> /dev/null; then
    /usr/bin/python3 - "$DEPLOY/k8s/train-indexed-job.yaml" <<'PY' && ok k8s_indexed_job || bad k8s_indexed_job "see above"
import sys, yaml
job = yaml.safe_load(open(sys.argv[1]))
spec = job["spec"]
assert job["kind"] == "Job" and spec["completionMode"] == "Indexed"
c = spec["template"]["spec"]["containers"][0]
assert c["command"][1].endswith("train-array.sh")
assert {e["name"] for e in c["env"]} >= {"PENDULUMD_URL", "PENDULUMD_TOKEN"}
PY
else
    grep -q "completionMode: Indexed" "$DEPLOY/k8s/train-indexed-job.yaml" && grep -q "train-array.sh" "$DEPLOY/k8s/train-indexed-job.yaml" \
        && ok k8s_indexed_job_grep || bad k8s_indexed_job_grep "not an Indexed Job running train-array.sh"
    echo "     (python3-yaml not installed: the manifest was grepped, not parsed)"
fi

D="$DEPLOY/Dockerfile"
grep -q "^FROM debian:bookworm AS build" "$D" && grep -q "^FROM debian:bookworm-slim" "$D" \
    && grep -q "^USER 10001" "$D" && grep -q "^VOLUME" "$D" && grep -q "^HEALTHCHECK" "$D" \
    && grep -q "pendulumctl.*health" "$D" && ok dockerfile_shape || bad dockerfile_shape "stages, USER, VOLUME or HEALTHCHECK missing"
if apt-cache show libc6 > /dev/null 2>&1; then
    pkgs=$(sed -n '/^FROM debian:bookworm-slim/,$p' "$D" | sed -n '/apt-get install/,/rm -rf/p' |
        tr ' \\' '\n\n' | grep -E '^[a-z0-9][a-z0-9.+-]+$' | grep -vE '^(apt-get|install|no|rm|rf|y)$')
    missing=""
    for p in $pkgs; do apt-cache show "$p" > /dev/null 2>&1 || missing="$missing $p"; done
    [ -z "$missing" ] && ok dockerfile_runtime_packages_exist || bad dockerfile_runtime_packages_exist "unknown:$missing"
else
    skip dockerfile_runtime_packages_exist "no apt package lists"
fi

# ---- the Slurm task, locally ---------------------------------------------------------

if ! "$TRAINER" train --help > /dev/null 2>&1; then
    skip slurm_task "$TRAINER has no 'train' subcommand (set PENDULUMD_TRAINER to one that has)"
    summary
    exit $?
fi
start_daemon || { bad daemon_start "see above"; summary; exit 1; }
C="$BUILD/pendulumctl"
mkdir -p "$TMP/sweep1"
for s in a:0.05 b:0.1; do
    printf '{"simulation": {"y0": [0.05, %s, 0, 0], "t_span": [0, 1], "n_points": 21}, "preset": "paper",
 "network": {"hidden_layers": 1, "width": 8},
 "training": {"pretrain_epochs": 100, "physics_epochs": 50, "lbfgs_iterations": 5, "n_collocation": 16, "seed": 1}}\n' \
        "${s#*:}" > "$TMP/sweep1/${s%:*}.json"
done
task() { env PENDULUMD="$TRAINER" PENDULUMCTL="$C" OUT_DIR="$TMP/models" IMPORT_RETRY_S=0 "$@" bash "$TASK" "$TMP/sweep1"; }

expect 0 task SLURM_ARRAY_TASK_ID=1 && grep -q "event=imported task=1 name=sweep1-b" "$TMP/err" \
    && ok slurm_task_trains_and_imports || bad slurm_task_trains_and_imports "$(tail -n 5 "$TMP/err")"
expect 0 "$C" status sweep1-b --json && jcheck 'd["status"] == "succeeded"' && ok imported_model_succeeded || bad imported_model_succeeded "$(cat "$TMP/out")"
# the daemon predicts from the imported file what the file predicts offline
echo '{"t": [0, 0.5]}' | "$TRAINER" predict --model "$TMP/models/sweep1-b.pndmodel" > "$TMP/offline.json" 2> /dev/null
expect 0 "$C" predict sweep1-b --t 0,0.5 --json \
    && jcheck "all(abs(a - b) <= 1e-12 * max(1, abs(b)) for k in d['y'] for a, b in zip(d['y'][k], json.load(open('$TMP/offline.json'))['y'][k]))" \
    && ok imported_model_predicts_as_offline || bad imported_model_predicts_as_offline "$(cat "$TMP/out") vs $(cat "$TMP/offline.json")"
[ -s "$TMP/models/sweep1-b.report.json" ] && [ ! -e "$TMP/models/sweep1-b.ckpt" ] && [ ! -e "$TMP/models/sweep1-b.pndmodel.part" ] \
    && ok task_leaves_model_and_report || bad task_leaves_model_and_report "$(ls "$TMP/models")"
expect 0 task SLURM_ARRAY_TASK_ID=1 && grep -q "event=already_imported" "$TMP/err" && ! grep -q "event=trained" "$TMP/err" \
    && ok rerun_is_a_noop || bad rerun_is_a_noop "$(cat "$TMP/err")"
expect 2 task SLURM_ARRAY_TASK_ID=2 && grep -q "event=no_spec task=2 count=2" "$TMP/err" && ok index_out_of_range_exit_2 || bad index_out_of_range_exit_2 "$(cat "$TMP/err")"

DEAD="http://127.0.0.1:$(free_port)"
expect 3 task JOB_COMPLETION_INDEX=0 PENDULUMD_URL="$DEAD" IMPORT_TRIES=2 && grep -q "event=import_retry task=0 try=1" "$TMP/err" \
    && [ -s "$TMP/models/sweep1-a.pndmodel" ] && ok unreachable_daemon_keeps_model_exit_3 || bad unreachable_daemon_keeps_model_exit_3 "$(tail -n 5 "$TMP/err")"
expect 0 task JOB_COMPLETION_INDEX=0 PENDULUMD_TOKEN= PENDULUMD_TOKEN_FILE="$TMP/token" \
    && grep -q "event=imported task=0 name=sweep1-a" "$TMP/err" && ! grep -q "event=trained" "$TMP/err" \
    && ok retry_imports_without_retraining || bad retry_imports_without_retraining "$(cat "$TMP/err")"
expect 1 env PENDULUMD_TOKEN=wrong-token-wrong-token PENDULUMD="$TRAINER" PENDULUMCTL="$C" OUT_DIR="$TMP/out2" \
    SLURM_ARRAY_TASK_ID=0 bash "$TASK" "$TMP/sweep1" && grep -q "Unauthorized (401)" "$TMP/err" \
    && grep -q "event=import_failed" "$TMP/err" && ok bad_token_fails_without_retry || bad bad_token_fails_without_retry "$(tail -n 4 "$TMP/err")"

# Preemption: SIGTERM to the task (Slurm's --signal=B:TERM, or scancel)
# reaches `pendulumd train`, which checkpoints; the requeued task resumes.
mkdir -p "$TMP/sweep2"
sed 's/"physics_epochs": 50/"physics_epochs": 5000000/' "$TMP/sweep1/a.json" > "$TMP/sweep2/long.json"
preempt() { # run task 0 of sweep2 until training is in its physics phase, then TERM it
    env PENDULUMD="$TRAINER" PENDULUMCTL="$C" OUT_DIR="$TMP/models2" SLURM_ARRAY_TASK_ID=0 \
        bash "$TASK" "$TMP/sweep2" > /dev/null 2> "$TMP/$1.err" &
    tpid=$!
    i=0
    while [ $i -lt 300 ] && ! grep -q "event=progress phase=physics" "$TMP/$1.err"; do sleep 0.1; i=$((i + 1)); done
    kill -TERM "$tpid"
    wait "$tpid"
}
preempt run1
rc=$?
[ "$rc" -eq 1 ] && grep -q "event=checkpoint " "$TMP/run1.err" && grep -q "event=train_failed" "$TMP/run1.err" \
    && [ -s "$TMP/models2/sweep2-long.ckpt" ] && ok preempted_task_checkpoints \
    || bad preempted_task_checkpoints "rc=$rc $(tail -n 3 "$TMP/run1.err")"
preempt run2
first=$(grep -m 1 "event=progress" "$TMP/run2.err")
case "$first" in *phase=physics*) ok requeued_task_resumes ;; *) bad requeued_task_resumes "$first" ;; esac

# DEPLOY.md's backup: sqlite3's online backup while the daemon runs (a
# training job writing checkpoints), then a restore the daemon starts on.
if command -v sqlite3 > /dev/null 2>&1; then
    "$C" train --case case1 --t-end 1 --n-points 21 --hidden-layers 1 --width 8 --pretrain-epochs 5000000 --name busy > /dev/null
    sqlite3 "$DB" ".backup '$TMP/backup.db'" && [ "$(sqlite3 "$TMP/backup.db" 'PRAGMA integrity_check')" = ok ] \
        && ok online_backup_while_running || bad online_backup_while_running "backup failed"
    stop_daemon
    mkdir -p "$TMP/restore" && cp "$TMP/backup.db" "$TMP/restore/pendulumd.db"
    DB="$TMP/restore/pendulumd.db"
    if start_daemon; then
        expect 0 "$C" status sweep1-b --json && jcheck 'd["status"] == "succeeded"' \
            && expect 0 "$C" predict sweep1-b --t 0.5 && ok restored_backup_serves_models || bad restored_backup_serves_models "$(cat "$TMP/err")"
        "$C" cancel busy > /dev/null 2>&1
    else
        bad restored_backup_serves_models "daemon did not start on the backup"
    fi
else
    skip online_backup_while_running "sqlite3 not installed"
fi

stop_daemon
[ "$DRC" = 0 ] && ok daemon_clean_exit || bad daemon_clean_exit "exit $DRC"
summary
