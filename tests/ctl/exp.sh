# tests/ctl/exp.sh: pendulumctl's sweep, model (versions, retrain,
# aliases), tag, compare of several models, list filters and `wait` into a
# pipe (sourced by tests/ctl/run.sh, with its daemon, $C, $TMP, $TINY,
# expect, jcheck, ok and bad). Trainings are the suite's tiny ones.

# model retrain takes a simulation id; the tiny network then comes through --set
TINY_SET="--set network.hidden_layers=1 --set network.width=8 --set training.pretrain_epochs=200 --set training.physics_epochs=100 --set training.lbfgs_iterations=10 --set training.n_collocation=32 --set training.windows=1"

# ---- sweeps ----------------------------------------------------------------------

printf '{"base": {"y0": [0, 0.1, 0, 0], "t_span": [0, 1], "n_points": 11}, "vary": {"y0.theta": [0.1, 0.2, 0.3], "params.k1": [3, 5]}}' > "$TMP/sweep.json"
expect 0 "$C" sweep "$TMP/sweep.json" && grep -q "^status *succeeded" "$TMP/out" && grep -q "^runs *6 (grid)" "$TMP/out" \
    && grep -q "^y0.theta  *params.k1  *status  *t_end  *final.x" "$TMP/out" && [ "$(grep -c ' success ' "$TMP/out")" -eq 6 ] \
    && ok sweep_table || bad sweep_table "$(cat "$TMP/out") $(cat "$TMP/err")"
expect 0 "$C" sweep "$TMP/sweep.json" --json \
    && jcheck 'd["n_runs"] == 6 and d["columns"]["params.k1"] == [3.0, 5.0] * 3 and d["tags"] == []' \
    && ok sweep_json || bad sweep_json "$(head -c 300 "$TMP/out")"
SWP=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["id"])' "$TMP/out")
expect 0 "$C" sweep "$TMP/sweep.json" --csv && head -n 1 "$TMP/out" | grep -q "^y0.theta,params.k1,status,t_end,final.x," \
    && [ "$(wc -l < "$TMP/out")" -eq 7 ] && ok sweep_csv || bad sweep_csv "$(cat "$TMP/out")"
# offline, the same code: the same CSV byte for byte
"$BUILD/pendulumd" sweep --format csv "$TMP/sweep.json" > "$TMP/offline.csv" 2> "$TMP/err" \
    && cmp -s "$TMP/out" "$TMP/offline.csv" && ok sweep_offline_equals_daemon || bad sweep_offline_equals_daemon "$(diff "$TMP/out" "$TMP/offline.csv" | head -5)"
expect 0 "$C" sweep get "$SWP" --csv && cmp -s "$TMP/out" "$TMP/offline.csv" && ok sweep_get_csv || bad sweep_get_csv ""
expect 0 "$C" sweep run "$SWP" 3 --json && jcheck 'd["run"] == 3 and d["values"] == {"y0.theta": 0.2, "params.k1": 5.0} and len(d["t"]) == 11' \
    && ok sweep_run || bad sweep_run "$(head -c 300 "$TMP/out")"
expect 1 "$C" sweep run "$SWP" 6 && grep -q "(404)" "$TMP/err" && ok sweep_run_out_of_range_exit_1 || bad sweep_run_out_of_range_exit_1 "$(cat "$TMP/err")"
# a job: --async queues it (202); --wait follows it with the shared loop
expect 0 "$C" sweep "$TMP/sweep.json" --async --wait --interval 0.05 --csv && [ "$(wc -l < "$TMP/out")" -eq 7 ] \
    && cmp -s "$TMP/out" "$TMP/offline.csv" && ok sweep_async_wait_csv || bad sweep_async_wait_csv "$(cat "$TMP/out") $(cat "$TMP/err")"
expect 0 "$C" sweep "$TMP/sweep.json" --async --json && jcheck 'd["status"] in ("queued", "running", "succeeded")' \
    && ASW=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["id"])' "$TMP/out") \
    && expect 0 "$C" sweep wait "$ASW" --interval 0.05 && grep -q "^sweep=$ASW status=succeeded runs_done=6 n_runs=6" "$TMP/err" \
    && grep -q "^status *succeeded" "$TMP/out" && ok sweep_wait_plain_lines || bad sweep_wait_plain_lines "$(cat "$TMP/out") $(cat "$TMP/err")"
