#!/bin/sh
# tests/pyclient/run.sh BUILD_DIR: the Python client (client/python) against
# real daemons on free loopback ports, with Debian's python3 and the
# standard library only. Prints "N passed, N failed" last.
exec /usr/bin/python3 "$(dirname "$0")/test_client.py" "$1"
