#!/bin/sh
# bench/http.sh BUILD_DIR: the daemon under load (wrk, loopback only).
#
# Starts `pendulumd serve` on a free loopback port with a fresh database,
# trains a small model with the "accurate" architecture (so predictions cost
# what they cost on a default model), then measures with wrk:
#   GET  /healthz                          the server's floor
#   POST /v1/models/{id}/predict 10 pts    small predictions
#   POST /v1/models/{id}/predict 1000 pts  idle, and while a job trains on
#                                          the default settings
#   POST /v1/simulations case 5, 1001 pts  RK45 + SQLite insert + render
# and prints requests/s and p50/p99 latency for each, then checks the
# daemon's load targets (README, "Performance"; printed MISSED when missed, not a failure).
# The 10-point target is a ratio to /healthz on a shared, noisy machine, so
# the two are measured in alternating rounds (healthz, predict, healthz,
# ...): each round's ratio pairs runs seconds apart, and the table shows
# medians over the rounds, the check the median of the paired ratios.
# Environment: BENCH_HTTP_SECONDS (default 5), BENCH_HTTP_CONNS (default 2, one per core),
# BENCH_HTTP_ROUNDS (default 5), BENCH_BLAS_THREADS (the daemon's --blas-threads, default 1).
set -u
[ $# -eq 1 ] || { echo "usage: sh bench/http.sh BUILD_DIR" >&2; exit 2; }
BUILD=$(cd "$1" && pwd) || exit 1
cd "$(dirname "$0")/.." || exit 1
sh tools/deps.sh wrk curl || exit 1
PY=/usr/bin/python3
SECS=${BENCH_HTTP_SECONDS:-5}
CONNS=${BENCH_HTTP_CONNS:-2}
ROUNDS=${BENCH_HTTP_ROUNDS:-5}
BLAS=${BENCH_BLAS_THREADS:-1}
TMP=$(mktemp -d)
PID=""
cleanup() {
    [ -n "$PID" ] && kill "$PID" 2>/dev/null && wait "$PID" 2>/dev/null
    rm -rf "$TMP"
}
trap cleanup EXIT INT TERM

PORT=$($PY -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
B="http://127.0.0.1:$PORT"
"$BUILD/pendulumd" serve --listen "127.0.0.1:$PORT" --db "$TMP/bench.db" --blas-threads "$BLAS" \
    --log-level warn 2> "$TMP/daemon.log" &
PID=$!
i=0
until curl -sf "$B/healthz" > /dev/null; do
    i=$((i + 1)); [ $i -gt 100 ] && { echo "http bench: daemon did not start"; cat "$TMP/daemon.log"; exit 1; }
    sleep 0.1
done

post() { curl -sf -X POST -H 'Content-Type: application/json' -d "$2" "$B$1"; }
field() { $PY -c "import json,sys; d=json.load(sys.stdin); print($1)"; }
wait_status() { # MODEL_ID STATUS...
    n=0
    while :; do
        s=$(curl -sf "$B/v1/models/$1" | field 'd["status"]')
        for want in $2; do [ "$s" = "$want" ] && return 0; done
        n=$((n + 1)); [ $n -gt 600 ] && { echo "http bench: model $1 stuck in $s"; return 1; }
        sleep 0.2
    done
}

CASE5='{"y0":[0.5,2.0,0,0],"t_span":[0,10],"n_points":1001}'
# Default "accurate" architecture (5 windows of 4 x 64 with time features), few epochs.
SMALL=$(post /v1/models "{\"simulation\":$CASE5,\"preset\":\"accurate\",\"training\":{\"pretrain_epochs\":200,\"physics_epochs\":0,\"lbfgs_iterations\":0}}" | field 'd["id"]') || exit 1
wait_status "$SMALL" succeeded || exit 1

lua() { # NAME PATH BODY
    cat > "$TMP/$1.lua" <<LUA
wrk.method = "POST"
wrk.path = "$2"
wrk.headers["Content-Type"] = "application/json"
wrk.body = '$3'
LUA
}
lua predict1000 "/v1/models/$SMALL/predict" '{"t_span":[0,10],"n_points":1000}'
lua predict10 "/v1/models/$SMALL/predict" '{"t_span":[0,10],"n_points":10}'
lua sim5 "/v1/simulations?fields=summary" "$CASE5"

# run NAME [LUA]: wrk, then "NAME req/s p50_ms p99_ms" into $TMP/results.
run() {
    name=$1; script=${2:-}
    if [ -n "$script" ]; then
        wrk -t1 -c"$CONNS" -d"${SECS}s" --latency -s "$TMP/$script.lua" "$B" > "$TMP/$name.out" 2>&1
    else
        wrk -t1 -c"$CONNS" -d"${SECS}s" --latency "$B/healthz" > "$TMP/$name.out" 2>&1
    fi
    $PY - "$TMP/$name.out" "$name" >> "$TMP/results" <<'PYEOF'
import re, sys
text = open(sys.argv[1]).read()
def ms(label):
    m = re.search(r"^\s*%s\s+([\d.]+)(us|ms|s)\s*$" % label, text, re.M)
    if not m:
        return float("nan")
    v, u = float(m.group(1)), m.group(2)
    return v / 1000 if u == "us" else v * 1000 if u == "s" else v
rps = re.search(r"Requests/sec:\s+([\d.]+)", text)
non2xx = re.search(r"Non-2xx or 3xx responses:\s+(\d+)", text)
print(sys.argv[2], rps.group(1) if rps else "nan", ms("50%"), ms("99%"), non2xx.group(1) if non2xx else 0)
PYEOF
}

: > "$TMP/results"
r=0
while [ $r -lt "$ROUNDS" ]; do
    run healthz
    run predict10 predict10
    r=$((r + 1))
done
run predict1000_idle predict1000
run simulation_case5 sim5
# One job on the default settings ("accurate" on case 5), then predictions while it trains.
TRAIN=$(post /v1/models "{\"simulation\":$CASE5,\"preset\":\"accurate\"}" | field 'd["id"]') || exit 1
wait_status "$TRAIN" running || exit 1
sleep 1
run predict1000_training predict1000
EPS=$(curl -sf "$B/v1/models/$TRAIN" | field 'd["progress"]["epochs_per_s"] or 0')
STATUS=$(curl -sf "$B/v1/models/$TRAIN" | field 'd["status"]')
curl -sf -X POST "$B/v1/models/$TRAIN/cancel" > /dev/null

echo "pendulumd HTTP (wrk -t1 -c$CONNS -d${SECS}s, loopback, --blas-threads $BLAS, $(nproc) cores; healthz and predict 10: medians of $ROUNDS alternating rounds)"
$PY - "$TMP/results" "$EPS" "$STATUS" <<'PYEOF'
import sys
rows = [l.split() for l in open(sys.argv[1]) if l.strip()]
labels = {"healthz": "GET /healthz", "predict10": "POST predict, 10 points",
          "predict1000_idle": "POST predict, 1000 points, idle",
          "predict1000_training": "POST predict, 1000 points, training",
          "simulation_case5": "POST /v1/simulations, case 5, 1001 points"}
print("| %-42s | %10s | %8s | %8s | %6s |" % ("request", "req/s", "p50 ms", "p99 ms", "non-2xx"))
print("|%s|%s|%s|%s|%s|" % ("-" * 44, "-" * 12, "-" * 10, "-" * 10, "-" * 8))
def median(v):
    v = sorted(v)
    return v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])
