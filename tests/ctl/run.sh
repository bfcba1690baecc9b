#!/bin/sh
# tests/ctl/run.sh BUILD_DIR: pendulumctl against a real daemon (free
# loopback port, temporary SQLite file, bearer token): every subcommand in
# its table, --json and --csv forms, error display (the problem's title and
# field messages), the exit codes (1 server/job, 2 usage, 3 connection),
# `wait` in non-terminal mode, sweeps, versions, tags and comparisons
# (exp.sh), and one valgrind run of a few subcommands.
# Trainings are tiny (one hidden layer of 8, a few hundred epochs).
# Prints "N passed, N failed" last.
set -u
BUILD="$1"
C="$BUILD/pendulumctl"
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
TMP=$(mktemp -d)
DPID=
. "$HERE/lib.sh"
trap 'stop_daemon; rm -rf "$TMP"' EXIT
trap 'exit 1' INT TERM HUP PIPE # through the EXIT trap: never leave a daemon behind

if [ ! -x "$C" ]; then
    bad build "no $C (build it with make)"
    summary
    exit 1
fi
start_daemon || { bad daemon_start "see above"; summary; exit 1; }

TINY="--hidden-layers 1 --width 8 --pretrain-epochs 200 --physics-epochs 100 --lbfgs-iterations 10 --collocation 32 --windows 1"

# ---- offline: cases, usage ------------------------------------------------------

expect 0 "$C" cases --json && /usr/bin/python3 - "$TMP/out" "$ROOT/data/cases.json" <<'PY' && ok cases_match_data_file || bad cases_match_data_file "compiled cases differ from data/cases.json"
import json, sys
got, want = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert got["params"] == want["params"] and got["t_span"] == want["t_span"] and got["n_points"] == want["n_points"]
assert [(c["name"], c["y0"], c["note"]) for c in got["cases"]] == [(c["name"], c["y0"], c["note"]) for c in want["cases"]]
PY
expect 0 "$C" cases && grep -q "^case4 .*high energy" "$TMP/out" && ok cases_table || bad cases_table "$(cat "$TMP/out")"
expect 0 "$C" --help && grep -q "simulate" "$TMP/out" && grep -q "Exit status" "$TMP/out" && ok help || bad help "no usage"
expect 0 "$C" train --help && grep -q -- "--lr R" "$TMP/out" && grep -q -- "--theta0 RAD" "$TMP/out" && ok command_help || bad command_help "$(cat "$TMP/out")"
expect 2 "$C" && ok no_command_exit_2 || bad no_command_exit_2 ""
expect 2 "$C" frobnicate && grep -q "unknown command" "$TMP/err" && ok unknown_command_exit_2 || bad unknown_command_exit_2 ""
expect 2 "$C" list --bogus && grep -q "unknown option '--bogus'" "$TMP/err" && ok unknown_flag_exit_2 || bad unknown_flag_exit_2 ""
expect 2 "$C" simulate --theta0 abc && grep -q "theta0 must be a number" "$TMP/err" && ok bad_number_exit_2 || bad bad_number_exit_2 ""
expect 2 "$C" simulate --case case9 && grep -q "no standard case 'case9'" "$TMP/err" && ok unknown_case_exit_2 || bad unknown_case_exit_2 ""
expect 2 "$C" simulate --case case1 --json --csv && ok json_and_csv_exit_2 || bad json_and_csv_exit_2 ""
expect 2 "$C" train && grep -q "train on what" "$TMP/err" && ok train_without_source_exit_2 || bad train_without_source_exit_2 ""
expect 2 "$C" train "$TMP/missing.json" && ok train_missing_spec_file_exit_2 || bad train_missing_spec_file_exit_2 ""

# ---- connection and auth ---------------------------------------------------------

DEAD=$(free_port)
expect 3 "$C" --server "http://127.0.0.1:$DEAD" list && grep -q "cannot reach the server" "$TMP/err" \
    && ok connection_refused_exit_3 || bad connection_refused_exit_3 ""
