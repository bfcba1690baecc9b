#!/bin/sh
# tests/fitref/run.sh BUILD_DIR: the least-squares fit (core/fit.h) against
# SciPy. Builds tests/fitref/fit_driver.c against BUILD_DIR/core/*.o, then
# fitref.py writes a synthetic run from its own physics (solve_ivp DOP853),
# fits it with scipy.optimize.least_squares(method='lm') and with the
# driver, and checks the optimum (within 0.05 standard errors), the
# standard errors (within 20% of SciPy's Gauss-Newton covariance, scaled as
# curve_fit does) and the calibration of the error bars over 200 noise
# draws (std of (estimate - truth) / stderr within [0.8, 1.2]).
# Prints "N passed, N failed" last; exits non-zero on any failure.
set -u
[ $# -eq 1 ] || { echo "usage: sh tests/fitref/run.sh BUILD_DIR" >&2; exit 2; }
BUILD=$1
HERE=$(dirname "$0")
ROOT=$HERE/../..
OUT=$BUILD/fitref
mkdir -p "$OUT"
set -- "$BUILD"/core/*.o
[ -f "$1" ] || { echo "fitref: no core objects in $BUILD/core (run make build)"; echo "0 passed, 1 failed"; exit 1; }
# shellcheck disable=SC2046
${CC:-cc} -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -g -Wall -Wextra -Werror -I"$ROOT/core" \
    $(pkg-config --cflags openblas) -o "$OUT/fit_driver" "$HERE/fit_driver.c" "$@" \
    $(pkg-config --libs openblas) -lm ||
    { echo "fitref: building the driver FAILED"; echo "0 passed, 1 failed"; exit 1; }
/usr/bin/python3 -c "import scipy" 2>/dev/null ||
    { echo "fitref: python3-scipy is not installed (sh tools/deps.sh python3-scipy)"; echo "0 passed, 1 failed"; exit 1; }
OPENBLAS_NUM_THREADS=1
export OPENBLAS_NUM_THREADS
exec /usr/bin/python3 "$HERE/fitref.py" "$OUT/fit_driver" "$OUT"
