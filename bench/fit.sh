#!/bin/sh
# bench/fit.sh BUILD_DIR: the fit section of `make bench`: the synthetic
# problem of tests/fitref (6 free values, 300 samples over 12 s) fitted by
# fit_solve (BUILD_DIR/bench/fit_bench, built by bench/run.sh) and by
# SciPy's least_squares(method='lm') over solve_ivp, one after the other so
# that they never share the CPU, on the same data from the same start.
# Prints both medians, the speed ratio and PASS/MISSED against >= 100x.
# Then bench/pinnfit_bench.c fits the same data by both routes of
# pendulumd (least squares and the PINN, docs/PINN.md) and prints the
# table of README's "Performance": estimates, errors against the truth,
# stderr / seed spread, the unmeasured v and omega, time, and PASS/MISSED
# against the PINN targets. About 30 s plus the PINN's minute or two. Exit status: non-zero when a program fails (not when the
# target is missed).
set -u
[ $# -eq 1 ] || { echo "usage: sh bench/fit.sh BUILD_DIR" >&2; exit 2; }
BUILD=$1
OUT=$BUILD/bench
PY=/usr/bin/python3
mkdir -p "$OUT"

fail() {
    echo "fit bench: $1 FAILED; its log:" >&2
    tail -n 20 "$2" >&2
    exit 1
}

OPENBLAS_NUM_THREADS=1
export OPENBLAS_NUM_THREADS
$PY bench/fit_scipy.py write "$OUT/fit_problem.txt" 2> "$OUT/fit_scipy.log" ||
    fail "fit_scipy.py write" "$OUT/fit_scipy.log"
echo "running fit_bench (pendulumd) ..."
"$OUT/fit_bench" "$OUT/fit_problem.txt" > "$OUT/fit_c.txt" 2> "$OUT/fit_c.log" ||
    fail fit_bench "$OUT/fit_c.log"
echo "running fit_scipy.py (SciPy) ..."
$PY bench/fit_scipy.py time > "$OUT/fit_scipy.txt" 2>> "$OUT/fit_scipy.log" ||
    fail "fit_scipy.py time" "$OUT/fit_scipy.log"
$PY bench/fit_scipy.py report "$OUT/fit_c.txt" "$OUT/fit_scipy.txt"
echo "running pinnfit_bench (both routes of pendulumd on the same data, the PINN on 2 threads) ..."
"$OUT/pinnfit_bench" "$OUT/fit_problem.txt" "$OUT/fit_routes" 2 2> "$OUT/fit_routes.log" ||
    fail pinnfit_bench "$OUT/fit_routes.log"
$PY bench/fit_scipy.py table "$OUT/fit_routes"