expect 0 env PENDULUMD_URL="http://127.0.0.1:$DEAD" "$C" --server "$PENDULUMD_URL" health \
    && ok server_flag_over_env || bad server_flag_over_env ""
expect 1 env PENDULUMD_TOKEN= "$C" list && grep -q "Unauthorized (401)" "$TMP/err" \
    && ok missing_token_401_exit_1 || bad missing_token_401_exit_1 "$(cat "$TMP/err")"
expect 1 "$C" --token wrong-token-wrong-token list && grep -q "(401)" "$TMP/err" \
    && ok wrong_token_exit_1 || bad wrong_token_exit_1 ""
expect 0 env PENDULUMD_TOKEN= "$C" health && grep -qx ok "$TMP/out" && ok health_open || bad health_open ""
expect 0 "$C" health --ready --json && jcheck 'isinstance(d, dict)' && ok health_ready_json || bad health_ready_json ""

# ---- simulate ---------------------------------------------------------------------

expect 0 "$C" simulate --case case4 --t-end 2 --n-points 21 && grep -q "^status *success" "$TMP/out" \
    && grep -q "^y0 *x=0.3 theta=1 v=0 omega=0" "$TMP/out" && ok simulate_case_table || bad simulate_case_table "$(cat "$TMP/out")"
SIM=$(sed -n 's/^id  *//p' "$TMP/out")
expect 0 "$C" simulate --case case4 --t-end 2 --n-points 21 --json \
    && jcheck 'd["n_points"] == 21 and len(d["t"]) == 21 and d["spec"]["y0"]["theta"] == 1.0 and d["spec"]["params"]["k1"] == 5.0' \
    && ok simulate_json || bad simulate_json "$(head -c 300 "$TMP/out")"
expect 0 "$C" simulate --x0 0.1 --theta0 0.2 --omega0 0.5 --method rkf45 --rtol 1e-6 --atol 1e-9 --t-end 1 --n-points 11 --json \
    && jcheck 'd["spec"]["y0"] == {"x": 0.1, "theta": 0.2, "v": 0.0, "omega": 0.5} and d["spec"]["method"] == "rkf45" and d["spec"]["rtol"] == 1e-6 and d["spec"]["atol"] == [1e-9] * 4 and d["spec"]["t_span"] == [0.0, 1.0]' \
    && ok simulate_flags || bad simulate_flags "$(head -c 400 "$TMP/out")"
printf '{"y0": {"x": 0, "theta": 0.4, "v": 0, "omega": 0}, "t_span": [0, 3], "n_points": 7}' > "$TMP/spec.json"
expect 0 "$C" simulate "$TMP/spec.json" --theta0 0.5 --set params.c_theta=0.1 --json \
    && jcheck 'd["spec"]["y0"]["theta"] == 0.5 and d["spec"]["params"]["c_theta"] == 0.1 and d["n_points"] == 7' \
    && ok simulate_spec_file_and_overrides || bad simulate_spec_file_and_overrides "$(head -c 300 "$TMP/out")"
expect 0 "$C" simulate - --json < "$TMP/spec.json" && jcheck 'd["spec"]["t_span"] == [0.0, 3.0]' \
    && ok simulate_stdin || bad simulate_stdin ""
expect 0 "$C" simulate --case case1 --t-end 1 --n-points 5 --csv && [ "$(head -n 1 "$TMP/out")" = "t,x,theta,v,omega,energy" ] \
    && [ "$(wc -l < "$TMP/out")" -eq 6 ] && ok simulate_csv || bad simulate_csv "$(cat "$TMP/out")"
expect 0 "$C" simulate --case case2 --t-end 1 --n-points 3 --request-id ctl-rid-1 --json && R1=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["id"])' "$TMP/out")
expect 0 "$C" simulate --case case2 --t-end 1 --n-points 3 --request-id ctl-rid-1 --json && jcheck "d['id'] == '${R1:-?}'" \
    && ok simulate_request_id_retry || bad simulate_request_id_retry ""
