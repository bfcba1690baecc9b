#!/bin/sh
# lint.sh: cppcheck and clang-tidy over core/ and server/, and a layering
# check (core/ must not include I/O, JSON, SQL or thread headers). Exit 1 on
# any finding, including code that .clang-format would lay out differently
# (`make format` applies it; tables that keep a published layout are fenced
# with clang-format off/on).
set -u
cd "$(dirname "$0")/.."
sh tools/deps.sh cppcheck clang-tidy clang-format
status=0
cflags="-std=c11 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -Icore -Iserver $(pkg-config --cflags jansson libmicrohttpd sqlite3 libcurl openblas)"

echo "== layering: core/ is pure computation"
if grep -nE '#include[[:space:]]*<(sqlite3|microhttpd|jansson|curl/curl|pthread|stdio)\.h>' core/*.[ch]; then
    echo "core/ includes an I/O, JSON, SQL or thread header"; status=1
fi

echo "== cppcheck"
cppcheck -q --std=c11 --enable=warning,performance,portability --error-exitcode=1 \
    --inline-suppr --suppress=missingIncludeSystem -Icore -Iserver -Iclient core server client || status=1

echo "== clang-tidy"
for f in core/*.c server/*.c client/*.c; do
    clang-tidy -quiet "$f" -- $cflags -Iclient 2>/dev/null || { echo "clang-tidy: $f"; status=1; }
done

echo "== clang-format"
for f in core/*.[ch] server/*.[ch] client/*.[ch] tests/unit/*.[ch]; do
    clang-format --dry-run --Werror "$f" > /dev/null 2>&1 || { echo "clang-format: $f differs (run make format)"; status=1; }
done

[ $status -eq 0 ] && echo "lint: clean" || echo "lint: FAILED"
exit $status
