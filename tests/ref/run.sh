#!/bin/sh
# tests/ref/run.sh BUILD_DIR: the solver against SciPy (independent physics and
# integrator): trajectories and events through `pendulumd simulate`.
set -u
[ $# -eq 1 ] || { echo "usage: sh tests/ref/run.sh BUILD_DIR" >&2; exit 2; }
[ -x "$1/pendulumd" ] || { echo "ref: no binary at $1/pendulumd"; echo "0 passed, 1 failed"; exit 1; }
exec /usr/bin/python3 "$(dirname "$0")/check_scipy.py" "$1"