expect 1 "$C" simulate --n-points 0 --method nope && grep -q "^pendulumctl: Unprocessable Content (422): " "$TMP/err" \
    && grep -q "^  n_points: " "$TMP/err" && grep -q "^  method: method must be one of" "$TMP/err" \
    && ok simulate_problem_fields_exit_1 || bad simulate_problem_fields_exit_1 "$(cat "$TMP/err")"
# the detail repeats the first field message ("2 invalid fields: ..."): said once, on its field's line
expect 1 "$C" simulate --n-points 0 --method nope && [ "$(head -n 1 "$TMP/err")" = "pendulumctl: Unprocessable Content (422): 2 invalid fields" ] \
    && [ "$(grep -c "n_points must be between" "$TMP/err")" -eq 1 ] && ok problem_first_field_message_once || bad problem_first_field_message_once "$(cat "$TMP/err")"
expect 1 "$C" simulate --n-points 0 && [ "$(grep -c "n_points must be between" "$TMP/err")" -eq 1 ] \
    && grep -q "^  n_points: n_points must be between" "$TMP/err" && ok problem_one_field_message_once || bad problem_one_field_message_once "$(cat "$TMP/err")"
expect 1 "$C" simulate --n-points 0 --json && jcheck 'd["status"] == 422 and d["errors"][0]["field"] == "n_points"' \
    && grep -q "(422)" "$TMP/err" && ok problem_json_for_scripts || bad problem_json_for_scripts "$(cat "$TMP/out")"
expect 2 "$C" simulate --set 'y0[7]=1' && grep -q "cannot set 'y0\[7\]'" "$TMP/err" && ok set_bad_path_exit_2 || bad set_bad_path_exit_2 "$(cat "$TMP/err")"

# ---- status, list --------------------------------------------------------------------

expect 0 "$C" status "$SIM" && grep -q "^id *$SIM" "$TMP/out" && grep -q "^energy" "$TMP/out" \
    && ok status_simulation || bad status_simulation "$(cat "$TMP/out")"
expect 0 "$C" status "$SIM" --json && jcheck "d['id'] == '$SIM' and len(d['t']) == 21" && ok status_simulation_json || bad status_simulation_json ""
expect 0 "$C" status "$SIM" --csv && [ "$(wc -l < "$TMP/out")" -eq 22 ] && ok status_simulation_csv || bad status_simulation_csv ""
expect 1 "$C" status sim_doesnotexist && grep -q "Not Found (404)" "$TMP/err" && ok status_unknown_404_exit_1 || bad status_unknown_404_exit_1 ""
expect 0 "$C" list simulations && head -n 1 "$TMP/out" | grep -q "^ID  *CREATED  *STATUS" && grep -q "^$SIM " "$TMP/out" \
    && ok list_simulations_table || bad list_simulations_table "$(cat "$TMP/out")"
expect 0 "$C" list simulations --limit 2 --json && jcheck 'len(d["items"]) == 2' && ok list_limit || bad list_limit ""
expect 0 "$C" list simulations --all --json && jcheck 'len(d["items"]) >= 6' && ok list_all || bad list_all "$(head -c 200 "$TMP/out")"

# ---- train, wait (not a terminal), predict, compare ------------------------------------

expect 0 "$C" train "$SIM" $TINY --lr 0.002 --name ctl-tiny && grep -q "^name *ctl-tiny" "$TMP/out" \
    && grep -Eq "^status *(queued|running|succeeded)" "$TMP/out" && ok train_on_simulation || bad train_on_simulation "$(cat "$TMP/out")"
expect 0 "$C" wait ctl-tiny --interval 0.1 && grep -q "^model=mdl_[0-9a-f]* status=succeeded .*fraction=1.000" "$TMP/out" \
    && ! grep -q "$(printf '\r')" "$TMP/out" && grep -q "^status *succeeded" "$TMP/out" \
    && ok wait_plain_lines_exit_0 || bad wait_plain_lines_exit_0 "$(cat "$TMP/out")"
