# tests/ctl/data.sh: pendulumctl's dataset and fit subcommands (sourced by
# tests/ctl/run.sh, with its daemon, $C, $TMP, expect, jcheck, ok and bad).
# A synthetic damped run from the daemon itself, noise of known sigma on x
# and theta; the fit must recover the truth within 3 standard errors.

TRUTH='{"M": 1.3, "m": 0.4, "k1": 3.0, "k2": 5.1, "l": 1.0, "g": 9.81, "c_x": 0.05, "c_theta": 0.03}'
/usr/bin/python3 - "$TMP/run.csv" "$TMP/run.json" "$TMP/simspec.json" "$TRUTH" <<'PY'
import json, sys
import numpy as np
rng = np.random.default_rng(11)
t = np.concatenate([[0.0], np.sort(rng.uniform(0.01, 8.0, 199))])
spec = {"params": json.loads(sys.argv[4]), "y0": {"x": 0.1, "theta": 0.55, "v": 0, "omega": 0},
        "t_span": [0.0, float(t[-1])], "t_eval": [float(v) for v in t], "method": "dop853", "rtol": 1e-11, "atol": 1e-13}
json.dump(spec, open(sys.argv[3], "w"))
PY
expect 0 "$C" simulate "$TMP/simspec.json" --json || bad data_truth "$(cat "$TMP/err")"
/usr/bin/python3 - "$TMP/out" "$TMP/run.csv" "$TMP/run.json" <<'PY'
import json, sys
import numpy as np
sim = json.load(open(sys.argv[1]))
rng = np.random.default_rng(12)
x = np.array(sim["y"]["x"]) + rng.normal(0, 0.001, sim["n_points"])
th = np.array(sim["y"]["theta"]) + rng.normal(0, 0.002, sim["n_points"])
with open(sys.argv[2], "w") as f:
    f.write("t,x,theta\n")
    for i, t in enumerate(sim["t"]):
        f.write("%r,%s,%r\n" % (t, "" if i % 23 == 7 else repr(float(x[i])), float(th[i])))
json.dump({"name": "from-json", "t": sim["t"][:50], "y": {"x": [float(v) for v in x[:50]]}}, open(sys.argv[3], "w"))
PY

expect 0 "$C" dataset upload "$TMP/run.csv" --name bench-07 --sigma x=0.001,theta=0.002 \
    && grep -q "^points *200" "$TMP/out" && grep -q "^columns *x, theta" "$TMP/out" && grep -q "^sigma *x=0.001" "$TMP/out" \
    && grep -q "^name *bench-07" "$TMP/out" && ok dataset_upload_csv || bad dataset_upload_csv "$(cat "$TMP/out" "$TMP/err")"
DS=$(sed -n 's/^id  *//p' "$TMP/out")
expect 0 "$C" dataset upload "$TMP/run.json" --name renamed --sigma x=0.003 --json \
    && jcheck 'd["name"] == "renamed" and d["n_points"] == 50 and d["columns"] == ["x"] and d["sigma"] == {"x": 0.003}' \
    && ok dataset_upload_json_with_overrides || bad dataset_upload_json_with_overrides "$(cat "$TMP/out" "$TMP/err")"
DS2=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["id"])' "$TMP/out")
expect 0 "$C" dataset list && grep -q "^$DS  *bench-07 .* 200  *x, theta$" "$TMP/out" && grep -q "^$DS2  *renamed" "$TMP/out" \
    && ok dataset_list || bad dataset_list "$(cat "$TMP/out")"
expect 0 "$C" dataset list --limit 1 --json && jcheck "[i['id'] for i in d['items']] == ['$DS2']" \
    && ok dataset_list_limit_json || bad dataset_list_limit_json "$(cat "$TMP/out")"
expect 0 "$C" dataset get "$DS" && grep -q "^missing *x: 9" "$TMP/out" && grep -q "^t_span *0 \.\. " "$TMP/out" \
    && ok dataset_get || bad dataset_get "$(cat "$TMP/out")"
expect 0 "$C" dataset get "$DS" --csv && [ "$(head -n 1 "$TMP/out")" = "t,x,theta" ] && [ "$(wc -l < "$TMP/out")" -eq 201 ] \
    && ok dataset_get_csv || bad dataset_get_csv "$(head -n 3 "$TMP/out")"
expect 0 "$C" dataset get "$DS" --json && jcheck 'len(d["t"]) == 200 and d["y"]["x"][7] is None' \
    && ok dataset_get_json || bad dataset_get_json ""
