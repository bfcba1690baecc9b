#!/bin/sh
# bench/ode.sh BUILD_DIR: the ODE section of `make bench` (issue: our
# solver against GSL odeiv2 and SciPy solve_ivp on the pendulum).
#
# Runs BUILD_DIR/bench/ode_bench and bench/ode_scipy.py over the same
# tolerance sweep, one after the other so that they never share the CPU,
# then bench/ode_report.py joins the two JSON files into the table, the
# ratios and PASS/MISSED per target; then BUILD_DIR/bench/ode_cases.
# Runs on its own from a clean checkout: it installs what it needs
# (tools/deps.sh), builds the core objects (make) and its two programs
# when they are missing or older than their sources (bench/run.sh, which
# builds every bench program first, leaves nothing to do here).
# Outputs and progress logs stay in BUILD_DIR/bench/. About 90 s.
# Exit status: non-zero when a program fails (not when a target is missed).
set -u
[ $# -eq 1 ] || { echo "usage: sh bench/ode.sh BUILD_DIR" >&2; exit 2; }
cd "$(dirname "$0")/.." || exit 1
BUILD=$1
OUT=$BUILD/bench
PY=/usr/bin/python3

sh tools/deps.sh pkg-config libgsl-dev libopenblas-dev python3-scipy python3-numpy || exit 1
make --no-print-directory BUILD="$BUILD" \
    "$BUILD/core/ode.o" "$BUILD/core/rk_tableau.o" "$BUILD/core/pendulum.o" >&2 ||
    { echo "ode bench: building the core objects FAILED" >&2; exit 1; }
mkdir -p "$OUT"
# The flags of bench/run.sh; the programs need only these three modules.
for prog in ode_bench ode_cases; do
    bin=$OUT/$prog
    objs="$BUILD/core/ode.o $BUILD/core/rk_tableau.o $BUILD/core/pendulum.o"
    stale=0
    [ -x "$bin" ] || stale=1
    # shellcheck disable=SC2086
    for dep in bench/$prog.c core/ode.h core/pendulum.h $objs; do
        [ $stale -eq 0 ] && [ -n "$(find "$dep" -newer "$bin")" ] && stale=1
    done
    [ $stale -eq 1 ] || continue
    echo "building $bin ..."
    # shellcheck disable=SC2046,SC2086
    ${CC:-cc} -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -g -Wall -Wextra -Werror -Wshadow \
        -Wstrict-prototypes -Wmissing-prototypes -Icore -o "$bin" "bench/$prog.c" $objs \
        $(pkg-config --cflags --libs gsl) -lm || { echo "ode bench: building $prog FAILED" >&2; exit 1; }
done
# The sweep feeds the work-precision interpolation; the table shows 1e-6,
# 1e-9 and 1e-12 of it. 3e-10 and 3e-13 halve the decades in which the
# high-order methods reach the errors rk8pd reaches at 1e-9 and 1e-12, so
# that the interpolation there spans half a decade, not a whole one.
TOLS="1e-5 1e-6 1e-7 1e-8 1e-9 3e-10 1e-10 1e-11 1e-12 3e-13 1e-13"

fail() {
    echo "ode bench: $1 FAILED; its log:" >&2
    tail -n 20 "$2" >&2
    exit 1
}

# ode_bench links the core objects and with them OpenBLAS, whose idle pool
# threads otherwise wake and spin beside the timed solves (perf showed 10% of
# the process in sched_yield); no ODE code calls BLAS.
OPENBLAS_NUM_THREADS=1
export OPENBLAS_NUM_THREADS
echo "running ode_bench (pendulumd, GSL) ..."
# shellcheck disable=SC2086
"$OUT/ode_bench" $TOLS > "$OUT/ode_c.json" 2> "$OUT/ode_c.log" || fail ode_bench "$OUT/ode_c.log"
echo "running ode_scipy.py (SciPy) ..."
# shellcheck disable=SC2086
$PY bench/ode_scipy.py $TOLS > "$OUT/ode_scipy.json" 2> "$OUT/ode_scipy.log" ||
    fail ode_scipy.py "$OUT/ode_scipy.log"
$PY bench/ode_report.py "$OUT/ode_c.json" "$OUT/ode_scipy.json"
# The default method's case: the product's own use (data/cases.json's five
# standard cases, 1001 output points, rtol 1e-6 .. 1e-9); see docs/MODEL.md.
echo "running ode_cases (standard cases, dense output) ..."
"$OUT/ode_cases" > "$OUT/ode_cases.txt" 2> "$OUT/ode_cases.log" || fail ode_cases "$OUT/ode_cases.log"
cat "$OUT/ode_cases.txt"