expect 0 "$C" status ctl-tiny --json && jcheck 'd["spec"]["training"]["lr"] == 0.002 and d["spec"]["network"]["width"] == 8 and d["simulation_id"] is not None' \
    && ok train_flags_in_spec || bad train_flags_in_spec "$(head -c 400 "$TMP/out")"
expect 0 "$C" status ctl-tiny && grep -q "^error against the RK45 reference" "$TMP/out" && grep -Eq "^theta +[0-9]" "$TMP/out" \
    && ok status_model_metrics || bad status_model_metrics "$(cat "$TMP/out")"
printf '{"simulation": {"y0": [0.05, 0.05, 0, 0], "t_span": [0, 1], "n_points": 21}, "name": "ctl-spec"}' > "$TMP/train.json"
expect 0 "$C" train "$TMP/train.json" $TINY --t-end 2 --wait --json && jcheck 'd["status"] == "succeeded" and d["name"] == "ctl-spec" and d["spec"]["simulation"]["t_span"] == [0.0, 2.0]' \
    && ok train_spec_file_wait_json || bad train_spec_file_wait_json "$(head -c 300 "$TMP/out") $(cat "$TMP/err")"
expect 0 "$C" train --case case3 --t-end 1 --n-points 21 $TINY --set training.seed=7 --json \
    && jcheck 'd["spec"]["simulation"]["y0"]["v"] == 0.5 and d["spec"].get("training", {}).get("seed", 7) == 7' \
    && ok train_case || bad train_case "$(head -c 300 "$TMP/out")"
expect 2 "$C" train "$SIM" --theta0 1 && grep -q "need --case" "$TMP/err" && ok train_sim_flags_need_case || bad train_sim_flags_need_case ""
expect 1 "$C" train sim_nosuchthing $TINY && grep -q "^  simulation_id: " "$TMP/err" && ok train_unknown_simulation_exit_1 || bad train_unknown_simulation_exit_1 "$(cat "$TMP/err")"
expect 1 "$C" train "$SIM" --width -3 && grep -q "(422)" "$TMP/err" && grep -q "width" "$TMP/err" && ok train_invalid_exit_1 || bad train_invalid_exit_1 "$(cat "$TMP/err")"

expect 0 "$C" predict ctl-tiny --n-points 5 && head -n 1 "$TMP/out" | grep -q "^t  *x  *theta  *v  *omega$" \
    && [ "$(wc -l < "$TMP/out")" -eq 6 ] && ok predict_table_default_span || bad predict_table_default_span "$(cat "$TMP/out")"
expect 0 "$C" predict ctl-tiny --t 0,0.5,1 --csv && [ "$(head -n 1 "$TMP/out")" = "t,x,theta,v,omega" ] \
    && [ "$(wc -l < "$TMP/out")" -eq 4 ] && grep -q "^0,0.29999999999999999,1," "$TMP/out" && ok predict_csv || bad predict_csv "$(cat "$TMP/out")"
expect 0 "$C" predict ctl-tiny --t-end 1 --n-points 3 --json && jcheck 'd["t"] == [0, 0.5, 1] and len(d["y"]["omega"]) == 3' \
    && ok predict_json || bad predict_json "$(cat "$TMP/out")"
expect 1 "$C" predict ctl-tiny --t0 -1 --t-end -0.5 --n-points 2 --json && grep -q "t\[0\]" "$TMP/err" \
    && ok predict_outside_span_refused || bad predict_outside_span_refused "$(cat "$TMP/err")"
expect 0 "$C" predict ctl-tiny --t0 -1 --t-end -0.5 --n-points 2 --json --extrapolate \
    && jcheck 'd["t"] == [-1, -0.5] and d["extrapolated"] == [True, True]' \
    && ok predict_extrapolate_flags || bad predict_extrapolate_flags "$(cat "$TMP/out")"
