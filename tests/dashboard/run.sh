#!/bin/sh
# tests/dashboard/run.sh BUILD_DIR: the dashboard end to end in headless
# Chromium (Debian's chromium, driven by playwright-core from npm: see
# package-lock.json here; never `npx playwright install`). A real daemon
# with a bearer token on a free loopback port and a temporary SQLite file;
# e2e.mjs drives the page, then experiments.mjs (comparisons, versions,
# tags, export, the URL) against a second daemon. Screenshots go to
# tests/artifacts/.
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
# Each script against its own daemon (its own lists); the counts add up.
passed=0; failed=0
for script in e2e.mjs experiments.mjs; do
    log=$(mktemp)
    # Shown as it runs; its own count line is named after it.
    { /usr/bin/python3 "$root/tests/pyclient/daemon.py" "$build" --token -- node "$here/$script" 2>&1; echo $? >"$log.rc"; } |
        tee "$log" | sed -u 's/^\([0-9]* passed, [0-9]* failed\)$/'"$script"': \1/'
    rc=$(cat "$log.rc" 2>/dev/null || echo 1)
    last=$(grep -E '^[0-9]+ passed, [0-9]+ failed$' "$log" | tail -n 1)
    rm -f "$log" "$log.rc"
    p=${last%% passed*}; f=${last#*, }; f=${f%% failed}
    [ -n "$last" ] || { p=0; f=1; }
    [ "$rc" -eq 0 ] || [ "$f" -gt 0 ] || f=1
    passed=$((passed + p)); failed=$((failed + f))
done
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