runs = {}
for name, rps, p50, p99, bad in rows:
    runs.setdefault(name, []).append((float(rps), float(p50), float(p99), int(bad)))
r = {}
for name, rs in runs.items():
    r[name] = tuple(median([x[i] for x in rs]) for i in range(3))
    print("| %-42s | %10.0f | %8.2f | %8.2f | %6d |" % (labels.get(name, name), r[name][0], r[name][1], r[name][2], sum(x[3] for x in rs)))
print("training job during the last run: %s, %.1f epochs/s" % (sys.argv[3], float(sys.argv[2])))
def target(ok, text):
    print(("ok     " if ok else "MISSED ") + text)
if "predict1000_training" in r:
    target(r["predict1000_training"][2] < 20.0, "predict 1000 points while training: p99 %.2f ms < 20 ms" % r["predict1000_training"][2])
if "predict10" in runs and "healthz" in runs:
    pairs = [p[0] / h[0] for h, p in zip(runs["healthz"], runs["predict10"])]
    ratio = median(pairs)
    target(ratio >= 0.5, "predict 10 points: %.0f%% of /healthz throughput (>= 50%%; median of rounds %s)"
           % (100 * ratio, ", ".join("%.0f%%" % (100 * x) for x in pairs)))
PYEOF
grep -i -E "level=(warn|error)" "$TMP/daemon.log" | grep -v token_file | head -5
exit 0