expect 0 "$C" predict ctl-tiny --t 0.5,3 --extrapolate && grep -q "extrapolated" "$TMP/out" \
    && ok predict_extrapolate_table || bad predict_extrapolate_table "$(cat "$TMP/out")"
expect 2 "$C" predict ctl-tiny --t 0,abc && ok predict_bad_times_exit_2 || bad predict_bad_times_exit_2 ""
expect 0 "$C" compare ctl-tiny && grep -q "^reference *success" "$TMP/out" && grep -q "^component  *mae  *rmse  *max_abs  *rel_l2" "$TMP/out" && grep -Eq "^omega +[0-9]" "$TMP/out" \
    && ok compare_table || bad compare_table "$(cat "$TMP/out")"
expect 0 "$C" compare ctl-tiny --n-points 4 --csv && head -n 1 "$TMP/out" | grep -q "^t,ref_x,.*,pinn_omega,err_x,err_theta,err_v,err_omega$" \
    && [ "$(wc -l < "$TMP/out")" -eq 5 ] && ok compare_csv || bad compare_csv "$(cat "$TMP/out")"
expect 1 "$C" compare ctl-tiny --n-points 0 && grep -q "(422)" "$TMP/err" && ok compare_bad_grid_exit_1 || bad compare_bad_grid_exit_1 "$(cat "$TMP/err")"
expect 0 "$C" compare ctl-tiny --json && jcheck 'set(d["metrics"]) >= {"x", "theta", "v", "omega"} and set(d["metrics"]["theta"]) == {"mae", "rmse", "max_abs", "rel_l2"}' && ok compare_json || bad compare_json ""

# ---- export, import ------------------------------------------------------------------

expect 0 "$C" export ctl-tiny -o "$TMP/tiny.pndmodel" && [ -s "$TMP/tiny.pndmodel" ] && [ ! -e "$TMP/tiny.pndmodel.part" ] \
    && grep -q "^exported ctl-tiny to " "$TMP/out" && ok export_file || bad export_file "$(cat "$TMP/out")"
expect 0 "$C" export ctl-tiny --json -o "$TMP/quote\"d.pndmodel" && cmp -s "$TMP/tiny.pndmodel" "$TMP/quote\"d.pndmodel" \
    && jcheck "d['id'] == 'ctl-tiny' and d['file'] == '$TMP/quote\"d.pndmodel' and d['bytes'] > 0" \
    && ok export_json_escapes || bad export_json_escapes "$(cat "$TMP/out")"
"$C" export ctl-tiny -o - > "$TMP/stdout.pndmodel" 2> "$TMP/err" && cmp -s "$TMP/tiny.pndmodel" "$TMP/stdout.pndmodel" \
    && ok export_stdout || bad export_stdout "differs"
expect 0 "$C" import "$TMP/tiny.pndmodel" --name ctl-imported && grep -q "^status *succeeded" "$TMP/out" \
    && ok import || bad import "$(cat "$TMP/out")"
expect 0 "$C" predict ctl-imported --t 0,0.5 --json && "$C" predict ctl-tiny --t 0,0.5 --json > "$TMP/orig.json" \
    && jcheck "d['y'] == json.load(open('$TMP/orig.json'))['y']" && ok imported_predicts_the_same || bad imported_predicts_the_same ""
expect 0 "$C" predict ctl-imported --json && "$C" predict ctl-tiny --json > "$TMP/orig.json" \
    && jcheck "d['t'] == json.load(open('$TMP/orig.json'))['t'] and d['y'] == json.load(open('$TMP/orig.json'))['y']" \
    && ok predict_imported_knows_its_span || bad predict_imported_knows_its_span "$(cat "$TMP/err")"
expect 1 "$C" import "$TMP/tiny.pndmodel" --name ctl-imported && grep -q "Conflict (409)" "$TMP/err" \
    && grep -q "^  name: a model named ctl-imported exists already" "$TMP/err" && ok import_name_taken_exit_1 || bad import_name_taken_exit_1 "$(cat "$TMP/err")"
