#!/bin/sh
# tests/sensref/run.sh BUILD_DIR: a simulation's sensitivities (spec
# "sensitivities") through `pendulumd simulate` against central finite
# differences of SciPy's solve_ivp DOP853 on the physics of tests/ref.
# Prints "N passed, N failed" last.
exec /usr/bin/python3 "$(dirname "$0")/check_sens.py" "$1"
