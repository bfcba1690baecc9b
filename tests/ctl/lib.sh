# tests/ctl/lib.sh: shared by tests/ctl and tests/deploy (sourced, not a
# suite). A real `pendulumd serve` on a free loopback port with a temporary
# SQLite file and a bearer token, as in tests/http; pass/fail counters.
#
# Needs: BUILD (build folder), TMP (temporary folder, removed by the caller).

pass=0 fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1: $2"; }
summary() { echo "$pass passed, $fail failed"; [ "$fail" -eq 0 ]; }

free_port() {
    /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# start_daemon: sets DPID, PORT, PENDULUMD_URL, PENDULUMD_TOKEN (exported);
# the database is $DB (default $TMP/db/pendulumd.db).
# Waits for /healthz, and makes sure the answer came from this daemon (a
# port can be taken between free_port and the bind).
start_daemon() {
    PORT=$(free_port)
    TOKEN=ctl-suite-token-0123456789abcdef
    printf '%s\n' "$TOKEN" > "$TMP/token"
    chmod 600 "$TMP/token"
    DB=${DB:-$TMP/db/pendulumd.db}
    mkdir -p "$(dirname "$DB")"
    "$BUILD/pendulumd" serve --listen "127.0.0.1:$PORT" --db "$DB" \
        --api-token-file "$TMP/token" --workers 1 --checkpoint-interval 1 \
        > "$TMP/daemon.log" 2>&1 &
    DPID=$!
    export PENDULUMD_URL="http://127.0.0.1:$PORT" PENDULUMD_TOKEN="$TOKEN"
    i=0
    while [ $i -lt 200 ]; do
        if grep -q "event=stopped" "$TMP/daemon.log" || ! kill -0 "$DPID" 2> /dev/null; then
            echo "daemon exited: $(tail -n 5 "$TMP/daemon.log")"
            wait "$DPID" 2> /dev/null
            DPID=
            return 1
        fi
        if grep -q "event=listening" "$TMP/daemon.log" &&
            curl -fsS -o /dev/null "$PENDULUMD_URL/healthz" 2> /dev/null; then
            return 0
        fi
        sleep 0.05
        i=$((i + 1))
    done
    echo "daemon did not become healthy: $(tail -n 5 "$TMP/daemon.log")"
    return 1
}

# stop_daemon: SIGTERM; the daemon drains (at most 30 s), checkpoints its
# jobs and exits 0, which is checked by the caller through $DRC.
stop_daemon() {
    DRC=
    [ -n "${DPID:-}" ] || return 0
    kill "$DPID" 2> /dev/null
    wait "$DPID"
    DRC=$?
    DPID=
}

# expect RC CMD...: run CMD, stdout in $TMP/out and stderr in $TMP/err;
# succeeds when it exits RC, else says how it did exit.
expect() {
    want=$1
    shift
    "$@" > "$TMP/out" 2> "$TMP/err"
    got=$?
    [ "$got" -eq "$want" ] && return 0
    echo "     exit $got, wanted $want: $(head -c 400 "$TMP/err")"
    return 1
}

# jcheck EXPR [FILE]: a Python expression over d, the JSON in FILE ($TMP/out).
jcheck() {
    /usr/bin/python3 -c 'import json, sys; d = json.load(open(sys.argv[2])); sys.exit(0 if eval(sys.argv[1]) else 1)' \
        "$1" "${2:-$TMP/out}"
}
