#!/bin/sh
# tests/train/run.sh BUILD_DIR: `pendulumd train` and `pendulumd predict` on
# the real binary with real files: a small training run end to end, the
# report's shape, predictions in both formats, interruption + resume from a
# checkpoint, and refusals of bad specs and bad model files.
set -u
BIN="$1/pendulumd"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
pass=0 fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1: $2"; }

SPEC='{"simulation": {"y0": [0.05, 0.05, 0, 0], "t_span": [0, 5], "n_points": 101},
 "preset": "paper", "network": {"hidden_layers": 2, "width": 16},
 "training": {"pretrain_epochs": 200, "physics_epochs": 100, "lbfgs_iterations": 20,
              "n_collocation": 64, "progress_every": 50, "seed": 3}}'

if printf '%s' "$SPEC" | "$BIN" train - --out "$TMP/m.bin" --threads 1 > "$TMP/report.json" 2> "$TMP/err"; then
    if /usr/bin/python3 - "$TMP/report.json" "$TMP/m.bin" <<'PY'
import json, os, sys
r = json.load(open(sys.argv[1]))
assert r["status"] == "succeeded"
assert os.path.getsize(sys.argv[2]) == r["model_bytes"] > 0
assert set(r["metrics"]) == {"x", "theta", "v", "omega"}
for c in r["metrics"].values():
    assert set(c) == {"mae", "rmse", "max_abs", "rel_l2"} and 0 <= c["mae"] <= c["rmse"] <= c["max_abs"]
assert r["metrics_grid"]["n_points"] == 201
t = r["timing"]
assert t["pretrain"]["epochs"] == 200 and t["physics"]["epochs"] == 100 and t["lbfgs"]["iterations"] <= 20
assert t["pretrain"]["epochs_per_s"] > 0 and t["total_seconds"] > 0
assert r["spec"]["preset"] == "paper" and r["spec"]["network"]["width"] == 16
PY
    then ok train_report; else bad train_report "report check failed"; fi
    grep -q "event=progress phase=pretrain" "$TMP/err" && ok train_progress_on_stderr || bad train_progress_on_stderr "no progress lines"
else
    bad train_report "exit $?: $(cat "$TMP/err")"
fi

# Same seed, same threads: the same model, byte for byte.
printf '%s' "$SPEC" | "$BIN" train - --out "$TMP/m2.bin" --threads 1 > /dev/null 2>&1
cmp -s "$TMP/m.bin" "$TMP/m2.bin" && ok train_deterministic || bad train_deterministic "models differ"

echo '{"t_span": [0, 5], "n_points": 11}' | "$BIN" predict --model "$TMP/m.bin" > "$TMP/p.json" 2> "$TMP/err"
/usr/bin/python3 -c "
import json,sys; d=json.load(open('$TMP/p.json'))
assert len(d['t'])==11 and all(len(d['y'][k])==11 for k in ('x','theta','v','omega')) and d['nonfinite']==0
" && ok predict_json || bad predict_json "$(cat "$TMP/err")"
echo '{"t": [0.5, 1.5]}' | "$BIN" predict --model "$TMP/m.bin" --format csv > "$TMP/p.csv"
[ "$(head -n 1 "$TMP/p.csv")" = "t,x,theta,v,omega" ] && [ "$(wc -l < "$TMP/p.csv")" -eq 3 ] && ok predict_csv || bad predict_csv "$(cat "$TMP/p.csv")"

# Interrupted training leaves a checkpoint; resuming finishes the same model.
LONG=$(printf '%s' "$SPEC" | sed 's/"physics_epochs": 100/"physics_epochs": 200000/')
printf '%s' "$LONG" > "$TMP/long.json"
"$BIN" train "$TMP/long.json" --out "$TMP/l.bin" --threads 1 --checkpoint "$TMP/ck.bin" > /dev/null 2> "$TMP/err" &
pid=$!
i=0; while [ $i -lt 100 ] && ! grep -q "phase=physics" "$TMP/err"; do sleep 0.1; i=$((i + 1)); done
kill -INT $pid; wait $pid; rc=$?
if [ $rc -eq 1 ] && [ -s "$TMP/ck.bin" ] && grep -q "interrupted" "$TMP/err"; then ok train_interrupt_checkpoints
else bad train_interrupt_checkpoints "rc=$rc $(tail -n 2 "$TMP/err")"; fi
ck_epoch=$(grep "event=checkpoint" "$TMP/err" | tail -n 1 | sed 's/.*epoch=\([0-9]*\).*/\1/')
# Resuming under the same spec continues from the checkpoint's epoch, not from 0.
"$BIN" train "$TMP/long.json" --out "$TMP/l.bin" --threads 1 --resume "$TMP/ck.bin" > /dev/null 2> "$TMP/err2" &
pid=$!
i=0; while [ $i -lt 100 ] && ! grep -q "phase=physics" "$TMP/err2"; do sleep 0.1; i=$((i + 1)); done
kill -INT $pid; wait $pid
first=$(grep "event=progress" "$TMP/err2" | head -n 1)
case "$first" in
    *phase=physics*) e=$(printf '%s' "$first" | sed 's/.*epoch=\([0-9]*\)\/.*/\1/')
        [ -n "$ck_epoch" ] && [ "$e" -gt "$ck_epoch" ] && ok train_resume_continues ||
            bad train_resume_continues "first epoch $e, checkpoint at $ck_epoch" ;;
    *) bad train_resume_continues "resumed run started with: $first" ;;
