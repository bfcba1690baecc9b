#!/bin/sh
# tests/pinnfit/run.sh BUILD_DIR: the PINN route of fits end to end. A real
# `pendulumd serve` on a loopback port with a real SQLite file, driven over
# HTTP (tests/http/pdclient.py); the truth comes from the daemon's own
# simulation endpoint and, for the unmeasured states, from SciPy's
# solve_ivp on tests/ref's independent right-hand side. Then the gradient
# check of the new loss (pinninv_grad.py: PyTorch autograd and finite
# differences) and `pendulumd fit` offline. Prints "N passed, N failed".
set -u
HERE=$(dirname "$0")
/usr/bin/python3 "$HERE/pinnfit.py" "$1"
