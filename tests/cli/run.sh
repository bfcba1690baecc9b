#!/bin/sh
# tests/cli/run.sh BUILD_DIR: drives the real `pendulumd simulate` binary:
# output formats, exit codes, and the message for each class of bad spec.
set -u
BIN="$1/pendulumd"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
pass=0 fail=0

ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1: $2"; }

# expect NAME WANT_EXIT SPEC [ARGS...]: run simulate on SPEC (stdin), check the exit code.
expect() {
    name=$1 want=$2 spec=$3; shift 3
    printf '%s' "$spec" | "$BIN" simulate "$@" > "$TMP/out" 2> "$TMP/err"
    got=$?
    if [ "$got" -ne "$want" ]; then bad "$name" "exit $got, want $want; stderr: $(cat "$TMP/err")"; return 1; fi
    return 0
}

# refuse NAME SPEC TEXT [ARGS...]: exit 2 and stderr contains TEXT (the field name).
refuse() {
    rname=$1 rspec=$2 rtext=$3; shift 3
    expect "$rname" 2 "$rspec" "$@" || return 0
    if grep -qF -- "$rtext" "$TMP/err"; then ok "$rname"; else bad "$rname" "stderr lacks '$rtext': $(cat "$TMP/err")"; fi
}

BASE='"t_span":[0,10]'
CASE4='{"y0":{"x":0.3,"theta":1.0,"v":0,"omega":0},"t_span":[0,10],"n_points":1001,"method":"dopri5","rtol":1e-9,"atol":1e-12}'

# --- valid specs --------------------------------------------------------------
if expect json_result 0 "$CASE4"; then
    if /usr/bin/python3 - "$TMP/out" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert d["status"] == "success", d["status"]
assert len(d["t"]) == 1001 and d["t"][0] == 0.0 and d["t"][-1] == 10.0
assert set(d["y"]) == {"x", "theta", "v", "omega"}
assert all(len(d["y"][k]) == 1001 for k in d["y"])
assert d["y"]["x"][0] == 0.3 and d["y"]["theta"][0] == 1.0
assert d["energy"]["max_rel_drift"] < 1e-8
assert d["stats"]["nfev"] > 0 and d["stats"]["naccept"] > 0
assert d["spec"]["method"] == "dopri5" and d["nonfinite"] == 0
PY
    then ok json_result; else bad json_result "document check failed"; fi
fi

if expect csv_result 0 '{"y0":[0.5,2,0,0],"t_span":[0,1],"n_points":11}' --format csv; then
    lines=$(wc -l < "$TMP/out"); head=$(head -n 1 "$TMP/out")
    if [ "$lines" -eq 12 ] && [ "$head" = "t,x,theta,v,omega,energy" ]; then ok csv_result
    else bad csv_result "lines=$lines header=$head"; fi
fi

# A decimal grid comes out as the nearest doubles of its decimals
# (t0 + (t1 - t0) i / (n - 1)), and CSV prints them as the JSON does: the
# shortest text that reads back (0.11, not 0.10999999999999999; dtoa.h:
# Grisu2 carries a digit or two more than the shortest for about 0.1% of
# doubles, so the states are held to that rate).
GRID='{"y0":[0.1,0.5,0,0],"t_span":[0,10],"n_points":1001}'
if expect csv_decimal_grid 0 "$GRID" --format csv &&
    printf '%s' "$GRID" | "$BIN" simulate - > "$TMP/grid.json"; then
    if /usr/bin/python3 - "$TMP/out" "$TMP/grid.json" <<'PY'
