"""predict_sections.py: the daemon suite's sections for predictions that say
what they are: the trained span (422 outside it unless "extrapolate": true,
then a flag per point, also on /v2 and offline), partial predictions from
the finished windows of a model in training, CSV of predictions and
comparisons, imported models that carry their architecture, case, epochs
and metrics (and old model files that still import), and /v2 infer by name
resolving through the model row. Run by suite.py with its start() and
check().
"""
import csv
import io
import json
import os
import struct
import subprocess
import time
import zlib

from fits_sections import fields  # noqa: E402

TINY = {"preset": "accurate", "network": {"hidden_layers": 2, "width": 16},
        "training": {"pretrain_epochs": 200, "physics_epochs": 100, "lbfgs_iterations": 30,
                     "n_collocation": 100, "windows": 1}}
SIM = {"y0": [0.05, 0.05, 0, 0], "t_span": [0, 2], "n_points": 101}
COLS = ("x", "theta", "v", "omega")
INFO_BYTES = 252  # the version 2 info block (core/model_io.c)


def wait(d, ref, pred=None, timeout=120):
    deadline = time.time() + timeout
    doc = None
    while time.time() < deadline:
        st, _, doc = d.json("GET", "/v1/models/" + ref)
        if st == 200 and (pred(doc) if pred else doc["status"] not in ("queued", "running")):
            return doc
        time.sleep(0.1)
    return doc


def read_csv(raw):
    rows = list(csv.reader(io.StringIO(raw.decode())))
    return rows[0], rows[1:]


def shortest(cell):
    """A cell in the shortest round-trip text: no more digits than Python's
    repr of the same double (the exponent may be written e-5 or e-05)."""
    if cell in ("", "true", "false"):
        return True

    def digits(tok):
        return len(tok.lower().split("e")[0].replace("-", "").replace(".", "").strip("0")) or 1
    return digits(cell) <= digits(repr(float(cell)))


def version1(blob):
    """The version 1 layout of a version 2 model file: no info block."""
    body = bytearray(blob[:len(blob) - 4 - INFO_BYTES])
    body[8:12] = struct.pack("<I", 1)
    body[16:24] = struct.pack("<Q", len(body) - 24)
    return bytes(body) + struct.pack("<I", zlib.crc32(bytes(body)) & 0xffffffff)


