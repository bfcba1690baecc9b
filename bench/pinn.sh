#!/bin/sh
# bench/pinn.sh BUILD_DIR: the PINN section of `make bench` (trainer speed against PyTorch).
#
# Standalone: builds bench/pinn/pinn_bench.c against BUILD_DIR/core/*.o with
# OpenBLAS (it needs -lopenblas, which bench/run.sh's generic build lacks),
# then runs, one after the other so that they never share the CPU:
#   1. pinn_bench: our epochs/s per phase for the paper's 4 x 256 network,
#      1001 data + 2000 collocation points, 2 BLAS threads, and the bare
#      DGEMM sequence of the same epochs (the hardware bound), in rounds that
#      alternate the two so that load from other processes hits both alike;
#   2. bench/pinn_torch.py (PyTorch float64, same network, batch, threads;
#      OMP_WAIT_POLICY=PASSIVE), paper-style physics (autograd.grad per
#      output) and forward-mode;
# and bench/pinn_report.py prints epochs/s, the ratios, GFLOP/s against the
# DGEMM bound, and PASS/MISSED per target. All timings are medians; on a
# shared machine they are noisy. Outputs stay in BUILD_DIR/bench/. ~2 min.
# Exit status: non-zero when a program fails (not when a target is missed).
set -u
[ $# -eq 1 ] || { echo "usage: sh bench/pinn.sh BUILD_DIR" >&2; exit 2; }
BUILD=$(cd "$1" && pwd) || exit 1
cd "$(dirname "$0")/.." || exit 1
OUT=$BUILD/bench
PY=/usr/bin/python3
mkdir -p "$OUT"
set -- "$BUILD"/core/*.o
[ -f "$1" ] || { echo "pinn bench: no core objects in $BUILD/core (run make build)" >&2; exit 1; }

fail() {
    echo "pinn bench: $1 FAILED; its log:" >&2
    tail -n 20 "$2" >&2
    exit 1
}

# shellcheck disable=SC2046
${CC:-cc} -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -g -Wall -Wextra -Werror -Wshadow \
    -Wstrict-prototypes -Wmissing-prototypes -Icore $(pkg-config --cflags openblas) \
    -o "$OUT/pinn_bench" bench/pinn/pinn_bench.c "$@" $(pkg-config --libs openblas) -lm ||
    { echo "pinn bench: building pinn_bench FAILED" >&2; exit 1; }

echo "running pinn_bench (pendulumd, 2 threads) ..."
"$OUT/pinn_bench" --threads 2 --epochs 10 --rounds 5 > "$OUT/pinn_c.json" 2> "$OUT/pinn_c.log" ||
    fail pinn_bench "$OUT/pinn_c.log"
if $PY -c "import torch" 2>/dev/null; then
    echo "running pinn_torch.py (PyTorch float64, 2 threads) ..."
    OMP_WAIT_POLICY=PASSIVE $PY bench/pinn_torch.py --threads 2 --epochs 10 --warmup 2 --no-extra \
        --json > "$OUT/pinn_torch.json" 2> "$OUT/pinn_torch.log" || fail pinn_torch.py "$OUT/pinn_torch.log"
else
    echo "pinn bench: python3-torch missing (apt-get install python3-torch): no ratios" >&2
    echo '{}' > "$OUT/pinn_torch.json"
fi
$PY bench/pinn_report.py "$OUT/pinn_c.json" "$OUT/pinn_torch.json"
