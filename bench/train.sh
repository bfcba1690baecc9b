#!/bin/sh
# bench/train.sh BUILD_DIR: the daemon's training path in `make bench`: the
# same spec through `pendulumd train` and through POST /v1/models on a real
# daemon, threads 1 and 2, byte-identical model files, and what checkpoints
# cost (bench/train_daemon.py says how). ~4 min; BENCH_TRAIN_FULL=1 runs the
# full accurate preset (~10 min).
set -u
[ $# -eq 1 ] || { echo "usage: sh bench/train.sh BUILD_DIR" >&2; exit 2; }
cd "$(dirname "$0")/.." || exit 1
exec /usr/bin/python3 bench/train_daemon.py "$1"
