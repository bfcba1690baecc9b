#!/bin/sh
# tests/ref/run.sh BUILD_DIR: the solver against SciPy (independent physics and
# integrator): trajectories through `pendulumd simulate`, and events through
# tests/ref/event_driver.c (built here against BUILD_DIR/core/*.o), since the
# daemon's JSON does not carry events yet.
set -u
[ $# -eq 1 ] || { echo "usage: sh tests/ref/run.sh BUILD_DIR" >&2; exit 2; }
BUILD=$1
HERE=$(dirname "$0")
OUT=$BUILD/ref
mkdir -p "$OUT"
set -- "$BUILD"/core/*.o
[ -f "$1" ] || { echo "ref: no core objects in $BUILD/core (run make build)"; echo "0 passed, 1 failed"; exit 1; }
# shellcheck disable=SC2046
${CC:-cc} -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -g -Wall -Wextra -Werror -I"$HERE/../../core" \
    $(pkg-config --cflags openblas) -o "$OUT/event_driver" "$HERE/event_driver.c" "$@" \
    $(pkg-config --libs openblas) -lm ||
    { echo "ref: building the event driver FAILED"; echo "0 passed, 1 failed"; exit 1; }
exec /usr/bin/python3 "$HERE/check_scipy.py" "$BUILD" "$OUT/event_driver"
