"""experiments_sections.py: the daemon suite's sections for many runs side
by side: model versions and aliases (also on the Open Inference Protocol's
versioned routes), warm starts (init_from), tags and notes with the list
filters, comparisons and the compare view. Run by suite.py with its start()
and check().

The numbers a comparison reports are checked against an independent
computation here: the models' own /predict answers and the stored
simulation's own trajectory, with NumPy.
"""
import csv
import io
import time

import numpy as np

TINY = {"preset": "accurate", "network": {"hidden_layers": 2, "width": 16},
        "training": {"pretrain_epochs": 200, "physics_epochs": 100, "lbfgs_iterations": 30,
                     "n_collocation": 100, "windows": 1}}
SIM = {"y0": [0.05, 0.05, 0, 0], "t_span": [0, 2], "n_points": 101}


from fits_sections import fields  # noqa: E402


def wait(d, ref, timeout=120):
    return d.wait_done("/v1/models/" + ref, timeout)


def train(d, path, body):
    st, h, doc = d.json("POST", path, body)
    return st, h, doc, (wait(d, doc["id"]) if st == 202 else None)


def test_versions(start, check):
    d = start("versions")
    st, _, sim = d.json("POST", "/v1/simulations", SIM)
    sid = sim["id"]
    st, _, v1, v1done = train(d, "/v1/models", dict(TINY, simulation_id=sid, name="pend"))
    check("version 1: POST /v1/models -> 202, version 1", st == 202 and v1["version"] == 1 and v1["name"] == "pend"
          and v1["aliases"] == [] and v1["tags"] == [] and v1["init_from"] is None, (st, v1))
    check("version 1 trains", v1done and v1done["status"] == "succeeded", v1done)
    st, _, doc = d.json("POST", "/v1/models", dict(TINY, simulation_id=sid, name="pend"))
    check("POST /v1/models with a taken name -> 409 naming name and /versions", st == 409 and "name" in fields(doc)
          and "/v1/models/pend/versions" in doc.get("detail", ""), (st, doc))
    body = dict(TINY, simulation_id=sid)
    body["training"] = dict(TINY["training"], lbfgs_iterations=40, seed=2)
    st, h, v2 = d.json("POST", "/v1/models/pend/versions", body)
    check("POST /v1/models/pend/versions -> 202, version 2, Location", st == 202 and v2["version"] == 2
          and v2["name"] == "pend" and h.get("location") == "/v1/models/" + v2["id"], (st, v2))
    st, _, byname = d.json("GET", "/v1/models/pend")
    check("while version 2 trains, the name addresses version 1 (newest succeeded)",
          st == 200 and (byname["version"] == 1 or byname["status"] == "succeeded"), (st, byname.get("version")))
    v2done = wait(d, v2["id"])
    check("version 2 trains", v2done["status"] == "succeeded", v2done)
    st, _, byname = d.json("GET", "/v1/models/pend")
    check("the name addresses the newest succeeded version", st == 200 and byname["id"] == v2["id"], (st, byname.get("id")))
    st, _, at1 = d.json("GET", "/v1/models/pend@1")
    check("pend@1 addresses version 1", st == 200 and at1["id"] == v1["id"] and at1["version"] == 1, (st, at1))
    st, _, doc = d.json("POST", "/v1/models/nosuch/versions", body)
    check("versions of an unknown name -> 404", st == 404, (st, doc))
    st, _, doc = d.json("POST", "/v1/models/pend/versions", dict(body, name="other"))
    check("a version whose body names another model -> 422 name", st == 422 and "name" in fields(doc), (st, doc))
    st, _, lst = d.json("GET", "/v1/models/pend/versions")
    items = lst.get("items", []) if st == 200 else []
    ch = {c["field"]: c for c in items[0]["changes"]} if items else {}
    check("GET /versions: newest first, status, metrics, changes against the previous spec",
          st == 200 and [i["version"] for i in items] == [2, 1] and items[0]["metrics"] and items[1]["changes"] == []
          and ch.get("training.lbfgs_iterations", {}).get("from") == 30 and ch["training.lbfgs_iterations"]["to"] == 40
          and ch.get("training.seed", {}).get("to") == 2 and "training.lr" not in ch, (st, str(lst)[:600]))
    st, _, page = d.json("GET", "/v1/models/pend/versions?limit=1")
    st2, _, page2 = d.json("GET", "/v1/models/pend/versions?limit=1&cursor=" + str(page.get("next_cursor")))
    check("versions page by cursor", st == 200 and st2 == 200 and page["items"][0]["version"] == 2
          and page2["items"][0]["version"] == 1 and page2["next_cursor"] is None
          and page["items"][0]["changes"] == items[0]["changes"], (page, page2))

    # aliases
    st, _, al = d.json("PUT", "/v1/models/pend/aliases/production", {"version": 1})
    check("PUT alias -> 200 with its version", st == 200 and al["version"] == 1 and al["model_id"] == v1["id"], (st, al))
    st, _, doc = d.json("GET", "/v1/models/pend@production")
    check("pend@production addresses version 1", st == 200 and doc["id"] == v1["id"] and doc["aliases"] == ["production"], (st, doc))
    st, _, p1 = d.json("POST", "/v1/models/pend@production/predict", {"t": [0, 0.5, 1.0]})
    st1, _, q1 = d.json("POST", "/v1/models/%s/predict" % v1["id"], {"t": [0, 0.5, 1.0]})
    st2, _, q2 = d.json("POST", "/v1/models/pend/predict", {"t": [0, 0.5, 1.0]})
    check("predict through an alias is version 1's, the name version 2's", st == 200 and p1["y"] == q1["y"]
          and p1["model_id"] == v1["id"] and q2["model_id"] == v2["id"] and q2["y"] != q1["y"], (st, p1, q2))
    st, _, al = d.json("PUT", "/v1/models/pend/aliases/production", {"version": 2})
    st2, _, p2 = d.json("POST", "/v1/models/pend@production/predict", {"t": [0, 0.5, 1.0]})
    check("moving the alias moves predictions", st == 200 and al["version"] == 2 and p2["model_id"] == v2["id"], (st, al, p2))
    st, h, blob = d.request("GET", "/v1/models/pend@1/export")
    st2, _, blob1 = d.request("GET", "/v1/models/%s/export" % v1["id"])
    check("export by name@version", st == 200 and blob == blob1 and blob[:8] == b"PNDMODEL", st)
    st, _, doc = d.json("PUT", "/v1/models/pend/aliases/staging", {"version": 9})
    check("alias to a missing version -> 422 version", st == 422 and "version" in fields(doc), (st, doc))
    st, _, doc = d.json("PUT", "/v1/models/pend/aliases/123", {"version": 1})
    check("an all-digit alias -> 422 alias", st == 422 and "alias" in fields(doc), (st, doc))
    d.json("PUT", "/v1/models/pend/aliases/old", {"version": 1})
    st, _, lst = d.json("GET", "/v1/models/pend/aliases")
    check("GET aliases", st == 200 and [(a["alias"], a["version"]) for a in lst["items"]] == [("old", 1), ("production", 2)], (st, lst))
    st, _, _ = d.json("DELETE", "/v1/models/pend/aliases/old")
    st2, _, doc = d.json("GET", "/v1/models/pend/aliases/old")
    st3, _, _ = d.json("DELETE", "/v1/models/pend/aliases/old")
    check("DELETE alias -> 204, then 404", st == 204 and st2 == 404 and st3 == 404, (st, st2, st3))

    # Open Inference Protocol
    st, _, meta = d.json("GET", "/v2/models/pend")
    check("/v2/models/{name} lists the versions it serves", st == 200 and meta["versions"] == ["2", "1"], (st, meta))
    st, _, meta = d.json("GET", "/v2/models/pend/versions/1")
    check("/v2/models/{name}/versions/{v}", st == 200 and meta["versions"] == ["1"] and meta["parameters"]["id"] == v1["id"], (st, meta))
    st, _, rd = d.json("GET", "/v2/models/pend/versions/1/ready")
    check("/v2/models/{name}/versions/{v}/ready", st == 200 and rd["ready"] is True, (st, rd))
    inp = {"inputs": [{"name": "t", "shape": [3, 1], "datatype": "FP64", "data": [0, 0.5, 1.0]}]}
    st, _, inf = d.json("POST", "/v2/models/pend/versions/1/infer", inp)
    flat = [v for k in range(3) for v in (q1["y"]["x"][k], q1["y"]["theta"][k], q1["y"]["v"][k], q1["y"]["omega"][k])]
    check("versioned infer answers as version 1", st == 200 and inf["model_version"] == "1" and inf["outputs"][0]["data"] == flat, (st, inf))
    st, _, inf = d.json("POST", "/v2/models/pend/infer", inp)
    check("unversioned infer names the version that answered", st == 200 and inf["model_version"] == "2", (st, inf))
    st, _, doc = d.json("POST", "/v2/models/pend/versions/7/infer", inp)
    check("infer on a missing version -> 404 (protocol error)", st == 404 and "error" in doc, (st, doc))

    # deleting a version leaves the others; the name then addresses the newest remaining
    st, _, _ = d.json("DELETE", "/v1/models/pend@2")
    st2, _, doc = d.json("GET", "/v1/models/pend")
    st3, _, al = d.json("GET", "/v1/models/pend/aliases/production")
    check("DELETE pend@2: the name falls back to version 1, its alias goes with it",
          st == 204 and st2 == 200 and doc["id"] == v1["id"] and st3 == 404, (st, st2, doc.get("id"), st3))
    st, _, v3 = d.json("POST", "/v1/models/pend/versions", body)
    check("a deleted version's number is not handed out again (3, not 2)",
          st == 202 and v3["version"] == 3, (st, v3.get("version")))
    wait(d, v3["id"])
    d.stop()