expect 1 "$C" import "$TMP/spec.json" && grep -q "^  body: not a usable model file" "$TMP/err" && ok import_garbage_exit_1 || bad import_garbage_exit_1 "$(cat "$TMP/err")"
expect 2 "$C" import "$TMP/none.pndmodel" && ok import_missing_file_exit_2 || bad import_missing_file_exit_2 ""
expect 0 "$C" import - --name ctl-stdin --json < "$TMP/tiny.pndmodel" && jcheck 'd["name"] == "ctl-stdin"' && ok import_stdin || bad import_stdin ""
expect 1 "$C" export sim_nope && ok export_unknown_exit_1 || bad export_unknown_exit_1 ""

# ---- cancel, wait on a cancelled job, timeouts ------------------------------------------

expect 0 "$C" train "$SIM" --hidden-layers 1 --width 8 --pretrain-epochs 5000000 --name ctl-long && ok train_long || bad train_long ""
expect 1 "$C" wait ctl-long --timeout 0.5 --interval 0.1 && grep -q "gave up after 0.5s" "$TMP/err" \
    && ok wait_timeout_exit_1 || bad wait_timeout_exit_1 "$(cat "$TMP/err")"
# one worker, busy with ctl-long: a second training waits in the queue
expect 0 "$C" train "$SIM" $TINY --name ctl-queued && grep -q "^status *queued" "$TMP/out" && ok train_queued || bad train_queued "$(cat "$TMP/out")"
expect 0 "$C" jobs && head -n 1 "$TMP/out" | grep -q "^KIND  *ID  *NAME  *STATE  *POSITION  *PROGRESS  *ESTIMATED START$" \
    && grep -q "^model  *mdl_[0-9a-f]*  *ctl-long  *running  *-  " "$TMP/out" && grep -q "^model  *mdl_[0-9a-f]*  *ctl-queued  *queued  *1  " "$TMP/out" \
    && ok jobs_table || bad jobs_table "$(cat "$TMP/out")"
expect 0 "$C" jobs --json && jcheck '[(i["name"], i["state"], i["queue_position"]) for i in d["items"]] == [("ctl-long", "running", None), ("ctl-queued", "queued", 1)] and "estimated_start" in d["items"][1]' \
    && expect 0 "$C" jobs --limit 1 --json && jcheck '[i["name"] for i in d["items"]] == ["ctl-long"]' \
    && ok jobs_json_limit || bad jobs_json_limit "$(head -c 400 "$TMP/out")"
expect 0 "$C" status ctl-queued && grep -Eq "^queue  *position 1, estimated start (unknown yet|20[0-9-]*T[0-9:.]*Z \(in [0-9.]* s\))$" "$TMP/out" \
    && expect 0 "$C" status ctl-long && ! grep -q "^queue" "$TMP/out" && ok status_queue_place || bad status_queue_place "$(cat "$TMP/out")"
expect 2 "$C" jobs extra && ok jobs_no_arguments_exit_2 || bad jobs_no_arguments_exit_2 ""
expect 0 "$C" delete ctl-queued && ok delete_queued || bad delete_queued ""
expect 0 "$C" cancel ctl-long && grep -q "^name *ctl-long" "$TMP/out" && ok cancel || bad cancel "$(cat "$TMP/out")"
expect 1 "$C" wait ctl-long --interval 0.1 && grep -q "model ctl-long was cancelled" "$TMP/err" \
    && grep -q "status=cancelled" "$TMP/out" && ok wait_cancelled_exit_1 || bad wait_cancelled_exit_1 "$(cat "$TMP/out") $(cat "$TMP/err")"
expect 1 "$C" cancel ctl-long && grep -q "Conflict (409)" "$TMP/err" && ok cancel_finished_exit_1 || bad cancel_finished_exit_1 ""
expect 0 "$C" list models --status cancelled --json && jcheck '[m["name"] for m in d["items"]] == ["ctl-long"]' \
    && ok list_models_by_status || bad list_models_by_status "$(head -c 300 "$TMP/out")"