# status and wait route swp_ ids to the sweeps
expect 0 "$C" status "$SWP" && grep -q "^status *succeeded" "$TMP/out" && grep -q "^runs *6 (grid)" "$TMP/out" \
    && expect 0 "$C" status "$SWP" --json && jcheck "d['id'] == '$SWP' and d['n_runs'] == 6" \
    && expect 0 "$C" status "$SWP" --csv && cmp -s "$TMP/out" "$TMP/offline.csv" \
    && ok status_sweep || bad status_sweep "$(cat "$TMP/out") $(cat "$TMP/err")"
expect 0 "$C" wait "$ASW" --interval 0.05 && grep -q "^sweep=$ASW status=succeeded runs_done=6 n_runs=6" "$TMP/err" \
    && grep -q "^status *succeeded" "$TMP/out" && ok wait_sweep || bad wait_sweep "$(cat "$TMP/out") $(cat "$TMP/err")"
expect 1 "$C" status swp_nosuchsweep && grep -q "Not Found (404)" "$TMP/err" && ok status_unknown_sweep_404 || bad status_unknown_sweep_404 "$(cat "$TMP/err")"
expect 1 "$C" sweep cancel "$SWP" && grep -q "Conflict (409)" "$TMP/err" && ok sweep_cancel_ended_exit_1 || bad sweep_cancel_ended_exit_1 "$(cat "$TMP/err")"
expect 2 "$C" sweep "$TMP/missing-sweep.json" && ok sweep_missing_file_exit_2 || bad sweep_missing_file_exit_2 ""
printf '{"base": {"y0": [0, 0.1, 0, 0], "t_span": [0, 1]}, "vary": {"params.k9": [1]}}' > "$TMP/badsweep.json"
expect 1 "$C" sweep "$TMP/badsweep.json" && grep -q "^  vary.params.k9: " "$TMP/err" && ok sweep_invalid_names_field || bad sweep_invalid_names_field "$(cat "$TMP/err")"

# ---- tags, notes and list filters ------------------------------------------------------

expect 0 "$C" tag "$SWP" --add map-1 --add k1 --notes "k1 by theta0" && grep -q "^tags *map-1, k1" "$TMP/out" \
    && grep -q "^notes *k1 by theta0" "$TMP/out" && ok tag_sweep || bad tag_sweep "$(cat "$TMP/out") $(cat "$TMP/err")"
expect 0 "$C" tag "$SWP" --remove k1 --add final --json && jcheck 'd["tags"] == ["map-1", "final"] and d["notes"] == "k1 by theta0"' \
    && ok tag_add_remove_keeps_others || bad tag_add_remove_keeps_others "$(head -c 300 "$TMP/out")"
expect 0 "$C" tag "$SWP" --clear-notes --json && jcheck 'd["tags"] == ["map-1", "final"] and d["notes"] is None' \
    && ok tag_clear_notes || bad tag_clear_notes ""
expect 0 "$C" sweep list --tag map-1 --json && jcheck "[w['id'] for w in d['items']] == ['$SWP']" \
    && expect 0 "$C" sweep list --tag map-1 --tag final --status succeeded && grep -q "^$SWP .* succeeded .*map-1" "$TMP/out" \
    && expect 0 "$C" sweep list --tag nothere --json && jcheck 'd["items"] == []' \
    && ok sweep_list_filters || bad sweep_list_filters "$(cat "$TMP/out")"
expect 1 "$C" sweep list --name-prefix x && grep -q "^  name_prefix: " "$TMP/err" && ok sweep_list_refused_filter || bad sweep_list_refused_filter "$(cat "$TMP/err")"
expect 1 "$C" tag "$SWP" --add 'no spaces' && grep -q "(422)" "$TMP/err" && grep -q "tags" "$TMP/err" && ok tag_invalid_exit_1 || bad tag_invalid_exit_1 "$(cat "$TMP/err")"
expect 1 "$C" tag swp_nosuchsweep --add a && grep -q "(404)" "$TMP/err" && ok tag_unknown_exit_1 || bad tag_unknown_exit_1 ""

