#!/bin/sh
# tests/faults/run.sh BUILD_DIR: faults and limits end to end: token
# scopes, HTTP details (HEAD, %00, dot names, deadlines from many
# addresses, refused connections), bounds (job queue, disk floor, large
# replies, history), and a full disk (a real small tmpfs; skipped with a
# message when mount is refused). Real daemons on loopback ports, real
# SQLite files. Prints "N passed, N failed" last.
exec /usr/bin/python3 "$(dirname "$0")/faults.py" "$1"