printf 't,x\n0,0.1\n0.2,0.2\n0.1,0.3\n' > "$TMP/bad.csv"
expect 1 "$C" dataset upload "$TMP/bad.csv" && grep -q "Unprocessable" "$TMP/err" && grep -q "^  t\[2\]: " "$TMP/err" \
    && ok dataset_upload_refused_names_the_field || bad dataset_upload_refused_names_the_field "$(cat "$TMP/err")"
expect 1 "$C" dataset upload "$TMP/run.csv" --sigma x=-1 && grep -q "^  sigma.x: " "$TMP/err" \
    && ok dataset_upload_bad_sigma_value_exit_1 || bad dataset_upload_bad_sigma_value_exit_1 "$(cat "$TMP/err")"
expect 2 "$C" dataset upload "$TMP/run.csv" --sigma x0.1 && grep -q "is not NAME=NUMBER" "$TMP/err" \
    && ok dataset_upload_sigma_form_exit_2 || bad dataset_upload_sigma_form_exit_2 "$(cat "$TMP/err")"
expect 2 "$C" dataset upload "$TMP/none.csv" && grep -q "cannot open" "$TMP/err" && ok dataset_upload_missing_file_exit_2 || bad dataset_upload_missing_file_exit_2 ""
expect 2 "$C" dataset frobnicate && grep -q "dataset what?" "$TMP/err" && ok dataset_usage_exit_2 || bad dataset_usage_exit_2 ""
expect 1 "$C" dataset get ds_nope && grep -q "Not Found (404)" "$TMP/err" && ok dataset_get_unknown_exit_1 || bad dataset_get_unknown_exit_1 ""

cat > "$TMP/fit.json" <<EOF2
{"dataset_id": "$DS", "params": {"M": 1.3, "m": 0.4, "k2": 5.1, "g": 9.81},
 "y0": {"x": 0.1, "theta": 0.55, "v": 0, "omega": 0}, "free": ["k1", "l", "c_x", "c_theta", "y0.x", "y0.theta"],
 "initial": {"k1": 2.9, "l": 1.05, "c_x": 0.04, "c_theta": 0.025}, "bounds": {"l": [0.1, 5]}, "method": "least_squares"}
EOF2
expect 0 "$C" fit "$TMP/fit.json" --wait --interval 0.1 && grep -q "^fit=fit_[0-9a-f]* status=" "$TMP/err" \
    && jcheck 'd["status"] == "succeeded" and all(abs(d["estimates"][k]["value"] - v) < 3 * d["estimates"][k]["stderr"] for k, v in {"k1": 3.0, "l": 1.0, "c_x": 0.05, "c_theta": 0.03, "y0.x": 0.1, "y0.theta": 0.55}.items())' \
    && ok fit_wait_recovers_the_truth || bad fit_wait_recovers_the_truth "$(head -c 600 "$TMP/out") $(cat "$TMP/err")"
FIT=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["id"])' "$TMP/out" 2> /dev/null)
expect 0 "$C" fit get "$FIT" && jcheck "d['id'] == '$FIT' and d['status'] == 'succeeded' and d['simulation_id'].startswith('sim_')" \
    && ok fit_get || bad fit_get "$(head -c 300 "$TMP/out")"
expect 0 "$C" fit - < "$TMP/fit.json" && jcheck 'd["id"].startswith("fit_") and d["status"] in ("queued", "running", "succeeded")' \
    && ok fit_queue_stdin || bad fit_queue_stdin "$(head -c 300 "$TMP/out")"
FIT2=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["id"])' "$TMP/out" 2> /dev/null)
expect 0 "$C" fit wait "$FIT2" --interval 0.1 && jcheck 'd["status"] == "succeeded"' && ok fit_wait_id || bad fit_wait_id "$(cat "$TMP/err")"
expect 0 "$C" status "$FIT2" && jcheck "d['id'] == '$FIT2' and d['status'] == 'succeeded'" \
    && expect 0 "$C" wait "$FIT2" && jcheck "d['id'] == '$FIT2'" && grep -q "^fit=$FIT2 status=succeeded" "$TMP/err" \
    && ok status_wait_route_fits || bad status_wait_route_fits "$(cat "$TMP/out") $(cat "$TMP/err")"