# ---- versions, aliases, comparisons -----------------------------------------------------

expect 0 "$C" simulate --case case1 --t-end 1 --n-points 21 --json && XSIM=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["id"])' "$TMP/out")
expect 0 "$C" tag "$XSIM" --add exp-sim && expect 0 "$C" list simulations --tag exp-sim --json && jcheck "[s['id'] for s in d['items']] == ['$XSIM']" \
    && ok list_simulations_by_tag || bad list_simulations_by_tag "$(head -c 300 "$TMP/out")"
expect 0 "$C" train "$XSIM" $TINY --name ctl-exp --wait --interval 0.05 && ok exp_version_1 || bad exp_version_1 "$(cat "$TMP/err")"
expect 0 "$C" model retrain ctl-exp "$XSIM" $TINY_SET --set training.pretrain_epochs=100 --init-from ctl-exp@1 --wait --interval 0.05 --json \
    && jcheck 'd["version"] == 2 and d["status"] == "succeeded" and d["init_from"]["version"] == 1' \
    && ok model_retrain_init_from || bad model_retrain_init_from "$(head -c 400 "$TMP/out") $(cat "$TMP/err")"
expect 0 "$C" model versions ctl-exp && head -n 1 "$TMP/out" | grep -q "^VERSION  *ID  *STATUS  *CREATED  *ALIASES  *CHANGES" \
    && grep -q "^2  *mdl_.* succeeded .*init_from" "$TMP/out" && grep -q "^1  *mdl_" "$TMP/out" \
    && ok model_versions_table || bad model_versions_table "$(cat "$TMP/out")"
expect 0 "$C" model versions ctl-exp --json && jcheck '[v["version"] for v in d["items"]] == [2, 1]' && ok model_versions_json || bad model_versions_json ""
expect 0 "$C" model alias ctl-exp production 1 && grep -q "^ctl-exp@production -> version 1 (mdl_" "$TMP/out" \
    && expect 0 "$C" model aliases ctl-exp && grep -q "^production  *1  *mdl_" "$TMP/out" \
    && expect 0 "$C" predict ctl-exp@production --t 0,0.5 --json && cp "$TMP/out" "$TMP/by-alias.json" \
    && expect 0 "$C" predict ctl-exp@1 --t 0,0.5 --json && jcheck "d['y'] == json.load(open('$TMP/by-alias.json'))['y']" \
    && ok model_alias_set_and_used || bad model_alias_set_and_used "$(cat "$TMP/out") $(cat "$TMP/err")"
expect 1 "$C" model alias ctl-exp production 9 && grep -q "^  version: " "$TMP/err" && ok model_alias_missing_version_exit_1 || bad model_alias_missing_version_exit_1 "$(cat "$TMP/err")"
expect 2 "$C" model alias ctl-exp production two && ok model_alias_bad_number_exit_2 || bad model_alias_bad_number_exit_2 ""
expect 0 "$C" model alias ctl-exp production --delete && grep -q "^deleted ctl-exp@production" "$TMP/out" \
    && expect 1 "$C" predict ctl-exp@production --t 0 && ok model_alias_delete || bad model_alias_delete "$(cat "$TMP/err")"
expect 0 "$C" tag ctl-exp@2 --add warm --add lr=1e-3 && expect 0 "$C" list models --tag warm --tag lr=1e-3 --status succeeded --json \
    && jcheck '[(m["name"], m["version"]) for m in d["items"]] == [("ctl-exp", 2)]' \
    && expect 0 "$C" list models --name-prefix ctl-ex --json && jcheck '{m["name"] for m in d["items"]} == {"ctl-exp"}' \
    && ok list_models_filters || bad list_models_filters "$(head -c 300 "$TMP/out")"
