#!/bin/sh
# tests/http/run.sh BUILD_DIR: the daemon end to end. Starts real
# `pendulumd serve` processes on free loopback ports with real SQLite files
# in a temporary folder and drives them over HTTP (Python 3 standard
# library only). Prints "N passed, N failed" last.
exec /usr/bin/python3 "$(dirname "$0")/suite.py" "$1"
