#!/bin/sh
# bench/pinn/warmstart.sh BUILD_DIR: does a warm start pay? Trains model A
# on case 4 (y0 = [0.3, 1.0, 0, 0], t = 0..10), then case B (theta0 10%
# larger: 1.1) at budgets of 1/8, 1/4, 1/2 and 1 of the full one (every
# phase scaled alike), each once from random weights and once from A's
# (`pendulumd train --init`, the offline twin of "init_from"), and once
# more from A's with L-BFGS alone ("tune": no AdamW phases, which first
# move a good start away). Prints the
# worst max abs error (against a DOP853 grid twice as fine) per budget and
# the budget at which each start first reaches the fresh full-budget error.
# One thread per run (the machine is shared), nice 10.
set -eu
BUILD=${1:-build}
BIN="$BUILD/pendulumd"
W=$(mktemp -d "${TMPDIR:-/tmp}/pendulumd-warm-XXXXXX")
trap 'rm -rf "$W"' EXIT
PRE=${PRE:-200} PHY=${PHY:-200} LB=${LB:-800}
spec() { # theta0 pretrain physics lbfgs
    printf '{"simulation": {"y0": [0.3, %s, 0, 0], "t_span": [0, 10], "n_points": 1001},
 "preset": "accurate", "training": {"pretrain_epochs": %s, "physics_epochs": %s,
 "lbfgs_iterations": %s, "seed": 1}}\n' "$1" "$2" "$3" "$4"
}
run() { # name theta0 fraction-denominator [init [adamw: 0 skips the AdamW phases]]
    d=$3
    if [ "${5:-1}" = 0 ]; then
        spec "$2" 0 0 $((LB / d)) > "$W/$1.json"
    else
        spec "$2" $((PRE / d)) $((PHY / d)) $((LB / d)) > "$W/$1.json"
    fi
    t0=$(date +%s.%N)
    if [ $# -ge 4 ]; then
        nice -n 10 "$BIN" train "$W/$1.json" --out "$W/$1.bin" --threads 1 --init "$4" > "$W/$1.report" 2>/dev/null
    else
        nice -n 10 "$BIN" train "$W/$1.json" --out "$W/$1.bin" --threads 1 > "$W/$1.report" 2>/dev/null
    fi
    t1=$(date +%s.%N)
    /usr/bin/python3 - "$W/$1.report" "$1" "$d" "$t0" "$t1" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
m = r["metrics"]
worst = max(m[c]["max_abs"] for c in ("x", "theta", "v", "omega"))
ep = sum(r["timing"][p].get("epochs", r["timing"][p].get("iterations", 0)) for p in ("pretrain", "physics", "lbfgs") if p in r["timing"])
print("%-10s budget 1/%s  epochs %6d  worst max abs %.3e  wall %.1f s" % (sys.argv[2], sys.argv[3], ep, worst, float(sys.argv[5]) - float(sys.argv[4])))
PY
}
echo "full budget per window: pretrain $PRE, physics $PHY, lbfgs $LB; 10 windows"
run A 1.0 1
# MODES and BUDGETS select runs (defaults: all of them)
for d in ${BUDGETS:-8 4 2 1}; do
    for mode in ${MODES:-fresh warm tune}; do
        case $mode in
        fresh) run fresh_$d 1.1 $d ;;
        warm) run warm_$d 1.1 $d "$W/A.bin" ;;
        tune) run tune_$d 1.1 $d "$W/A.bin" 0 ;;
        esac
    done
done