def test_predict_span_csv_import(start, check, binary, work):
    d = start("predict-span")
    st, _, sim = d.json("POST", "/v1/simulations", SIM)
    st, _, m = d.json("POST", "/v1/models", dict(TINY, simulation_id=sim["id"], name="span"))
    m = wait(d, m["id"])
    mid = m["id"]
    check("a tiny model trains", m["status"] == "succeeded", m)

    # the trained span
    st, _, p = d.json("POST", "/v1/models/span/predict", {"t": [0, 1, 2]})
    check("in the span: 200, the span and partial false, no flags", st == 200 and p["span"] == [0, 2]
          and p["partial"] is False and "extrapolated" not in p, (st, p))
    st, _, doc = d.json("POST", "/v1/models/span/predict", {"t": [0, 1, 2.5, 20]})
    check("outside the span: 422 naming t, the first index outside and the span",
          st == 422 and fields(doc) == ["t"] and "t[2] = 2.5" in json.dumps(doc)
          and "[0, 2]" in json.dumps(doc) and "extrapolate" in json.dumps(doc), (st, doc))
    st, _, doc = d.json("POST", "/v1/models/span/predict", {"t_span": [-1, 1], "n_points": 3})
    check("a grid reaching outside: 422 naming t[0]", st == 422 and "t[0] = -1" in json.dumps(doc), (st, doc))
    st, _, q = d.json("POST", "/v1/models/span/predict", {"t": [0, 1, 2.5, 20], "extrapolate": True})
    check("extrapolate: 200 with a flag per point and the span", st == 200
          and q["extrapolated"] == [False, False, True, True] and q["span"] == [0, 2]
          and q["y"]["x"][:2] == p["y"]["x"][:2] and len(q["y"]["theta"]) == 4, (st, q))
    st, _, doc = d.json("POST", "/v1/models/span/predict", {"t": [0], "extrapolate": "yes"})
    check("extrapolate must be a boolean", st == 422 and fields(doc) == ["extrapolate"], (st, doc))

    # CSV of a prediction, the same numbers as the JSON
    st, h, raw = d.request("POST", "/v1/models/span/predict?format=csv", {"t": [0, 0.11, 1, 2]})
    st2, _, pj = d.json("POST", "/v1/models/span/predict", {"t": [0, 0.11, 1, 2]})
    head, rows = read_csv(raw) if st == 200 else ([], [])
    same = st2 == 200 and len(rows) == 4 and all(
        float(r[0]) == pj["t"][k] and all(float(r[1 + c]) == pj["y"][COLS[c]][k] for c in range(4))
        for k, r in enumerate(rows))
    check("predict ?format=csv: text/csv, columns t,x,theta,v,omega, the JSON's numbers, shortest text",
          st == 200 and h["content-type"].startswith("text/csv") and head == ["t", "x", "theta", "v", "omega"]
          and same and all(shortest(c) for r in rows for c in r), (st, h, raw[:300]))
    st, h, raw2 = d.request("POST", "/v1/models/span/predict", {"t": [0, 0.11, 1, 2]},
                            headers={"Accept": "text/csv"})
    check("predict with Accept: text/csv is the same CSV", st == 200 and raw2 == raw, (st, raw2[:200]))
    st, h, raw = d.request("POST", "/v1/models/span/predict?format=csv", {"t": [1, 3], "extrapolate": True})
    head, rows = read_csv(raw) if st == 200 else ([], [])
    check("CSV with extrapolate has the flag column", st == 200 and head[-1] == "extrapolated"
          and [r[-1] for r in rows] == ["false", "true"], (st, raw[:200]))
    st, _, doc = d.json("POST", "/v1/models/span/predict?format=xml", {"t": [1]})
    check("predict ?format=xml -> 422 format", st == 422 and fields(doc) == ["format"], (st, doc))

    # the compare of a model, a comparison and the compare view as CSV
    st, h, raw = d.request("GET", "/v1/models/span/compare?n_points=11&format=csv")
    st2, _, cj = d.json("GET", "/v1/models/span/compare?n_points=11")
    head, rows = read_csv(raw) if st == 200 else ([], [])
    check("GET compare ?format=csv: t, reference.*, pinn.*, abs_error.* with the JSON's numbers",
          st == 200 and head[:2] == ["t", "reference.x"] and head[-1] == "abs_error.omega" and len(rows) == 11
          and all(float(rows[k][0]) == cj["t"][k] and float(rows[k][5]) == cj["pinn"]["x"][k] for k in range(11))
          and all(shortest(c) for r in rows for c in r), (st, raw[:300]))
    st, h, raw = d.request("POST", "/v1/comparisons?format=csv&part=trajectories",
                           {"models": ["span"], "against": "reference", "n_points": 11})
    head, rows = read_csv(raw) if st == 200 else ([], [])
    check("comparison trajectories CSV in the shortest text", st == 200 and len(rows) == 11
          and all(shortest(c) for r in rows for c in r), (st, raw[:300]))
    st, h, raw = d.request("POST", "/v1/comparisons?format=csv",
                           {"models": ["span"], "against": "reference", "n_points": 11})
    head, rows = read_csv(raw) if st == 200 else ([], [])
    check("comparison table CSV in the shortest text", st == 200 and len(rows) == 4
          and all(shortest(c) for r in rows for c in r[4:8]), (st, raw[:300]))
    st, h, raw = d.request("GET", "/v1/models?view=compare&format=csv")
    st2, _, view = d.json("GET", "/v1/models?view=compare")
    head, rows = read_csv(raw) if st == 200 else ([], [])
    col = head.index("metrics.theta.rmse") if "metrics.theta.rmse" in head else 0
    check("the compare view as CSV: a row per model, its metrics", st == 200 and head[:3] == ["model_id", "name", "version"]
          and len(rows) == len(view["items"]) and rows[0][0] == view["items"][0]["model_id"]
          and float(rows[0][col]) == view["items"][0]["metrics"]["theta"]["rmse"], (st, raw[:400]))
    st, _, doc = d.json("GET", "/v1/models?format=csv")
    check("the plain model list has no CSV: 422 format", st == 422 and fields(doc) == ["format"], (st, doc))

    # the model file carries what the model is
    st, _, blob = d.request("GET", "/v1/models/span/export")
    version = struct.unpack("<I", blob[8:12])[0] if st == 200 else 0
    check("export writes a version 2 file", st == 200 and version == 2, (st, version))
    st, _, imp = d.json("POST", "/v1/models/import?name=span-imported", blob, ctype="application/octet-stream")
    sp = imp.get("spec", {}) if st == 201 else {}
    check("an imported file shows architecture, case, preset, epochs as a trained model",
          st == 201 and sp.get("network") == {"hidden_layers": 2, "width": 16} and sp.get("preset") == "accurate"
          and sp["training"]["pretrain_epochs"] == 200 and sp["training"]["lbfgs_iterations"] == 30
          and sp["simulation"]["t_span"] == [0, 2] and sp["simulation"]["n_points"] == 101
          and sp["simulation"]["y0"]["theta"] == 0.05 and sp["unknown"] == [] and sp["derived"] == []
          and imp["progress"]["epochs_total"] == m["progress"]["epochs_total"], (st, imp))
    check("... and the trained model's metrics and training time",
          imp.get("metrics") and all(imp["metrics"][c] == m["metrics"][c] for c in COLS)
          and imp["timings"]["total_seconds"] == m["timings"]["total_seconds"], (imp.get("metrics"), m.get("metrics")))
    st, _, pi = d.json("POST", "/v1/models/span-imported/predict", {"t": [0, 1, 2]})
    st2, _, doc = d.json("POST", "/v1/models/span-imported/predict", {"t": [3]})
    check("the import predicts the same and keeps the span rule", st == 200 and pi["y"] == p["y"]
          and pi["span"] == [0, 2] and st2 == 422, (st, st2))
    st, _, blob2 = d.request("GET", "/v1/models/span-imported/export")
    check("an imported version 2 file exports as it came", st == 200 and blob2 == blob, st)
    old = version1(blob)
    st, _, imp1 = d.json("POST", "/v1/models/import?name=span-v1", old, ctype="application/octet-stream")
    sp = imp1.get("spec", {}) if st == 201 else {}
    check("an old (version 1) file still imports and says what it does not know",
          st == 201 and sp.get("file_version") == 1 and {"preset", "metrics", "training", "simulation.n_points"} <= set(sp["unknown"])
          and sp["derived"] == ["simulation.y0", "simulation.t_span"] and sp["simulation"]["t_span"] == [0, 2]
          and sp["network"]["width"] == 16 and imp1["metrics"] is None, (st, imp1))
    st, _, p1 = d.json("POST", "/v1/models/span-v1/predict", {"t": [0, 1, 2]})
    check("the old file predicts the same", st == 200 and p1["y"] == p["y"], (st, p1))

    # pendulumctl predict on an imported model (it reads the span from the spec)
    ctl = os.path.join(os.path.dirname(binary), "pendulumctl")
    env = dict(os.environ, PENDULUMD_URL="http://127.0.0.1:%d" % d.port)
    r = subprocess.run([ctl, "predict", "span-imported"], capture_output=True, env=env, timeout=60)
    check("pendulumctl predict on an imported model works", r.returncode == 0 and r.stdout, (r.returncode, r.stderr[-400:]))

    # offline: the same rule
    path = os.path.join(work, "span.pndmodel")
    with open(path, "wb") as f:
        f.write(blob)
    r = subprocess.run([binary, "predict", "--model", path], input=b'{"t": [0, 5]}', capture_output=True, timeout=60)
    check("pendulumd predict offline: outside the span -> exit 2 naming t", r.returncode == 2
          and b"t[1] = 5" in r.stderr, (r.returncode, r.stderr[-300:]))
    r = subprocess.run([binary, "predict", "--model", path], input=b'{"t": [0, 5], "extrapolate": true}',
                       capture_output=True, timeout=60)
    out = json.loads(r.stdout) if r.returncode == 0 else {}
    check("pendulumd predict offline with extrapolate flags the points", r.returncode == 0
          and out.get("extrapolated") == [False, True] and out.get("span") == [0, 2], (r.returncode, r.stdout[-300:]))

    # the Open Inference Protocol
    inp = {"inputs": [{"name": "t", "shape": [2, 1], "datatype": "FP64", "data": [1, 2.5]}]}
    st, h, doc = d.json("POST", "/v2/models/span/infer", inp)
    check("/v2 infer outside the span: 400 protocol error naming the span", st == 400 and "error" in doc
          and "inputs[0].data" in doc["error"] and "[0, 2]" in doc["error"], (st, doc))
    st, _, doc = d.json("POST", "/v2/models/span/infer", dict(inp, parameters={"extrapolate": True}))
    outs = {o["name"]: o for o in doc.get("outputs", [])} if st == 200 else {}
    check("/v2 infer with parameters.extrapolate: an extrapolated BOOL tensor and the span",
          st == 200 and outs["extrapolated"] == {"name": "extrapolated", "datatype": "BOOL", "shape": [2], "data": [False, True]}
          and outs["state"]["shape"] == [2, 4] and doc["parameters"]["span"] == [0, 2], (st, doc))
    st, _, meta = d.json("GET", "/v2/models/span")
    check("/v2 model metadata lists the extrapolated output", st == 200
          and meta["outputs"][1] == {"name": "extrapolated", "datatype": "BOOL", "shape": [-1]}, (st, meta))
    d.stop()


