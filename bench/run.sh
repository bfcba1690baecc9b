#!/bin/sh
# bench/run.sh BUILD_DIR: the entry point of `make bench` (which has built
# BUILD_DIR/core/*.o first).
#
# 1. Builds every bench/*.c into BUILD_DIR/bench/NAME with cc -O2 against the
#    core objects, -Icore and GSL.
# 2. Runs the sections: bench/ode.sh first, then every other bench/*.sh in
#    name order, each as `sh bench/NAME.sh BUILD_DIR`. A new benchmark (PINN,
#    HTTP) is a new bench/NAME.sh (plus its bench/*.c, if any); nothing here
#    changes.
#
# Exit status: non-zero when a bench program fails to build or a section
# fails to run. A missed performance target is not a failure: the section
# prints MISSED.
set -u
[ $# -eq 1 ] || { echo "usage: sh bench/run.sh BUILD_DIR" >&2; exit 2; }
BUILD=$(cd "$1" && pwd) || exit 1
cd "$(dirname "$0")/.." || exit 1

sh tools/deps.sh libgsl-dev python3-scipy python3-numpy || exit 1

set -- "$BUILD"/core/*.o
[ -f "$1" ] || { echo "bench: no core objects in $BUILD/core (run make build)" >&2; exit 1; }
GSL_FLAGS=$(pkg-config --cflags --libs gsl openblas) || { echo "bench: pkg-config gsl openblas failed" >&2; exit 1; }
CFLAGS="-std=c11 -D_POSIX_C_SOURCE=200809L -O2 -g -Wall -Wextra -Werror -Wshadow \
-Wstrict-prototypes -Wmissing-prototypes -Icore"
mkdir -p "$BUILD/bench"
for src in bench/*.c; do
    [ -f "$src" ] || continue
    bin="$BUILD/bench/$(basename "$src" .c)"
    echo "== build $bin"
    # shellcheck disable=SC2086
    ${CC:-cc} $CFLAGS -o "$bin" "$src" "$@" $GSL_FLAGS -lm ||
        { echo "bench: building $src FAILED" >&2; exit 1; }
done

status=0
for section in bench/ode.sh bench/*.sh; do
    case "$section" in bench/run.sh) continue ;; esac
    case " ${done_sections:-} " in *" $section "*) continue ;; esac
    done_sections="${done_sections:-} $section"
    echo "== $section"
    sh "$section" "$BUILD" || { echo "bench: $section FAILED" >&2; status=1; }
done
[ $status -eq 0 ] && echo "make bench: all sections ran" || echo "make bench: FAILED"
exit $status