import csv, json, sys
rows = list(csv.reader(open(sys.argv[1])))[1:]
doc = json.load(open(sys.argv[2]))
assert len(rows) == 1001
for i, r in enumerate(rows):
    want = repr(round(i / 100, 2)) if i % 100 else repr(float(i // 100))
    assert r[0] == want, (i, r[0], want)
for j, name in enumerate(["x", "theta", "v", "omega"]):
    assert [float(r[j + 1]) for r in rows] == doc["y"][name], name
assert [float(r[5]) for r in rows] == doc["energy"]["values"]
cells = [c for r in rows for c in r[1:]]
longer = sum(c != repr(float(c)) for c in cells)
assert longer <= 0.002 * len(cells), longer
PY
    then ok csv_decimal_grid; else bad csv_decimal_grid "times or cells not shortest round-trip"; fi
fi
# a terminal event: status "event", exit 0 (the run the spec asked for), the grid cut
EV='{"y0":[0.3,1,0,0],"t_span":[0,10],"n_points":101,"events":[{"name":"up","variable":"theta","direction":1,"terminal":2},{"name":"x0","variable":"x"}]}'
if expect terminal_event_exit_0 0 "$EV"; then
    if /usr/bin/python3 - "$TMP/out" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert d["status"] == "event" and d["stop_event"] == "up", d["status"]
assert len(d["events"]["up"]["t"]) == 2 and d["t_end"] == d["events"]["up"]["t"][1]
assert d["t"][-1] <= d["t_end"] < d["t"][-1] + 0.1 and len(d["t"]) == d["n_points"] < 101
assert all(t <= d["t_end"] for t in d["events"]["x0"]["t"])
PY
    then ok terminal_event_exit_0; else bad terminal_event_exit_0 "document check failed"; fi
fi
if expect events_csv 0 "$EV" --format events-csv; then
    head=$(head -n 1 "$TMP/out"); rows=$(($(wc -l < "$TMP/out") - 1))
    if [ "$head" = "event,t,x,theta,v,omega" ] && [ "$rows" -ge 2 ]; then ok events_csv
    else bad events_csv "header=$head rows=$rows"; fi
fi
refuse event_variable "{\"y0\":[0,1,0,0],$BASE,\"events\":[{\"name\":\"a\",\"variable\":\"q\"}]}" "events[0].variable"

printf '%s' "$CASE4" > "$TMP/spec.json"
if "$BIN" simulate "$TMP/spec.json" > "$TMP/a" && printf '%s' "$CASE4" | "$BIN" simulate - > "$TMP/b" &&
    cmp -s "$TMP/a" "$TMP/b"; then ok file_and_stdin_agree; else bad file_and_stdin_agree "outputs differ"; fi

for m in dopri5 rkf45 dop853; do
    if expect "method_$m" 0 "{\"y0\":[0.1,0.2,0,0],$BASE,\"method\":\"$m\",\"n_points\":3}" &&
        grep -q "\"method\":\"$m\"" "$TMP/out"; then ok "method_$m"; fi
done

expect integers_as_reals 0 "{\"y0\":[0,1,0,0],\"t_span\":[0.0,10.0],\"n_points\":1001.0,\"params\":{\"M\":1,\"m\":0.5}}" && ok integers_as_reals
expect t_eval_given 0 "{\"y0\":[0,1,0,0],$BASE,\"t_eval\":[0,0.5,9.75]}" && grep -q '"t":\[0.0,0.5,9.75\]' "$TMP/out" && ok t_eval_given

if expect step_limit_exit_1 1 "{\"y0\":[0.3,1,0,0],$BASE,\"max_steps\":5}" &&
    grep -q '"status":"step_limit"' "$TMP/out" && grep -q "step_limit" "$TMP/err"; then ok step_limit_exit_1; fi

"$BIN" simulate --help > "$TMP/out" 2>&1 && grep -q "usage" "$TMP/out" && ok help || bad help "no usage text"
"$BIN" simulate --bogus < /dev/null > /dev/null 2> "$TMP/err"; [ $? -eq 2 ] && grep -q "unknown option" "$TMP/err" && ok unknown_option || bad unknown_option "exit/message"
"$BIN" simulate /nonexistent.json > /dev/null 2> "$TMP/err"; [ $? -eq 2 ] && grep -q "cannot open" "$TMP/err" && ok missing_file || bad missing_file "exit/message"

# --- bad specs: exit 2, message names the field -------------------------------
refuse malformed_json '{"y0": [1,2' "malformed JSON"
refuse not_an_object '[1,2,3]' "must be a JSON object"
refuse duplicate_key "{\"y0\":[0,1,0,0],\"y0\":[0,1,0,0],$BASE}" "duplicate"
refuse unknown_key "{\"y0\":[0,1,0,0],$BASE,\"tolerance\":1}" "unknown field tolerance"
refuse unknown_param "{\"y0\":[0,1,0,0],$BASE,\"params\":{\"mass\":1}}" "params.mass"
refuse unknown_method "{\"y0\":[0,1,0,0],$BASE,\"method\":\"rk4\"}" "method must be one of"
refuse missing_y0 "{$BASE}" "y0 is required"
refuse missing_t_span '{"y0":[0,1,0,0]}' "t_span is required"
refuse missing_component "{\"y0\":{\"x\":0,\"theta\":1,\"v\":0},$BASE}" "y0.omega is required"
refuse non_numeric_param "{\"y0\":[0,1,0,0],$BASE,\"params\":{\"M\":\"heavy\"}}" "params.M must be a number"
refuse nan_token "{\"y0\":[0,NaN,0,0],$BASE}" "y0[1] must be a finite number, got NaN"
refuse infinity_token "{\"y0\":[0,1,0,0],$BASE,\"params\":{\"k1\":-Infinity}}" "params.k1 must be a finite number"
refuse negative_mass "{\"y0\":[0,1,0,0],$BASE,\"params\":{\"M\":-1}}" "params.M must be a finite number greater than 0"
refuse reversed_span '{"y0":[0,1,0,0],"t_span":[10,0]}' "t_span must be increasing"
refuse empty_span '{"y0":[0,1,0,0],"t_span":[1,1]}' "t_span must be increasing"
refuse too_many_points "{\"y0\":[0,1,0,0],$BASE,\"n_points\":1000000}" "n_points must be between 1 and 100000"
refuse too_many_points_flag "{\"y0\":[0,1,0,0],$BASE,\"n_points\":101}" "n_points must be between 1 and 100" --max-points 100
refuse fractional_points "{\"y0\":[0,1,0,0],$BASE,\"n_points\":10.5}" "n_points must be a whole number"
refuse both_grids "{\"y0\":[0,1,0,0],$BASE,\"n_points\":3,\"t_eval\":[0,1]}" "either n_points or t_eval"
refuse t_eval_order "{\"y0\":[0,1,0,0],$BASE,\"t_eval\":[0,2,1]}" "t_eval must be strictly increasing"
refuse t_eval_outside "{\"y0\":[0,1,0,0],$BASE,\"t_eval\":[0,11]}" "t_eval must lie within t_span"
refuse rtol_range "{\"y0\":[0,1,0,0],$BASE,\"rtol\":0}" "rtol must be in"
refuse atol_negative "{\"y0\":[0,1,0,0],$BASE,\"atol\":-1}" "atol must be >= 0"
refuse bad_format '{}' "--format must be json, csv or events-csv" --format xml

# --- fit: the least-squares fit offline, data from a CSV file or inline -----------
SIMSPEC='{"params":{"M":1.3,"m":0.4,"k1":3.0,"k2":5.1,"c_x":0.05,"c_theta":0.03},"y0":{"x":0.1,"theta":0.55,"v":0,"omega":0},"t_span":[0,8],"n_points":161,"method":"dop853","rtol":1e-11,"atol":1e-13}'
printf '%s' "$SIMSPEC" | "$BIN" simulate > "$TMP/truth.json" 2> "$TMP/err"
/usr/bin/python3 - "$TMP/truth.json" "$TMP/run.csv" <<'PY'
import json, sys, random
d = json.load(open(sys.argv[1])); random.seed(3)
with open(sys.argv[2], "w") as f:
    f.write("t,x,theta\n")
    for i, t in enumerate(d["t"]):
        if 3.0 < t < 4.0: continue  # a gap
        x = "" if i % 13 == 4 else repr(d["y"]["x"][i] + random.gauss(0, 0.001))
        f.write("%r,%s,%r\n" % (t, x, d["y"]["theta"][i] + random.gauss(0, 0.002)))
PY
FIT='"params":{"M":1.3,"m":0.4,"k2":5.1},"y0":{"x":0.1,"theta":0.55,"v":0,"omega":0},"initial":{"k1":2.8,"c_x":0.04,"c_theta":0.02}'
printf '{"dataset":"%s",%s,"free":["k1","c_x","c_theta","y0.theta"]}' "$TMP/run.csv" "$FIT" > "$TMP/fit.json"
if "$BIN" fit "$TMP/fit.json" --residuals > "$TMP/out" 2> "$TMP/err" && /usr/bin/python3 - "$TMP/out" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert d["status"] == "succeeded" and d["identifiable"], d
e = d["estimates"]
assert abs(e["k1"]["value"] - 3.0) < 5 * e["k1"]["stderr"] + 1e-3, e["k1"]
assert abs(e["c_x"]["value"] - 0.05) < 0.01 and set(d["residual_rms"]) == {"x", "theta"}
assert d["ci95"]["distribution"] == "student_t" and len(d["residuals"]["runs"][0]["x"]) > 100
PY
then ok fit_csv_file; else bad fit_csv_file "$(cat "$TMP/err") $(head -c 300 "$TMP/out")"; fi
printf '{"dataset":{"t":[0,1,2],"y":{"x":[0,0.1,0.2]}},"free":["k1","k2"]}' > "$TMP/bad.json"
"$BIN" fit "$TMP/bad.json" > /dev/null 2> "$TMP/err"
[ $? -eq 2 ] && grep -q "k1 and k2 enter the model only as k1 + k2" "$TMP/err" && ok fit_k1_k2_refused || bad fit_k1_k2_refused "$(cat "$TMP/err")"
printf '{"dataset_id":"ds_1","free":["k1"]}' | "$BIN" fit - > /dev/null 2> "$TMP/err"
[ $? -eq 2 ] && grep -q "only accepted by the daemon" "$TMP/err" && ok fit_needs_inline_data || bad fit_needs_inline_data "$(cat "$TMP/err")"
printf '{"dataset":"/nonexistent.csv","free":["k1"]}' | "$BIN" fit - > /dev/null 2> "$TMP/err"
[ $? -eq 2 ] && grep -q "cannot open" "$TMP/err" && ok fit_missing_file || bad fit_missing_file "$(cat "$TMP/err")"
printf 't,x\n0,1\n1,1\n' > "$TMP/flat.csv"
printf '{"dataset":"%s","free":["k1","c_x","y0.x","y0.v"]}' "$TMP/flat.csv" | "$BIN" fit - > /dev/null 2> "$TMP/err"
[ $? -eq 2 ] && grep -q "free values" "$TMP/err" && ok fit_too_few_samples || bad fit_too_few_samples "$(cat "$TMP/err")"

# --- sweep: the daemon's sweep code offline -------------------------------------
# Each run's final state must be what `pendulumd simulate` gives for the
# same spec with the varied fields set (the same solver, bit for bit).
SWEEP='{"base":{"y0":[0,0.1,0,0],"t_span":[0,2],"n_points":21},"vary":{"y0.theta":[0.1,0.3],"params.k1":{"linspace":[3,5,3]}}}'
if printf '%s' "$SWEEP" | "$BIN" sweep > "$TMP/sweep.json" 2> "$TMP/err" &&
    printf '%s' "$SWEEP" | "$BIN" sweep --format csv > "$TMP/sweep.csv" &&
    printf '{"y0":[0,0.3,0,0],"t_span":[0,2],"n_points":21,"params":{"k1":4.0}}' | "$BIN" simulate > "$TMP/run4.json" &&
    /usr/bin/python3 - "$TMP/sweep.json" "$TMP/sweep.csv" "$TMP/run4.json" <<'PY'
import csv, json, sys
d = json.load(open(sys.argv[1]))
assert d["n_runs"] == 6 and d["mode"] == "grid" and d["grid"] == {"axes": ["y0.theta", "params.k1"], "shape": [2, 3]}, d
c = d["columns"]
assert c["y0.theta"] == [0.1, 0.1, 0.1, 0.3, 0.3, 0.3] and c["params.k1"] == [3.0, 4.0, 5.0] * 2, c
run = json.load(open(sys.argv[3]))
for k in ("x", "theta", "v", "omega"):
    assert c["final." + k][4] == run["y"][k][-1], (k, c["final." + k][4], run["y"][k][-1])
rows = list(csv.DictReader(open(sys.argv[2])))
assert len(rows) == 6 and float(rows[4]["final.theta"]) == c["final.theta"][4] and rows[4]["status"] == "success"
PY
then ok sweep_offline_matches_simulate; else bad sweep_offline_matches_simulate "$(cat "$TMP/err")"; fi
printf '{"base":{"y0":[0,0.1,0,0],"t_span":[0,1]},"vary":{"params.k9":[1]}}' | "$BIN" sweep > /dev/null 2> "$TMP/err"
[ $? -eq 2 ] && grep -q "vary.params.k9" "$TMP/err" && ok sweep_offline_names_the_field || bad sweep_offline_names_the_field "$(cat "$TMP/err")"
"$BIN" sweep --format xml < /dev/null > /dev/null 2> "$TMP/err"; [ $? -eq 2 ] && ok sweep_offline_bad_format || bad sweep_offline_bad_format "$(cat "$TMP/err")"
# --- a simulation request's own fields, t_eval as the span, errors at once ------
if expect named_run 0 '{"y0":[0.05,0.05,0,0],"t_eval":[0,0.5,1],"name":"cli-run","store":false}' &&
    /usr/bin/python3 - "$TMP/out" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert d["name"] == "cli-run" and d["t"] == [0, 0.5, 1] and d["spec"]["t_span"] == [0, 1], d
PY
then ok named_run_t_eval_span; else bad named_run_t_eval_span "$(head -c 300 "$TMP/out")"; fi
refuse bad_name '{"y0":[0,1,0,0],"t_span":[0,1],"name":"a b"}' "name must be a string of 1 to 64"
if expect params_at_once 2 '{"y0":[0,1,0,0],"t_span":[0,1],"params":{"M":-1,"k":5}}' &&
    grep -qF "unknown field params.k (did you mean k1 or k2?)" "$TMP/err" &&
    grep -qF "params.M must be a finite number greater than 0" "$TMP/err"; then ok params_at_once
else bad params_at_once "$(cat "$TMP/err")"; fi

# --- docs/CLIENT.md's quick example: the file it trains, trained offline ---------
# (pendulumd train is the daemon's trainer; pendulumctl sends the same body).
# Held to a budget of work, not of time: few epochs, one window, a short span.
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
QUICK="$ROOT/client/examples/quick-train.json"
if grep -qF "pendulumctl train client/examples/quick-train.json --wait   # quick: about 1 s" \
    "$ROOT/docs/CLIENT.md" && /usr/bin/python3 - "$QUICK" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
t = s["training"]
work = t["windows"] * (t["pretrain_epochs"] + t["physics_epochs"] + t["lbfgs_iterations"])
assert work <= 1000 and s["network"]["width"] * s["network"]["hidden_layers"] <= 64, (work, s)
assert s["simulation"]["t_span"][1] - s["simulation"]["t_span"][0] <= 2, s
PY
then ok quick_example_is_small; else bad quick_example_is_small "docs/CLIENT.md or $QUICK"; fi
now() { /usr/bin/python3 -c 'import time; print(time.time())'; }
t0=$(now)
if "$BIN" train "$QUICK" --out "$TMP/quick.bin" > "$TMP/out" 2> "$TMP/err" &&
    /usr/bin/python3 - "$TMP/out" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert d["status"] == "succeeded" and d["metrics"]["theta"]["rel_l2"] < 0.1, d
PY
then ok "quick_example_trains ($(/usr/bin/python3 -c "print('%.1f' % ($(now) - $t0))") s here)"
else bad quick_example_trains "$(tail -c 300 "$TMP/err") $(head -c 300 "$TMP/out")"; fi

echo "cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