expect 0 "$C" compare ctl-exp@1 ctl-exp@2 && grep -q "^against *reference" "$TMP/out" \
    && grep -q "^MODEL  *VERSION  *COMPONENT  *MAE  *RMSE  *MAX_ABS  *REL_L2  *N" "$TMP/out" \
    && [ "$(grep -Ec '^mdl_[0-9a-f]+ +[12] +(x|theta|v|omega) ' "$TMP/out")" -eq 8 ] \
    && grep -q "^MODEL  *VERSION  *SECONDS  *EPOCHS  *PARAMETERS" "$TMP/out" && ok compare_several_table || bad compare_several_table "$(cat "$TMP/out")"
expect 0 "$C" compare ctl-exp@1 ctl-exp@2 --csv && head -n 1 "$TMP/out" | grep -q "^model_id,name,version,component,mae," \
    && [ "$(wc -l < "$TMP/out")" -eq 9 ] && ok compare_several_csv || bad compare_several_csv "$(cat "$TMP/out")"
expect 0 "$C" compare ctl-exp@1 ctl-exp@2 --csv --trajectories --n-points 5 && head -n 1 "$TMP/out" | grep -q "^t,reference.x," \
    && [ "$(wc -l < "$TMP/out")" -eq 6 ] && ok compare_several_trajectories || bad compare_several_trajectories "$(head -c 300 "$TMP/out")"
expect 0 "$C" compare ctl-exp --against "$XSIM" --json && jcheck "d['against'] == '$XSIM' and len(d['table']) == 1" \
    && ok compare_against_simulation || bad compare_against_simulation "$(head -c 300 "$TMP/out") $(cat "$TMP/err")"
expect 2 "$C" compare ctl-exp@1 ctl-exp@2 --trajectories && ok compare_trajectories_needs_csv || bad compare_trajectories_needs_csv ""
# a deleted newest version's number is not handed out again
expect 0 "$C" delete ctl-exp@2 && expect 0 "$C" model retrain ctl-exp "$XSIM" $TINY_SET --json \
    && jcheck 'd["version"] == 3' && ok deleted_version_number_not_reused || bad deleted_version_number_not_reused "$(head -c 300 "$TMP/out") $(cat "$TMP/err")"
expect 0 "$C" wait ctl-exp@3 --interval 0.05 && ok retrained_version_3_done || bad retrained_version_3_done ""

# ---- wait into a pipe: a line per phase change, at most one every 10 s between -----------

expect 0 "$C" train "$XSIM" --hidden-layers 1 --width 8 --pretrain-epochs 5000000 --name ctl-quiet && \
    expect 1 "$C" wait ctl-quiet --timeout 2 --interval 0.02
# 2 s of polls every 20 ms while the epochs move: one line a poll would be ~100
lines=$(grep -c "^model=" "$TMP/out")
[ "$lines" -ge 1 ] && [ "$lines" -le 2 ] && grep -q "gave up after 2s" "$TMP/err" \
    && ok wait_pipe_quiet || bad wait_pipe_quiet "$lines lines: $(head -c 600 "$TMP/out")"
# a terminal keeps its live line: one bar redrawn with carriage returns
if command -v script > /dev/null 2>&1; then
    script -qec "$C wait ctl-quiet --timeout 1 --interval 0.02" /dev/null > "$TMP/tty.out" 2>&1
    [ "$(tr -cd '\r' < "$TMP/tty.out" | wc -c)" -ge 10 ] && grep -q "\[#*-*\] " "$TMP/tty.out" && ! grep -q "^model=" "$TMP/tty.out" \
        && ok wait_tty_live_line || bad wait_tty_live_line "$(head -c 400 "$TMP/tty.out" | od -c | head -5)"
else
    echo "skip wait_tty_live_line: no script(1)"
fi
expect 0 "$C" cancel ctl-quiet && expect 1 "$C" wait ctl-quiet --interval 0.02 \
    && [ "$(grep -c "^model=" "$TMP/out")" -eq 1 ] && grep -q "status=cancelled" "$TMP/out" \
    && ok wait_pipe_status_change_line || bad wait_pipe_status_change_line "$(cat "$TMP/out")"
