#!/bin/sh
# tests/ref/run.sh BUILD_DIR: the solver against SciPy (independent physics and integrator).
exec /usr/bin/python3 "$(dirname "$0")/check_scipy.py" "$1"