def test_warm_start(start, check):
    d = start("warm")
    st, _, sa = d.json("POST", "/v1/simulations", SIM)
    st, _, base, done = train(d, "/v1/models", dict(TINY, simulation_id=sa["id"], name="base"))
    check("the base model trains", done["status"] == "succeeded", done)
    near = dict(SIM, y0=[0.05, 0.055, 0, 0])
    st, _, sb = d.json("POST", "/v1/simulations", near)
    body = dict(TINY, simulation_id=sb["id"], name="tuned", init_from="base")
    st, _, m, mdone = train(d, "/v1/models", body)
    check("init_from by name -> 202, resolved to the version's id", st == 202 and m["init_from"] == {
        "model_id": base["id"], "name": "base", "version": 1} and m["spec"]["init_from"] == base["id"], (st, m))
    check("the warm start trains", mdone and mdone["status"] == "succeeded", mdone)
    st, _, hist = d.json("GET", "/v1/models/tuned/history")
    check("the history shows where it started", st == 200 and hist["init_from"]["model_id"] == base["id"], (st, str(hist)[:200]))
    wide = dict(body, name="wide", network={"hidden_layers": 2, "width": 32})
    st, _, doc = d.json("POST", "/v1/models", wide)
    check("init_from with another architecture -> 422 naming init_from and the mismatch",
          st == 422 and fields(doc) == ["init_from"] and "width 16 is not 32" in doc["detail"], (st, doc))
    st, _, doc = d.json("POST", "/v1/models", dict(body, name="x", init_from="nosuch@2"))
    check("init_from naming nothing -> 422 init_from", st == 422 and fields(doc) == ["init_from"], (st, doc))
    st, _, doc = d.json("POST", "/v1/models", dict(body, name="x", init_from="bad name!"))
    check("init_from malformed -> 422 init_from", st == 422 and fields(doc) == ["init_from"], (st, doc))
    # A warm start with no training at all keeps the base's weights exactly: predictions equal.
    zero = dict(body, name="copy", init_from="base@1",
                training=dict(TINY["training"], pretrain_epochs=0, physics_epochs=0, lbfgs_iterations=0))
    zero["simulation_id"] = sa["id"]
    st, _, c, cdone = train(d, "/v1/models", zero)
    st1, _, p1 = d.json("POST", "/v1/models/base/predict", {"t": [0.1, 0.7, 1.9]})
    st2, _, p2 = d.json("POST", "/v1/models/copy/predict", {"t": [0.1, 0.7, 1.9]})
    check("a warm start with zero epochs predicts exactly as its origin", cdone and cdone["status"] == "succeeded"
          and p1["y"] == p2["y"], (cdone, p1, p2))
    d.stop()


