#!/bin/sh
# tests/fuzz/run.sh BUILD_DIR: libFuzzer targets for every parser of
# untrusted input (request bodies, model files, training checkpoints, the
# HTTP layer's own parsing), built with ASan+UBSan into BUILD_DIR/fuzz and
# run for a fixed number of inputs with a fixed seed from the seeds in
# tests/fuzz/corpus/NAME (new inputs go to a temporary folder, never into
# the corpus). A target passes when it runs its budget without a finding.
#
#   FUZZ_RUNS=N      inputs per target (default 40000)
#   FUZZ_SECONDS=S   run each target for S seconds instead (local bug hunting)
#   FUZZ_ONLY=NAME   one target
#   FUZZ_JOBS=J      targets (and compilations) side by side (default: cores)
# A finding is saved as BUILD_DIR/fuzz/crash-NAME-*: fix the bug, then add
# the file to tests/fuzz/corpus/NAME as a regression seed.
set -u
BUILD="${1:-build}"
OUT="$BUILD/fuzz"
HERE=$(dirname "$0")
ROOT="$HERE/../.."
RUNS="${FUZZ_RUNS:-40000}"
JOBS="${FUZZ_JOBS:-$(nproc 2>/dev/null || echo 2)}"
sh "$ROOT/tools/deps.sh" clang libclang-rt-14-dev pkg-config libmicrohttpd-dev libjansson-dev \
    libopenblas-dev || exit 1
CC=clang
command -v clang >/dev/null 2>&1 || CC=clang-14
mkdir -p "$OUT/obj"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
pass=0 fail=0

SAN="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
CFLAGS="-std=c11 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -g -O1 -Wall -Wextra $SAN
        -I$ROOT/core -I$ROOT/server -I$HERE $(pkg-config --cflags jansson libmicrohttpd openblas)"
LIBS="$(pkg-config --libs jansson libmicrohttpd openblas) -lpthread -lm"

# Objects are rebuilt when any source or header is newer than the stamp.
stamp="$OUT/obj/.stamp"
newer=$(find "$ROOT/core" "$ROOT/server" "$HERE" -name '*.[ch]' -newer "$stamp" 2>/dev/null | head -n 1)
if [ ! -f "$stamp" ] || [ -n "$newer" ]; then
    echo "fuzz: building in $OUT"
    # One compiler per core; a failed compilation leaves no object, and the
    # check after the batch catches it.
    running=0
    for src in "$ROOT"/core/*.c "$ROOT/server/spec.c" "$ROOT/server/log.c" "$ROOT/server/metrics.c" \
        "$ROOT/server/jtext.c" "$ROOT/server/dtoa.c" "$ROOT/server/replies.c"; do
        obj="$OUT/obj/$(basename "$(dirname "$src")")_$(basename "$src" .c).o"
        rm -f "$obj"
        # rk_tableau.c is every method's step routine unrolled: clang 14's
        # optimiser spends over 5 minutes of CPU on it with ASan and UBSan, and
        # under a second at -O0 (same checks, slower code: the fuzzed runs are
        # short).
        opt=""
        [ "$(basename "$src")" = rk_tableau.c ] && opt="-O0"
        # shellcheck disable=SC2086
        $CC $CFLAGS $opt -fsanitize=fuzzer-no-link -c -o "$obj" "$src" &
        running=$((running + 1))
        if [ "$running" -ge "$JOBS" ]; then wait; running=0; fi
        objs="${objs:-} $obj"
    done
    wait
    for obj in $objs; do [ -f "$obj" ] || { echo "fuzz: $obj did not build"; exit 1; }; done
    CORE=$(ls "$OUT"/obj/core_*.o)
    # target NAME SOURCE EXTRA_FLAGS OBJECTS...: links one target in the
    # background ($JOBS at a time); a failed link leaves no binary, which the
    # run below reports as a failed target.
    running=0
    target() {
        name=$1 src=$2 extra=$3; shift 3
        rm -f "$OUT/$name"
        # shellcheck disable=SC2086
        $CC $CFLAGS $extra -fsanitize=fuzzer -o "$OUT/$name" "$HERE/$src" "$@" $LIBS &
        running=$((running + 1))
        if [ "$running" -ge "$JOBS" ]; then wait; running=0; fi
    }
    for p in simulation training predict oip sweep; do
        target "spec_$p" spec.c "-DFUZZ_PARSE=$p" "$OUT/obj/server_spec.o" $CORE
    done
    target model_load model_load.c "" $CORE
    target checkpoint checkpoint.c "" $CORE
    target http http.c "" "$OUT/obj/server_spec.o" "$OUT/obj/server_log.o" \
        "$OUT/obj/server_metrics.o" "$OUT/obj/server_jtext.o" "$OUT/obj/server_dtoa.o" \
        "$OUT/obj/server_replies.o" $CORE
    wait
    for dir in "$HERE"/corpus/*/; do
        [ -x "$OUT/$(basename "$dir")" ] || { echo "fuzz: $(basename "$dir") did not link"; exit 1; }
    done
    touch "$stamp"
fi

export OPENBLAS_NUM_THREADS=1
# Same seed, same inputs only without ASLR: libFuzzer's comparison tracing
# records operand values, pointers among them.
NOASLR=""
if setarch "$(uname -m)" -R true 2>/dev/null; then NOASLR="setarch $(uname -m) -R"; fi
# fuzz_one NAME: runs one target on its budget; its exit status goes to
# $TMP/NAME.rc, its output to $TMP/NAME.log.
fuzz_one() {
    name=$1
    mkdir -p "$TMP/$name"
    if [ -n "${FUZZ_SECONDS:-}" ]; then budget="-max_total_time=$FUZZ_SECONDS"; else budget="-runs=$RUNS"; fi
    $NOASLR "$OUT/$name" "$budget" -seed=1 -max_len=4096 -timeout=20 -rss_limit_mb=2048 \
        -print_final_stats=0 -reload=0 -artifact_prefix="$OUT/crash-$name-" \
        "$TMP/$name" "$HERE/corpus/$name" > "$TMP/$name.log" 2>&1
    echo $? > "$TMP/$name.rc"
}

# Targets run $JOBS at a time; each uses one core (OPENBLAS_NUM_THREADS=1).
names="" running=0
for dir in "$HERE"/corpus/*/; do
    name=$(basename "$dir")
    [ -n "${FUZZ_ONLY:-}" ] && [ "$name" != "$FUZZ_ONLY" ] && continue
    if [ ! -x "$OUT/$name" ]; then
        fail=$((fail + 1)); echo "FAIL $name: no target $OUT/$name"; continue
    fi
    names="$names $name"
    fuzz_one "$name" &
    running=$((running + 1))
    if [ "$running" -ge "$JOBS" ]; then wait; running=0; fi
done
wait

for name in $names; do
    rc=$(cat "$TMP/$name.rc" 2>/dev/null || echo 99)
    if [ "$rc" -eq 0 ]; then
        pass=$((pass + 1)); echo "ok   $name ($(grep -o "Done [0-9]* runs" "$TMP/$name.log" | tail -n 1))"
    else
        fail=$((fail + 1)); echo "FAIL $name (exit $rc):"
        grep -E 'ERROR|SUMMARY|runtime error|Test unit written|#0 |#1 |#2 |#3 ' "$TMP/$name.log" | head -n 20
    fi
done
echo "fuzz: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