/usr/bin/python3 -c 'import json, sys; d = json.load(open(sys.argv[1])); d["free"] = ["k1", "k2"]; d.pop("initial"); json.dump(d, open(sys.argv[2], "w"))' "$TMP/fit.json" "$TMP/fit_k1k2.json"
expect 1 "$C" fit "$TMP/fit_k1k2.json" && grep -q "^  free: .*k1 + k2" "$TMP/err" && ok fit_refused_names_the_field || bad fit_refused_names_the_field "$(cat "$TMP/err")"
/usr/bin/python3 -c 'import json, sys; d = json.load(open(sys.argv[1])); d["max_iter"] = 1; json.dump(d, open(sys.argv[2], "w"))' "$TMP/fit.json" "$TMP/fit_short.json"
expect 1 "$C" fit "$TMP/fit_short.json" --wait --interval 0.1 && grep -q "^pendulumctl fit: fit fit_[0-9a-f]* failed: " "$TMP/err" \
    && jcheck 'd["status"] == "failed"' && ok fit_failed_exit_1 || bad fit_failed_exit_1 "$(cat "$TMP/err")"
expect 1 "$C" fit get fit_nope && grep -q "Not Found (404)" "$TMP/err" && ok fit_get_unknown_exit_1 || bad fit_get_unknown_exit_1 ""
expect 2 "$C" fit && grep -q "fit what?" "$TMP/err" && ok fit_usage_exit_2 || bad fit_usage_exit_2 ""
expect 2 "$C" fit "$TMP/none.json" && ok fit_missing_file_exit_2 || bad fit_missing_file_exit_2 ""

expect 1 "$C" dataset delete "$DS" && grep -q "Conflict (409)" "$TMP/err" && grep -q -- "--cascade deletes those fits too" "$TMP/err" \
    && ok dataset_delete_in_use_exit_1 || bad dataset_delete_in_use_exit_1 "$(cat "$TMP/err")"
expect 0 "$C" dataset delete "$DS" --cascade && grep -q "^deleted $DS" "$TMP/out" && ok dataset_delete_cascade || bad dataset_delete_cascade "$(cat "$TMP/err")"
expect 1 "$C" fit get "$FIT" && ok dataset_cascade_took_the_fits || bad dataset_cascade_took_the_fits ""

# simulate shows what a spec asked for beyond the trajectory
expect 0 "$C" simulate --case case1 --t-end 1 --n-points 11 --set 'sensitivities=["k1","y0.theta"]' \
    && grep -q "^sensitivities *k1, y0.theta" "$TMP/out" && ok simulate_shows_sensitivities || bad simulate_shows_sensitivities "$(cat "$TMP/out" "$TMP/err")"
expect 0 "$C" simulate --case case1 --t-end 1 --n-points 11 --set 'sensitivities=["k1"]' --json \
    && jcheck 'list(d["sensitivities"]) == ["k1"] and len(d["sensitivities"]["k1"]["theta"]) == 11' \
    && ok simulate_sensitivities_json || bad simulate_sensitivities_json ""

printf '{"y0": [0.1, 0.8, 0, 0.5], "t_span": [0, 10], "n_points": 101, "params": {"c_x": 0.2, "c_theta": 0.05}, "events": [{"name": "theta_up", "variable": "theta", "direction": 1}, {"name": "third", "variable": "omega", "direction": -1, "terminal": 3}]}' > "$TMP/events.json"
expect 0 "$C" simulate "$TMP/events.json" && grep -q "^event *theta_up: [0-9][0-9]*, first at t=" "$TMP/out" \
    && grep -q "^event *third: 3, first at t=" "$TMP/out" && grep -q "^stopped by *third" "$TMP/out" \
    && grep -q "^status *event" "$TMP/out" && ok simulate_shows_events || bad simulate_shows_events "$(cat "$TMP/out" "$TMP/err")"

if ! ldd "$C" 2> /dev/null | grep -q libasan && command -v valgrind > /dev/null 2>&1; then
    vg() { valgrind -q --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite,indirect "$@"; }
    expect 0 vg "$C" dataset upload "$TMP/run.csv" --sigma x=0.001,theta=0.002 && expect 0 vg "$C" dataset list \
        && expect 0 vg "$C" dataset upload "$TMP/run.json" --name n && expect 2 vg "$C" dataset upload "$TMP/run.csv" --sigma x= \
        && expect 1 vg "$C" fit "$TMP/fit_k1k2.json" && expect 1 vg "$C" fit get fit_nope \
        && ok data_valgrind_clean || bad data_valgrind_clean "$(head -c 2000 "$TMP/err")"
fi
