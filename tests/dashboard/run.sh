#!/bin/sh
# tests/dashboard/run.sh BUILD_DIR: the dashboard end to end in headless
# Chromium (Debian's chromium, driven by playwright-core from npm: see
# package-lock.json here; never `npx playwright install`). A real daemon
# with bearer tokens (one per scope) on a free loopback port and a temporary
# SQLite file; e2e.mjs drives the page, then experiments.mjs (comparisons,
# versions, tags, export, the URL) against a second daemon. Screenshots go
# to tests/artifacts/.
# Prints "N passed, N failed" last.
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=$1
fail() { echo "dashboard: $1"; echo "0 passed, 1 failed"; exit 1; }
sh "$root/tools/deps.sh" chromium || fail "cannot install chromium"
command -v npm >/dev/null 2>&1 || sh "$root/tools/deps.sh" nodejs npm || fail "cannot install npm"
# npm ci only when the lock changed since the last install.
if ! cmp -s "$here/package-lock.json" "$here/node_modules/.package-lock.json.ci" 2>/dev/null; then
    (cd "$here" && npm ci --no-audit --no-fund --loglevel=error) || fail "npm ci failed"
    cp "$here/package-lock.json" "$here/node_modules/.package-lock.json.ci"
fi
mkdir -p "$root/tests/artifacts"
# One token per scope in --api-token-file (read from the environment): the
# page is driven with the admin one; e2e.mjs checks what it offers the others.
tokens=$(mktemp -d "${TMPDIR:-/tmp}/pendulumd-dashboard.XXXXXX") || fail "cannot make a temporary folder"
export PENDULUMD_TOKEN=dashboard-test-token-0123456789
export PENDULUMD_TOKEN_WRITE=dashboard-write-token-0123456789
export PENDULUMD_TOKEN_READ=dashboard-read-token-0123456789
(umask 077 && printf '%s admin\n%s write\n%s read\n' "$PENDULUMD_TOKEN" "$PENDULUMD_TOKEN_WRITE" \
    "$PENDULUMD_TOKEN_READ" > "$tokens/tokens") || fail "cannot write the token file"
export PENDULUMD_API_TOKEN_FILE="$tokens/tokens"
# Each script against its own daemon (its own lists); the counts add up.
passed=0; failed=0
for script in e2e.mjs experiments.mjs; do
    log=$(mktemp)
    # Shown as it runs; its own count line is named after it.
    { /usr/bin/python3 "$root/tests/pyclient/daemon.py" "$build" -- node "$here/$script" 2>&1; echo $? >"$log.rc"; } |
        tee "$log" | sed -u 's/^\([0-9]* passed, [0-9]* failed\)$/'"$script"': \1/'
    rc=$(cat "$log.rc" 2>/dev/null || echo 1)
    last=$(grep -E '^[0-9]+ passed, [0-9]+ failed$' "$log" | tail -n 1)
    rm -f "$log" "$log.rc"
    p=${last%% passed*}; f=${last#*, }; f=${f%% failed}
    [ -n "$last" ] || { p=0; f=1; }
    [ "$rc" -eq 0 ] || [ "$f" -gt 0 ] || f=1
    passed=$((passed + p)); failed=$((failed + f))
done
rm -rf "$tokens"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
