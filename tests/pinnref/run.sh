#!/bin/sh
# tests/pinnref/run.sh BUILD_DIR: PINN losses and gradients of the C core
# against the PyTorch float64 reference (tests/ref/pinn_torch_ref.py) on
# random small networks and batches. Builds tests/pinnref/pinnref_driver.c
# against BUILD_DIR/core/*.o, then compare.py runs both on each case and
# checks every loss and gradient entry (relative error < 1e-10).
# Prints "N passed, N failed" last; exits non-zero on any failure.
set -u
[ $# -eq 1 ] || { echo "usage: sh tests/pinnref/run.sh BUILD_DIR" >&2; exit 2; }
BUILD=$1
HERE=$(dirname "$0")
ROOT=$HERE/../..
OUT=$BUILD/pinnref
mkdir -p "$OUT"
set -- "$BUILD"/core/*.o
[ -f "$1" ] || { echo "pinnref: no core objects in $BUILD/core (run make build)"; echo "0 passed, 1 failed"; exit 1; }
# shellcheck disable=SC2046
${CC:-cc} -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -g -Wall -Wextra -Werror -I"$ROOT/core" \
    $(pkg-config --cflags openblas jansson) -o "$OUT/pinnref_driver" "$HERE/pinnref_driver.c" "$@" \
    $(pkg-config --libs openblas jansson) -lm ||
    { echo "pinnref: building the driver FAILED"; echo "0 passed, 1 failed"; exit 1; }
/usr/bin/python3 -c "import torch" 2>/dev/null ||
    { echo "pinnref: python3-torch is not installed (apt-get install python3-torch)"; echo "0 passed, 1 failed"; exit 1; }
exec /usr/bin/python3 "$HERE/compare.py" "$OUT/pinnref_driver" "$ROOT/tests/ref/pinn_torch_ref.py" "$OUT"
