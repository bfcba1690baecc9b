#!/bin/sh
# bench/pinn/accuracy.sh BUILD_DIR [CASE...]: the accuracy table of docs/PINN.md.
#
# Builds bench/pinn/pinn_accuracy.c against BUILD_DIR/core/*.o, then trains on
# the standard cases of data/cases.json (or only the named ones):
#   - preset "paper" (4 x 256, 5000 + 5000 AdamW epochs), measured after
#     each phase (--phases), 2 BLAS threads;
#   - preset "accurate", 1 BLAS thread (its 4 x 64 GEMMs are too small for
#     two threads to pay off; the other core stays free);
# each model judged against a DOP853 rtol = atol = 1e-12 reference on a
# grid twice as fine as the training data. bench/pinn/accuracy_report.py prints
# the table (MAE, RMSE, max abs error per component, training wall time)
# and PASS/MISSED for the "accurate" target (max abs < 1e-4 everywhere in
# < 180 s). JSON lines stay in BUILD_DIR/bench/accuracy_*.jsonl.
# The paper preset takes ~10 min per case; ACCURACY_PRESETS="accurate"
# skips it. Exit status: non-zero when a program fails.
set -u
[ $# -ge 1 ] || { echo "usage: sh bench/pinn/accuracy.sh BUILD_DIR [CASE...]" >&2; exit 2; }
BUILD=$(cd "$1" && pwd) || exit 1
shift
cd "$(dirname "$0")/../.." || exit 1
OUT=$BUILD/bench
PY=/usr/bin/python3
mkdir -p "$OUT"
CASES=""
for c in "$@"; do CASES="$CASES --case $c"; done
PRESETS=${ACCURACY_PRESETS:-"accurate paper"}
for o in "$BUILD"/core/*.o; do OBJS="${OBJS:-} $o"; done
# shellcheck disable=SC2046,SC2086
${CC:-cc} -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -g -Wall -Wextra -Werror -Wshadow \
    -Wstrict-prototypes -Wmissing-prototypes -Icore $(pkg-config --cflags openblas jansson) \
    -o "$OUT/pinn_accuracy" bench/pinn/pinn_accuracy.c $OBJS $(pkg-config --libs openblas jansson) -lm ||
    { echo "accuracy: building pinn_accuracy FAILED" >&2; exit 1; }
files=""
for preset in $PRESETS; do
    case $preset in
    paper) extra="--phases --threads 2" ;;
    *) extra="--threads 1" ;;
    esac
    echo "training preset $preset ..." >&2
    # shellcheck disable=SC2086
    "$OUT/pinn_accuracy" --preset "$preset" $extra $CASES > "$OUT/accuracy_$preset.jsonl" \
        2> "$OUT/accuracy_$preset.log" ||
        { echo "accuracy: $preset FAILED" >&2; tail -n 20 "$OUT/accuracy_$preset.log" >&2; exit 1; }
    files="$files $OUT/accuracy_$preset.jsonl"
done
# shellcheck disable=SC2086
$PY bench/pinn/accuracy_report.py $files