def test_v2_infer_resolves_by_row(start, check, binary, work):
    """A name on /v2 is resolved through the model row on every infer: a new
    version, a deleted one or a moved alias is never served from a cache
    entry of the one before."""
    d = start("predict-v2")
    st, _, sim = d.json("POST", "/v1/simulations", SIM)
    st, _, v1 = d.json("POST", "/v1/models", dict(TINY, simulation_id=sim["id"], name="res"))
    v1 = wait(d, v1["id"])
    inp = {"inputs": [{"name": "t", "shape": [3], "datatype": "FP64", "data": [0, 0.5, 1]}]}

    def flat(doc):
        return [v for k in range(3) for v in (doc["y"]["x"][k], doc["y"]["theta"][k], doc["y"]["v"][k], doc["y"]["omega"][k])]

    st, _, a = d.json("POST", "/v2/models/res/infer", inp)  # version 1 now cached
    st1, _, p1 = d.json("POST", "/v1/models/%s/predict" % v1["id"], {"t": [0, 0.5, 1]})
    check("infer by name: version 1", st == 200 and a["model_version"] == "1" and a["outputs"][0]["data"] == flat(p1), (st, a))
    body = dict(TINY, simulation_id=sim["id"])
    body["training"] = dict(TINY["training"], seed=7)
    st, _, v2 = d.json("POST", "/v1/models/res/versions", body)
    v2 = wait(d, v2["id"])
    st, _, b = d.json("POST", "/v2/models/res/infer", inp)
    st2, _, p2 = d.json("POST", "/v1/models/%s/predict" % v2["id"], {"t": [0, 0.5, 1]})
    check("a new version: the name answers with it at once", st == 200 and b["model_version"] == "2"
          and b["outputs"][0]["data"] == flat(p2) and flat(p2) != flat(p1), (st, b))
    d.json("PUT", "/v1/models/res/aliases/prod", {"version": 1})
    st, _, c = d.json("POST", "/v2/models/res/versions/prod/infer", inp)
    d.json("PUT", "/v1/models/res/aliases/prod", {"version": 2})
    st2, _, c2 = d.json("POST", "/v2/models/res/versions/prod/infer", inp)
    check("an alias moved: the next infer follows it", st == 200 and c["model_version"] == "1"
          and c["outputs"][0]["data"] == flat(p1) and st2 == 200 and c2["model_version"] == "2", (c, c2))
    st = d.request("DELETE", "/v1/models/%s" % v2["id"])[0]
    st2, _, e = d.json("POST", "/v2/models/res/infer", inp)
    st3, _, gone = d.json("POST", "/v2/models/res/versions/2/infer", inp)
    check("the newest version deleted: the name answers with version 1, version 2 is 404",
          st == 204 and st2 == 200 and e["model_version"] == "1" and e["outputs"][0]["data"] == flat(p1)
          and st3 == 404, (st, st2, e, st3, gone))
    d.stop()