def test_tags(start, check):
    d = start("tags")
    st, _, s1 = d.json("POST", "/v1/simulations", SIM)
    st, _, s2 = d.json("POST", "/v1/simulations", dict(SIM, y0=[0.1, 0.05, 0, 0]))
    check("a new simulation has tags [] and notes null", s1.get("tags") == [] and s1.get("notes") is None, s1.get("tags"))
    st, _, doc = d.json("PATCH", "/v1/simulations/" + s1["id"], {"tags": ["case-a", "bench:1"], "notes": "first run"})
    check("PATCH a simulation -> 200 with its GET document", st == 200 and doc["tags"] == ["case-a", "bench:1"]
          and doc["notes"] == "first run" and doc["id"] == s1["id"] and "t" in doc, (st, str(doc)[:300]))
    st, _, doc = d.json("PATCH", "/v1/simulations/" + s1["id"], {"notes": None})
    check("PATCH notes null clears them, tags stay", st == 200 and doc["notes"] is None and doc["tags"] == ["case-a", "bench:1"], (st, doc.get("tags")))
    d.json("PATCH", "/v1/simulations/" + s2["id"], {"tags": ["case-a"]})
    st, _, lst = d.json("GET", "/v1/simulations?tag=case-a")
    st2, _, lst2 = d.json("GET", "/v1/simulations?tag=case-a&tag=bench:1")
    check("?tag= filters, repeated tags must all match", st == 200 and [i["id"] for i in lst["items"]] == [s2["id"], s1["id"]]
          and [i["id"] for i in lst2["items"]] == [s1["id"]] and lst2["items"][0]["tags"] == ["case-a", "bench:1"], (lst, lst2))
    st, _, lst = d.json("GET", "/v1/simulations?tag=case-a&limit=1")
    st2, _, lst2 = d.json("GET", "/v1/simulations?tag=case-a&limit=1&cursor=" + str(lst.get("next_cursor")))
    check("filters page", st == 200 and len(lst["items"]) == 1 and lst2["items"][0]["id"] == s1["id"] and lst2["next_cursor"] is None, (lst, lst2))
    bad = [({"tags": ["a b"]}, "tags[0]"), ({"tags": ["x" * 33]}, "tags[0]"), ({"tags": ["a", "a"]}, "tags[1]"),
           ({"tags": ["t%d" % i for i in range(17)]}, "tags"), ({"tags": "a"}, "tags"), ({"notes": 5}, "notes"),
           ({"colour": "red"}, "colour"), ({}, "")]
    for body, field in bad:
        st, _, doc = d.json("PATCH", "/v1/simulations/" + s1["id"], body)
        check("PATCH %s -> 422 %s" % (body if len(str(body)) < 60 else "...", field), st == 422 and field in fields(doc), (st, doc))
    st, _, doc = d.json("PATCH", "/v1/simulations/sim_00000000000000000000", {"tags": []})
    check("PATCH an unknown simulation -> 404", st == 404, st)
    created = s2["created_at"]
    st, _, lst = d.json("GET", "/v1/simulations?created_after=" + created)
    st2, _, lst2 = d.json("GET", "/v1/simulations?created_before=" + created)
    st3, _, lst3 = d.json("GET", "/v1/simulations?created_after=2000-01-01T00:00:00%2B02:00&status=success")
    check("created_after / created_before (exclusive, RFC 3339 with offsets)", st == 200 and lst["items"] == []
          and [i["id"] for i in lst2["items"]] == [s1["id"]] and len(lst3["items"]) == 2, (lst, lst2, lst3))
    for q, field in [("created_after=yesterday", "created_after"), ("status=finished", "status"),
                     ("name_prefix=a%20b", "name_prefix"), ("tag=a%20b", "tag")]:
        st, _, doc = d.json("GET", "/v1/simulations?" + q)
        check("bad filter %s -> 422 %s" % (q, field), st == 422 and field in fields(doc), (st, doc))
    # models: tags, name prefix, status
    st, _, m1, m1d = train(d, "/v1/models", dict(TINY, simulation_id=s1["id"], name="lab-a"))
    st, _, m2 = d.json("POST", "/v1/models", dict(TINY, simulation_id=s1["id"], name="other-b",
                                                    training=dict(TINY["training"], pretrain_epochs=100000)))
    st, _, doc = d.json("PATCH", "/v1/models/lab-a", {"tags": ["sweep-1"], "notes": "baseline"})
    check("PATCH a model by name", st == 200 and doc["tags"] == ["sweep-1"] and doc["notes"] == "baseline" and doc["id"] == m1["id"], (st, doc))
    st, _, lst = d.json("GET", "/v1/models?name_prefix=lab")
    st2, _, lst2 = d.json("GET", "/v1/models?tag=sweep-1&status=succeeded")
    st3, _, lst3 = d.json("GET", "/v1/models?status=succeeded&name_prefix=other")
    check("models filter on name_prefix, tag and status", [i["id"] for i in lst["items"]] == [m1["id"]]
          and [i["id"] for i in lst2["items"]] == [m1["id"]] and lst2["items"][0]["tags"] == ["sweep-1"] and lst3["items"] == [], (lst, lst2, lst3))
    d.json("POST", "/v1/models/%s/cancel" % m2["id"])
    # datasets and fits
    st, _, ds = d.json("POST", "/v1/datasets", {"name": "run-1", "t": [0, 1, 2], "y": {"x": [0.1, 0.2, 0.1]}, "notes": "orig"})
    st, _, doc = d.json("PATCH", "/v1/datasets/" + ds["id"], {"tags": ["bench-a"]})
    check("PATCH a dataset keeps its notes", st == 200 and doc["tags"] == ["bench-a"] and doc["notes"] == "orig", (st, doc))
    st, _, lst = d.json("GET", "/v1/datasets?tag=bench-a&name_prefix=run")
    st2, _, doc2 = d.json("GET", "/v1/datasets?status=succeeded")
    check("datasets filter on tag and name_prefix; status is not theirs (422)", [i["id"] for i in lst["items"]] == [ds["id"]]
          and st2 == 422 and "status" in fields(doc2), (lst, doc2))
    st, _, fit = d.json("POST", "/v1/fits", {"dataset_id": ds["id"], "free": ["y0.x"], "method": "least_squares"})
    st, _, doc = d.json("PATCH", "/v1/fits/" + fit["id"], {"tags": ["fit-a"], "notes": "try"})
    st2, _, lst = d.json("GET", "/v1/fits?tag=fit-a")
    check("PATCH a fit, filter fits by tag", st == 200 and doc["tags"] == ["fit-a"] and doc["notes"] == "try"
          and [i["id"] for i in lst["items"]] == [fit["id"]] and lst["items"][0]["tags"] == ["fit-a"], (st, doc, lst))
    d.stop()


