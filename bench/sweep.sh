#!/bin/sh
# bench/sweep.sh BUILD_DIR: the sweep section of `make bench`: a 30 x 30
# grid over y0.theta and params.k1 in one POST /v1/sweeps through the real
# daemon against a solve_ivp RK45 loop over the same runs, each run's final
# state checked against DOP853 at 1e-12 (bench/sweep_bench.py). About 1-2
# minutes. Exit status: non-zero when something fails to run (not when a
# target is missed: that prints MISSED).
set -u
[ $# -eq 1 ] || { echo "usage: sh bench/sweep.sh BUILD_DIR" >&2; exit 2; }
OPENBLAS_NUM_THREADS=1
export OPENBLAS_NUM_THREADS
exec /usr/bin/python3 "$(dirname "$0")/sweep_bench.py" "$1"