def test_partial_predictions(start, check, binary, work):
    """A model caught in training: a window's end is checkpointed at once
    (the default interval of 30 s is never reached here: the first partial
    answer must come within 25 s), the first partial answer (window 0
    finished) is awaited, and the daemon is
    stopped at once (its shutdown checkpoints the job) and started again
    without workers, so that the job waits in the queue with that
    checkpoint for as long as the checks take. Each window trains for
    about a second (the stop must come before the last one ends)."""
    args = ["--train-threads", "1"]
    d = start("predict-partial", args=args)
    st, _, sim = d.json("POST", "/v1/simulations", SIM)
    spec = dict(TINY, simulation_id=sim["id"], name="part")
    spec["training"] = dict(TINY["training"], windows=3, pretrain_epochs=4000, physics_epochs=200)
    st, _, m = d.json("POST", "/v1/models", spec)
    mid = m["id"]
    st, _, doc = d.json("POST", "/v1/models/%s/predict" % mid, {"t": [0.1]})
    check("in training, no window finished yet: 409 says why", st == 409 and "checkpoint" in doc.get("detail", ""), (st, doc))
    deadline, live = time.time() + 25, None
    while time.time() < deadline:
        st, _, live = d.json("POST", "/v1/models/%s/predict" % mid, {"t": [0.1]})
        if st != 409:
            break
        time.sleep(0.02)
    d.stop()  # the job checkpoints and goes back to the queue
    check("while it trains, the first finished window answers: 200, partial", st == 200
          and live["partial"] is True and 0 < live["span"][1] < 2, (st, live))
    d.args = args + ["--workers", "0"]
    d.start()
    st, _, row = d.json("GET", "/v1/models/" + mid)
    check("caught in training: the job waits in the queue with its checkpoint",
          row["status"] == "queued" and row["job"]["checkpoint_epoch"], row.get("job"))
    st, _, p = d.json("POST", "/v1/models/%s/predict" % mid, {"t": [0, 0.3, 0.6]})
    end = p.get("span", [0, 0])[1] if st == 200 else 0
    check("a queued model answers with its finished windows: partial and their span (a window edge on the grid)",
          st == 200 and p["partial"] is True and p["span"][0] == 0 and 0.6 < end < 2
          and abs(end * 50 - round(end * 50)) < 1e-9, (st, p))
    st, _, doc = d.json("POST", "/v1/models/%s/predict" % mid, {"t": [0.3, 1.99]})
    check("beyond the finished windows: 422 naming t and the finished span", st == 422
          and fields(doc) == ["t"] and "finished" in json.dumps(doc) and "t[1] = 1.99" in json.dumps(doc), (st, doc))
    st, _, q = d.json("POST", "/v1/models/%s/predict" % mid, {"t": [0.3, 1.99], "extrapolate": True})
    check("... or flagged with extrapolate", st == 200 and q["partial"] is True
          and q["extrapolated"] == [False, True], (st, q))
    inp = {"inputs": [{"name": "t", "shape": [1], "datatype": "FP64", "data": [0.3]}]}
    st, _, inf = d.json("POST", "/v2/models/%s/infer" % mid, inp)
    check("/v2 infer of a model in training is partial too", st == 200 and inf["parameters"]["partial"] is True
          and inf["outputs"][0]["data"][0::4] == [p["y"]["x"][1]], (st, inf))
    # a finished window is final: the trained model answers the same there
    d.stop()
    d.args = args
    d.start()
    done = wait(d, mid)
    st, _, full = d.json("POST", "/v1/models/%s/predict" % mid, {"t": [0, 0.3, 0.6]})
    check("the trained model answers bit for bit as its finished window did", done["status"] == "succeeded"
          and st == 200 and full["y"] == p["y"] and full["partial"] is False and full["span"] == [0, 2], (st, full))
    d.stop()


SECTIONS = [test_predict_span_csv_import, test_v2_infer_resolves_by_row, test_partial_predictions]