def test_comparisons(start, check):
    d = start("compare")
    st, _, sim = d.json("POST", "/v1/simulations", SIM)
    models = []
    for i, (w, lb) in enumerate([(16, 30), (16, 60), (12, 30)]):
        body = dict(TINY, simulation_id=sim["id"], name="cmp-%d" % i, network={"hidden_layers": 2, "width": w})
        body["training"] = dict(TINY["training"], lbfgs_iterations=lb)
        st, _, m, done = train(d, "/v1/models", body)
        d.json("PATCH", "/v1/models/" + m["id"], {"tags": ["sweep"]})
        models.append(done)
    check("three models train", all(m["status"] == "succeeded" for m in models), [m["status"] for m in models])
    refs = ["cmp-0", "cmp-1@1", models[2]["id"]]
    st, _, c = d.json("POST", "/v1/comparisons", {"models": refs, "against": sim["id"], "n_points": 41})
    ok = st == 200 and c["n_points"] == 41 and len(c["t"]) == 41 and len(c["table"]) == 3 and len(c["models"]) == 3
    check("POST /v1/comparisons -> table and trajectories on one grid", ok, (st, str(c)[:400]))
    if ok:
        t = np.array(c["t"])
        ref = np.array(sim["y"]["theta"])
        check("the grid is the stored simulation's span, the reference its trajectory",
              abs(t[0]) < 1e-15 and abs(t[-1] - 2) < 1e-15 and np.allclose(np.array(c["reference"]["theta"])[::2], ref[::5], atol=1e-8),
              (t[:3], c["reference"]["theta"][:3]))
        # parameters: (in + 1) w + (w + 1) w + (w + 1) 4 for 2 hidden layers of width w,
        # with the same input count in for both widths
        params = [r["parameters"] for r in c["table"]]
        n_in = (params[0] - 17 * 16 - 17 * 4) / 16 - 1
        check("parameter counts fit two hidden layers of 16, 16 and 12 on one input count",
              params[0] == params[1] and n_in == int(n_in) and n_in >= 1
              and params[2] == (n_in + 1) * 12 + 13 * 12 + 13 * 4, (params, n_in))
        for k, m in enumerate(models):
            st, _, p = d.json("POST", "/v1/models/%s/predict" % m["id"], {"t": c["t"]})
            yp = {comp: np.array(p["y"][comp]) for comp in ("x", "theta", "v", "omega")}
            yr = {comp: np.array(c["reference"][comp]) for comp in yp}
            row = c["table"][k]
            e = np.abs(yp["theta"] - yr["theta"])
            good = (row["model_id"] == m["id"] and c["models"][k]["y"]["theta"] == p["y"]["theta"]
                    and abs(row["metrics"]["theta"]["mae"] - e.mean()) < 1e-12
                    and abs(row["metrics"]["theta"]["rmse"] - np.sqrt((e ** 2).mean())) < 1e-12
                    and abs(row["metrics"]["theta"]["max_abs"] - e.max()) < 1e-15
                    and abs(row["metrics"]["theta"]["rel_l2"] - np.linalg.norm(e) / np.linalg.norm(yr["theta"])) < 1e-12
                    and row["training_seconds"] > 0 and row["epochs"] == sum(v.get("epochs", v.get("iterations", 0)) for v in m["timings"].values() if isinstance(v, dict))
                    and row["parameters"] == params[k])
            check("comparison row %d: figures equal NumPy's on the model's own predictions" % k, good, (row, e.max()))
    st, h, raw = d.request("POST", "/v1/comparisons?format=csv", body=__import__("json").dumps({"models": refs}).encode(),
                           headers={"Content-Type": "application/json"})
    rows = list(csv.DictReader(io.StringIO(raw.decode()))) if st == 200 else []
    check("comparison as CSV: one row per model and component", st == 200 and h["content-type"].startswith("text/csv")
          and len(rows) == 12 and rows[0]["model_id"] == models[0]["id"] and rows[1]["component"] == "theta", (st, raw[:300]))
    st, h, raw = d.request("POST", "/v1/comparisons?format=csv&part=trajectories",
                           body=__import__("json").dumps({"models": refs, "n_points": 11}).encode(),
                           headers={"Content-Type": "application/json"})
    lines = raw.decode().splitlines() if st == 200 else []
    check("trajectories as CSV", st == 200 and len(lines) == 12 and lines[0].startswith("t,reference.x,")
          and lines[0].count(",") == 4 + 12, (st, lines[:2]))
    ds_t = [0.0, 0.3, 0.9, 1.4, 5.0]
    st, _, ds = d.json("POST", "/v1/datasets", {"t": ds_t, "y": {"theta": [0.05, None, 0.04, 0.03, 0.0]}})
    st, _, c = d.json("POST", "/v1/comparisons", {"models": ["cmp-0"], "against": ds["id"]})
    check("against a dataset: its times in the models' span, only measured samples count",
          st == 200 and c["t"] == [0.0, 0.3, 0.9, 1.4] and set(c["reference"]) == {"theta"}
          and c["table"][0]["metrics"]["theta"]["n"] == 3 and set(c["table"][0]["metrics"]) == {"theta"}, (st, str(c)[:300]))
    for body, field in [({"models": []}, "models"), ({"models": ["cmp-0", "cmp-0"]}, "models[1]"),
                        ({"models": ["nosuch"]}, "models[0]"), ({"models": ["cmp-0"], "against": "x"}, "against"),
                        ({"models": ["cmp-0"], "against": "sim_00000000000000000000"}, "against"),
                        ({"models": ["cmp-0"], "n_points": 1}, "n_points")]:
        st, _, doc = d.json("POST", "/v1/comparisons", body)
        check("comparison %s -> 422 %s" % (body, field), st == 422 and field in fields(doc), (st, doc))
    # the compare view
    st, _, v = d.json("GET", "/v1/models?tag=sweep&view=compare&sort=metrics.rmse.theta")
    rmse = [r["metrics"]["theta"]["rmse"] for r in v.get("items", [])]
    check("GET /v1/models?tag=&view=compare: only the differing hyperparameters, sorted",
          st == 200 and len(rmse) == 3 and rmse == sorted(rmse)
          and set(v["params"]) == {"name", "network.width", "training.lbfgs_iterations"}
          and all(set(r["params"]) == set(v["params"]) for r in v["items"]), (st, str(v)[:500]))
    st, _, v2 = d.json("GET", "/v1/models?tag=sweep&view=compare&sort=-training_seconds")
    secs = [r["training_seconds"] for r in v2.get("items", [])]
    check("compare view sorted descending", st == 200 and secs == sorted(secs, reverse=True), secs)
    st, _, doc = d.json("GET", "/v1/models?view=grid")
    check("bad view -> 422 view", st == 422 and "view" in fields(doc), (st, doc))
    d.stop()


SECTIONS = [test_versions, test_warm_start, test_tags, test_comparisons]