esac
# A checkpoint does not resume under another configuration.
"$BIN" train - --out "$TMP/r.bin" --threads 1 --resume "$TMP/ck.bin" > /dev/null 2> "$TMP/err" <<EOF2
$SPEC
EOF2
[ $? -eq 1 ] && grep -q "different training configuration" "$TMP/err" && ok train_resume_other_config_refused ||
    bad train_resume_other_config_refused "$(tail -n 1 "$TMP/err")"

# Windows side by side: the model does not depend on the thread count, and a
# run checkpointed with two windows in training resumes with one (and the
# other way round) to the same bytes as a run that never stopped.
WIN='{"simulation": {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 6], "n_points": 121},
 "preset": "accurate", "network": {"width": 16},
 "training": {"windows": 3, "pretrain_epochs": 20000, "physics_epochs": 30,
              "lbfgs_iterations": 400, "n_collocation": 64, "seed": 5}}'
printf '%s' "$WIN" > "$TMP/win.json"
for th in 1 2 3; do "$BIN" train "$TMP/win.json" --out "$TMP/w$th.bin" --threads $th > /dev/null 2> "$TMP/werr$th"; done
cmp -s "$TMP/w1.bin" "$TMP/w2.bin" && cmp -s "$TMP/w1.bin" "$TMP/w3.bin" &&
    grep -q "windows_in_training=2" "$TMP/werr2" && ok train_windows_any_thread_count ||
    bad train_windows_any_thread_count "models differ across --threads 1, 2, 3"
for th in 2 1; do
    rm -f "$TMP/wck.bin"
    "$BIN" train "$TMP/win.json" --out "$TMP/wi.bin" --threads $th --checkpoint "$TMP/wck.bin" > /dev/null 2> "$TMP/err" &
    pid=$!
    # the first physics line comes after the first windows' 20,000 pretrain
    # epochs (about 2 s), long before the run ends
    i=0; while [ $i -lt 600 ] && ! grep -q "phase=physics" "$TMP/err"; do sleep 0.05; i=$((i + 1)); done
    kill -INT $pid; wait $pid
    other=$((3 - th))
    if [ -s "$TMP/wck.bin" ] &&
        "$BIN" train "$TMP/win.json" --out "$TMP/wr$th.bin" --threads $other --resume "$TMP/wck.bin" > /dev/null 2>&1 &&
        cmp -s "$TMP/wr$th.bin" "$TMP/w1.bin"; then ok "train_resume_threads_${th}_to_${other}"
    else bad "train_resume_threads_${th}_to_${other}" "resumed model differs or no checkpoint"; fi
done

# Refusals.
printf '%s' '{"simulation": {"y0": [0,1,0,0], "t_span": [0,1]}, "network": {"width": -3}}' |
    "$BIN" train - --out "$TMP/x.bin" > /dev/null 2> "$TMP/err"
[ $? -eq 2 ] && grep -q "network.width" "$TMP/err" && ok train_bad_spec || bad train_bad_spec "$(cat "$TMP/err")"
printf '%s' "$SPEC" | "$BIN" train - > /dev/null 2> "$TMP/err"
[ $? -eq 2 ] && grep -q -- "--out is required" "$TMP/err" && ok train_needs_out || bad train_needs_out "$(cat "$TMP/err")"
head -c 64 "$TMP/m.bin" > "$TMP/trunc.bin"
echo '{"t": [1]}' | "$BIN" predict --model "$TMP/trunc.bin" > /dev/null 2> "$TMP/err"
[ $? -eq 2 ] && grep -q "truncated" "$TMP/err" && ok predict_truncated_model || bad predict_truncated_model "$(cat "$TMP/err")"
printf 'not a model at all, just text' > "$TMP/foreign.bin"
echo '{"t": [1]}' | "$BIN" predict --model "$TMP/foreign.bin" > /dev/null 2> "$TMP/err"
[ $? -eq 2 ] && grep -q "not a usable model" "$TMP/err" && ok predict_foreign_file || bad predict_foreign_file "$(cat "$TMP/err")"
echo '{"t": [1, "x"]}' | "$BIN" predict --model "$TMP/m.bin" > /dev/null 2> "$TMP/err"
[ $? -eq 2 ] && grep -q "t\[1\] must be a number" "$TMP/err" && ok predict_bad_request || bad predict_bad_request "$(cat "$TMP/err")"

# --help lists every field of the spec (core's table, which the unit tests
# hold server/openapi.json to) with its bounds and both presets' defaults.
"$BIN" train --help > "$TMP/help" 2>&1
if /usr/bin/python3 - "$TMP/help" server/openapi.json <<'PY'
import json, re, sys
listed = {m.group(1): m.group(2) for m in
          re.finditer(r"^  ((?:network|training)\.\w+) +(\S+(?:, \S+)?) +\S+ / \S+ ", open(sys.argv[1]).read(), re.M)}
spec = json.load(open(sys.argv[2]))["components"]["schemas"]["TrainingSpec"]["properties"]
want = {s + "." + k for s in ("network", "training") for k in spec[s]["properties"]}
assert set(listed) == want, set(listed) ^ want
assert listed["training.threads"] == "0..256" and listed["training.beta1"] == "[0, 1)", listed
PY
then ok train_help_lists_fields; else bad train_help_lists_fields "$(cat "$TMP/help")"; fi

echo "train: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
