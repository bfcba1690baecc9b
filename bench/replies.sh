#!/bin/sh
# bench/replies.sh BUILD_DIR: large replies under concurrency (bench/replies.py):
# 60 connections fetch one 100,000-point simulation twice each while /readyz
# is polled; prints the answers, the daemon's RSS and /readyz latency.
set -u
[ $# -eq 1 ] || { echo "usage: sh bench/replies.sh BUILD_DIR" >&2; exit 2; }
exec /usr/bin/python3 "$(dirname "$0")/replies.py" "$1"