expect 0 "$C" list && grep -q "^models:" "$TMP/out" && grep -q " ctl-long  *cancelled " "$TMP/out" && ok list_both || bad list_both "$(cat "$TMP/out")"

# A job that fails: wait shows its error and exits 1.
expect 1 "$C" train --case case1 --t-end 1 --n-points 21 --hidden-layers 1 --width 8 --pretrain-epochs 50 \
    --physics-epochs 10 --lbfgs-iterations 1 --lr 1e300 --name ctl-diverges --wait --interval 0.1 \
    && grep -q "^pendulumctl train: model mdl_[0-9a-f]* failed: training diverged" "$TMP/err" \
    && grep -q "status=failed" "$TMP/out" && ok train_wait_failed_exit_1 || bad train_wait_failed_exit_1 "$(cat "$TMP/err")"
expect 1 "$C" wait ctl-diverges && grep -q "model ctl-diverges failed: " "$TMP/err" && ok wait_failed_exit_1 || bad wait_failed_exit_1 ""

# ---- delete ------------------------------------------------------------------------

expect 0 "$C" delete ctl-stdin ctl-long && grep -q "^deleted ctl-long" "$TMP/out" && ok delete_models || bad delete_models "$(cat "$TMP/out")"
expect 1 "$C" status ctl-long && ok deleted_is_gone || bad deleted_is_gone ""
expect 1 "$C" delete ctl-long && grep -q "Not Found (404)" "$TMP/err" && ok delete_unknown_exit_1 || bad delete_unknown_exit_1 ""
expect 1 "$C" delete "$SIM" && grep -q "Conflict (409)" "$TMP/err" && grep -q -- "--cascade deletes them too" "$TMP/err" \
    && ok delete_simulation_with_models_exit_1 || bad delete_simulation_with_models_exit_1 "$(cat "$TMP/err")"
expect 0 "$C" delete "$SIM" --cascade --json && jcheck "d == {'deleted': ['$SIM']}" && ok delete_cascade || bad delete_cascade "$(cat "$TMP/out") $(cat "$TMP/err")"
expect 1 "$C" status ctl-tiny && ok cascade_deleted_models || bad cascade_deleted_models "ctl-tiny survived"

# ---- sweeps, versions, tags, comparisons, filters, wait into a pipe -------------------

. "$HERE/exp.sh"

# ---- datasets and fits ---------------------------------------------------------------

. "$HERE/data.sh"

# ---- valgrind: a few subcommands, no leaks, no errors ------------------------------------

if ldd "$C" 2> /dev/null | grep -q libasan; then
    echo "skip valgrind_clean: $C is an ASan build (the sanitizers check it instead)"
elif command -v valgrind > /dev/null 2>&1; then
    vg() { valgrind -q --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite,indirect "$@"; }
    expect 0 vg "$C" simulate --case case1 --t-end 1 --n-points 5 && expect 0 vg "$C" list --json \
        && expect 0 vg "$C" predict ctl-imported --t 0,1 --csv && expect 1 vg "$C" simulate --n-points 0 \
        && expect 0 vg "$C" train --case case1 --t-end 1 --n-points 11 $TINY --wait --interval 0.2 \
        && expect 3 vg "$C" --server "http://127.0.0.1:$DEAD" status x \
        && expect 0 vg "$C" sweep "$TMP/sweep.json" && expect 0 vg "$C" tag "$SWP" --add vg --remove final \
        && expect 0 vg "$C" compare ctl-exp@1 ctl-exp@3 && expect 0 vg "$C" model versions ctl-exp \
        && ok valgrind_clean || bad valgrind_clean "$(head -c 2000 "$TMP/err")"
else
    echo "skip valgrind_clean: valgrind not installed"
fi

stop_daemon
[ "$DRC" = 0 ] && ok daemon_clean_exit || bad daemon_clean_exit "exit $DRC"
summary
