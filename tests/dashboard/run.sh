#!/bin/sh
# tests/dashboard/run.sh BUILD_DIR: the dashboard end to end in headless
# Chromium (Debian's chromium, driven by playwright-core from npm: see
# package-lock.json here; never `npx playwright install`). A real daemon
# with a bearer token on a free loopback port and a temporary SQLite file;
# e2e.mjs drives the page. Screenshots go to tests/artifacts/.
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
exec /usr/bin/python3 "$root/tests/pyclient/daemon.py" "$build" --token -- node "$here/e2e.mjs"
