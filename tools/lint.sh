#!/bin/sh
# lint.sh: cppcheck and clang-tidy over core/ and server/, a layering check
# (core/ must not include I/O, JSON, SQL or thread headers), and a check
# that every path of the tree named in code and docs exists. Exit 1 on any
# finding, including code that .clang-format would lay out differently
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

echo "== paths named in code and docs exist"
# Every docs/..., server/..., tests/... (and the other top-level folders)
# path written in a .c .h .md .py or .sh file must be in the tree. Checked:
# names with an extension (a file) or a trailing slash (a folder); words
# such as "server/job" (prose for "server or job") or "core/mlp" (a module)
# are not paths. Not checked, explicitly: globs (* ? {), placeholders in
# capitals (NAME, NNNN, BUILD_DIR, ...), and what builds and test runs
# make (build/, node_modules/, tests/artifacts/).
doc_paths() {
    git ls-files --cached --others --exclude-standard -- '*.c' '*.h' '*.md' '*.py' '*.sh' |
        while IFS= read -r f; do [ -f "$f" ] && printf '%s\n' "$f"; done |
        xargs awk '{
            line = $0
            while (match(line, /(docs|server|client|core|tests|bench|tools|migrations|deploy|data)\/[A-Za-z0-9_.*?{}\/-]*/)) {
                before = RSTART > 1 ? substr(line, RSTART - 1, 1) : ""
                word = substr(line, RSTART, RLENGTH)
                line = substr(line, RSTART + RLENGTH)
                if (before ~ /[A-Za-z0-9_.\/-]/) continue   # inside a longer path or a URL
                sub(/\.+$/, "", word)                        # the end of a sentence
                print FILENAME ":" FNR ": " word
            }
        }'
}
missing=$(doc_paths | while IFS= read -r hit; do
    p=${hit##*: }
    case "$p" in
        *[*?{]*) continue ;;
        */NAME/* | */NAME.* | */NAME | */NNNN_* | */BUILD_DIR* | */ID.*) continue ;;
        build/* | */node_modules/* | tests/artifacts/*) continue ;;
    esac
    case "$p" in
        */ | *.[A-Za-z0-9]*) [ -e "$p" ] || printf '%s\n' "$hit" ;;
    esac
done)
if [ -n "$missing" ]; then
    printf '%s\n' "$missing" | sed 's/$/ (no such file)/'
    status=1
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
