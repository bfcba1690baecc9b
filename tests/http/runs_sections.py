"""runs_sections.py: the daemon suite's sections for runs a user keeps tidy:
simulation names (stored, listed, filtered, shown), runs that are not
stored ("store": false), bulk deletes by filter with their cascade rules
and scopes, t_eval as the span, every bad field at once with the names near
an unknown one, and 404s that echo what they did not find. Run by suite.py
with its start() and check().

Every daemon here runs with --workers 0: a model or fit only has to exist
(queued) to hold on to its simulation or dataset, so nothing trains and
each section takes a second or so.
"""
import csv
import io
import json
import os
import sqlite3
import subprocess
import tempfile

from fits_sections import fields  # noqa: E402

SIM = {"y0": [0.05, 0.05, 0, 0], "t_span": [0, 1], "n_points": 11}
TINY = {"preset": "accurate", "network": {"hidden_layers": 1, "width": 8},
        "training": {"pretrain_epochs": 10, "physics_epochs": 10, "lbfgs_iterations": 2,
                     "n_collocation": 50, "windows": 1}}
ADMIN = "runs-admin-token-0123456789"
WRITER = "runs-write-token-0123456789"


def rows(db, sql, *args):
    con = sqlite3.connect(db)
    try:
        return con.execute(sql, args).fetchall()
    finally:
        con.close()


def tokens():
    """A token file with an admin and a write token (mode 600)."""
    path = os.path.join(tempfile.mkdtemp(prefix="pendulumd-runs-"), "tokens")
    with open(path, "w") as f:
        f.write("%s admin\n%s write\n" % (ADMIN, WRITER))
    os.chmod(path, 0o600)
    return path


def test_sim_names(start, check):
    d = start("runs-names", args=["--workers", "0"])
    st, h, a = d.json("POST", "/v1/simulations", dict(SIM, name="scan-a.1"))
    check("POST with a name -> 201, the name in the reply", st == 201 and a["name"] == "scan-a.1", (st, a))
    st, _, raw = d.request("GET", "/v1/simulations/" + a["id"])
    st2, _, post_raw = d.request("POST", "/v1/simulations", dict(SIM, name="scan-a.1", request_id="r-a"))
    st3, _, again = d.request("GET", "/v1/simulations/" + json_id(post_raw))
    check("GET shows the name; POST and GET agree byte for byte", st == 200 and b'"name":"scan-a.1"' in raw
          and st2 == 201 and post_raw == again, (st, raw[:200], st2, post_raw[:120]))
    st, _, b = d.json("POST", "/v1/simulations", dict(SIM, name="scan-b"))
    st, _, c = d.json("POST", "/v1/simulations", SIM)
    check("unnamed: name null", st == 201 and c["name"] is None, c.get("name"))
    check("the name is a column of the row", rows(d.db, "SELECT name FROM simulations WHERE id = ?", b["id"])
          == [("scan-b",)], rows(d.db, "SELECT id, name FROM simulations"))
    st, _, lst = d.json("GET", "/v1/simulations?name_prefix=scan-a")
    ids = [i["id"] for i in lst.get("items", [])]
    check("?name_prefix= filters simulations, names listed", st == 200 and len(ids) == 2 and b["id"] not in ids
          and all(i["name"] == "scan-a.1" for i in lst["items"]), (st, lst))
    st, _, lst = d.json("GET", "/v1/simulations?name_prefix=scan&limit=100")
    check("?name_prefix=scan keeps both names, not the unnamed", st == 200 and len(lst["items"]) == 3
          and c["id"] not in [i["id"] for i in lst["items"]], (st, len(lst.get("items", []))))
    for bad in ("", "a b", "..", "x" * 65, 7):
        st, _, doc = d.json("POST", "/v1/simulations", dict(SIM, name=bad))
        check("name %r -> 422 name" % (bad,), st == 422 and "name" in fields(doc), (st, doc))
    st, _, doc = d.json("POST", "/v1/sweeps", {"base": dict(SIM, name="x"), "vary": {"y0.x": [0.1, 0.2]}})
    check("a sweep's base takes no name (the runs are not simulations)", st == 422
          and "base.name" in fields(doc), (st, doc))
    d.stop()


def json_id(raw):
    return json.loads(raw)["id"]


def test_unstored_runs(start, check, binary):
    d = start("runs-unstored", args=["--workers", "0", "--max-points", "500"])
    before = rows(d.db, "SELECT count(*) FROM simulations")[0][0]
    st, h, doc = d.json("POST", "/v1/simulations", dict(SIM, store=False, name="probe"))
    check("store: false -> 200, id null, stored false, the name, no Location", st == 200 and doc["id"] is None
          and doc["stored"] is False and doc["created_at"] is None and doc["name"] == "probe"
          and "location" not in h and len(doc["t"]) == 11, (st, h, str(doc)[:300]))
    check("store: false keeps no row", rows(d.db, "SELECT count(*) FROM simulations")[0][0] == before,
          rows(d.db, "SELECT count(*) FROM simulations"))
    st, _, kept = d.json("POST", "/v1/simulations", SIM)
    check("the unstored run has the stored run's numbers", st == 201 and kept["y"] == doc["y"]
          and kept["t"] == doc["t"] and kept["energy"] == doc["energy"], (st,))
    st, h, body = d.request("POST", "/v1/simulations?format=csv", dict(SIM, store=False))
    st2, _, stored_csv = d.request("GET", "/v1/simulations/%s?format=csv" % kept["id"])
    table = list(csv.reader(io.StringIO(body.decode())))
    check("store: false as CSV -> 200, the stored run's table, no Location", st == 200
          and h.get("content-type", "").startswith("text/csv") and "location" not in h
          and body == stored_csv and len(table) == 12, (st, h, body[:200]))
    st, _, doc = d.json("POST", "/v1/simulations", dict(SIM, store=False, n_points=501))
    check("store: false still obeys the point limit -> 422 n_points", st == 422 and "n_points" in fields(doc), (st, doc))
    st, _, doc = d.json("POST", "/v1/simulations", dict(SIM, store=False, request_id="r1"))
    check("store: false with a request_id -> 422 request_id", st == 422 and "request_id" in fields(doc), (st, doc))
    st, _, doc = d.json("POST", "/v1/simulations", dict(SIM, store="no"))
    check("store must be a boolean -> 422 store", st == 422 and "store" in fields(doc), (st, doc))
    check("still no row for any of them", rows(d.db, "SELECT count(*) FROM simulations")[0][0] == before + 1,
          rows(d.db, "SELECT count(*) FROM simulations"))
    cli = subprocess.run([binary, "simulate", "-"], input=json.dumps(dict(SIM, name="offline", store=False)).encode(),
                         capture_output=True)
    out = json.loads(cli.stdout) if cli.returncode == 0 else {}
    check("pendulumd simulate takes a name (and store) and shows the name", cli.returncode == 0
          and out.get("name") == "offline" and out.get("y") == kept["y"], (cli.returncode, cli.stderr[-300:]))
    d.stop()


def test_bulk_delete(start, check):
    d = start("runs-bulk", args=["--workers", "0", "--api-token-file", tokens()], token=ADMIN)
    sims = {}
    for name, tags in (("s1", ["scratch"]), ("s2", ["scratch"]), ("s3", ["scratch", "keep"]), ("s4", [])):
        st, _, doc = d.json("POST", "/v1/simulations?fields=summary", dict(SIM, name="bulk-" + name))
        sims[name] = doc["id"]
        if tags:
            d.json("PATCH", "/v1/simulations/" + doc["id"], {"tags": tags})
    st, _, model = d.json("POST", "/v1/models", dict(TINY, simulation_id=sims["s1"]))
    check("a model (queued: no workers) uses s1", st == 202, (st, model))
    st, _, doc = d.json("DELETE", "/v1/simulations")
    check("DELETE /v1/simulations without a filter -> 422, nothing deleted", st == 422
          and "at least one filter" in doc.get("detail", "")
          and rows(d.db, "SELECT count(*) FROM simulations")[0][0] == 4, (st, doc))
    st, _, doc = d.json("DELETE", "/v1/simulations?tag=scratch",
                        headers={"Authorization": "Bearer " + WRITER})
    check("a write token may not bulk delete -> 403", st == 403, (st, doc))
    st, _, dry = d.json("DELETE", "/v1/simulations?tag=scratch&dry_run=true")
    check("dry run: what would go and what would be refused, nothing deleted", st == 200 and dry["dry_run"] is True
          and dry["matched"] == 3 and sorted(dry["deleted"]) == sorted([sims["s2"], sims["s3"]])
          and [r["id"] for r in dry["refused"]] == [sims["s1"]] and dry["refused"][0]["status"] == 409
          and model["id"] in dry["refused"][0]["detail"]
          and rows(d.db, "SELECT count(*) FROM simulations")[0][0] == 4, (st, dry))
    st, _, out = d.json("DELETE", "/v1/simulations?tag=scratch")
    check("bulk delete by tag: count and ids deleted, the used one refused with why", st == 200
          and out["dry_run"] is False and out["deleted_count"] == 2 and sorted(out["deleted"]) == sorted(dry["deleted"])
          and out["refused_count"] == 1 and out["refused"][0]["id"] == sims["s1"]
          and out["refused"][0]["status"] == 409 and "cascade" in out["refused"][0]["detail"]
          and out["more"] is False, (st, out))
    left = sorted(r[0] for r in rows(d.db, "SELECT id FROM simulations"))
    check("the others are still there", left == sorted([sims["s1"], sims["s4"]]), left)
    st, _, out = d.json("DELETE", "/v1/simulations?tag=scratch&cascade=true")
    check("?cascade=true: the used one goes with its model (as a single DELETE)", st == 200
          and out["deleted"] == [sims["s1"]] and rows(d.db, "SELECT count(*) FROM models")[0][0] == 0, (st, out))
    st, _, out = d.json("DELETE", "/v1/simulations?tag=scratch")
    check("nothing left to match: 200, empty", st == 200 and out["matched"] == 0 and out["deleted"] == [], (st, out))
    st, _, doc = d.json("DELETE", "/v1/simulations?tag=scratch&dry_run=perhaps")
    check("?dry_run=perhaps -> 422 dry_run", st == 422 and "dry_run" in fields(doc), (st, doc))
    st, _, doc = d.json("DELETE", "/v1/fits?name_prefix=x")
    check("a filter the list does not take -> 422 naming it", st == 422 and "name_prefix" in fields(doc), (st, doc))

    # models by name, datasets with their fits, fits by status
    st, _, m1 = d.json("POST", "/v1/models", dict(TINY, simulation_id=sims["s4"], name="tmp-m"))
    st, _, m2 = d.json("POST", "/v1/models", dict(TINY, simulation_id=sims["s4"], name="keep-m"))
    st, _, out = d.json("DELETE", "/v1/models?name_prefix=tmp-")
    check("DELETE /v1/models?name_prefix= deletes the queued model", st == 200 and out["deleted"] == [m1["id"]]
          and rows(d.db, "SELECT id FROM models") == [(m2["id"],)], (st, out))
    ds = {"name": "bulk-ds", "t": [0, 0.5, 1], "y": {"x": [0.05, 0.0, -0.04]}}
    st, _, dset = d.json("POST", "/v1/datasets", ds)
    st, _, fit = d.json("POST", "/v1/fits", {"dataset_id": dset["id"], "free": ["k1"], "params": {"k1": 4}})
    check("a fit (queued) uses the dataset", st == 202, (st, fit))
    st, _, out = d.json("DELETE", "/v1/datasets?name_prefix=bulk-")
    check("a dataset a fit uses is refused (409, why)", st == 200 and out["deleted"] == []
          and out["refused"][0]["id"] == dset["id"] and out["refused"][0]["status"] == 409, (st, out))
    st, _, out = d.json("DELETE", "/v1/fits?status=queued")
    st2, _, out2 = d.json("DELETE", "/v1/datasets?name_prefix=bulk-")
    check("fits by status, then the dataset goes", st == 200 and out["deleted"] == [fit["id"]]
          and st2 == 200 and out2["deleted"] == [dset["id"]], (st, out, st2, out2))

    # sweeps by tag: a small sweep answers at once (no worker needed)
    sweep = {"base": dict(SIM), "vary": {"y0.theta": [0.1, 0.2]}}
    made = []
    for tags in (["scratch"], ["keep"]):
        st, _, w = d.json("POST", "/v1/sweeps", sweep)
        made.append(w["id"])
        d.json("PATCH", "/v1/sweeps/" + w["id"], {"tags": tags})
    st, _, out = d.json("DELETE", "/v1/sweeps?tag=scratch")
    left = [r[0] for r in rows(d.db, "SELECT id FROM sweeps")]
    check("DELETE /v1/sweeps?tag= deletes the tagged sweep only", st == 200 and out["deleted"] == [made[0]]
          and left == [made[1]], (st, out, left))
    st, _, doc = d.json("DELETE", "/v1/sweeps?name_prefix=x")
    check("sweeps have no names: ?name_prefix= -> 422 naming it", st == 422 and "name_prefix" in fields(doc), (st, doc))
    d.stop()


def test_t_eval_span(start, check):
    d = start("runs-teval", args=["--workers", "0"])
    st, _, doc = d.json("POST", "/v1/simulations", {"y0": [0.05, 0, 0, 0], "t_eval": [0.5, 0.75, 2]})
    check("t_eval alone: 201, the span is its first and last time", st == 201 and doc["t"] == [0.5, 0.75, 2]
          and doc["spec"]["t_span"] == [0.5, 2], (st, str(doc)[:300]))
    for body, field in (({"y0": [0, 0, 0, 0], "t_eval": [1, 0.5]}, "t_eval"),
                        ({"y0": [0, 0, 0, 0], "t_eval": [1]}, "t_eval"),
                        ({"y0": [0, 0, 0, 0]}, "t_span")):
        st, _, doc = d.json("POST", "/v1/simulations", body)
        check("%s -> 422 %s" % (body, field), st == 422 and field in fields(doc), (st, doc))
    d.stop()


def test_errors_at_once(start, check):
    d = start("runs-errors", args=["--workers", "0"])
    st, _, doc = d.json("POST", "/v1/simulations", dict(SIM, params={"M": -1, "k": 5}))
    msgs = {e["field"]: e["message"] for e in doc.get("errors", [])}
    check("params M -1 and k 5: both reported, k with the names near it", st == 422
          and set(msgs) == {"params.M", "params.k"} and "did you mean k1 or k2?" in msgs["params.k"]
          and doc["detail"].startswith("2 invalid fields"), (st, doc))
    st, _, doc = d.json("POST", "/v1/simulations", dict(SIM, tspan=[0, 1], methd="rk45"))
    msgs = {e["field"]: e["message"] for e in doc.get("errors", [])}
    check("top-level typos suggest t_span and method", st == 422 and "did you mean t_span?" in msgs.get("tspan", "")
          and "did you mean method?" in msgs.get("methd", ""), (st, doc))
    st, _, doc = d.json("POST", "/v1/models", dict(TINY, simulation=SIM, training={"lbfgs_iteration": 3}))
    check("a training field typo names the field near it", st == 422
          and any("did you mean lbfgs_iterations?" in e["message"] for e in doc.get("errors", [])), (st, doc))
    st, _, doc = d.json("GET", "/v1/simulations/sim_0000nothere")
    check("404 echoes the id: member and detail", st == 404 and doc.get("id") == "sim_0000nothere"
          and "sim_0000nothere" in doc.get("detail", ""), (st, doc))
    for path in ("/v1/models/no-such-model", "/v1/datasets/ds_nothere", "/v1/fits/fit_nothere"):
        st, _, doc = d.json("GET", path)
        want = path.rsplit("/", 1)[1]
        check("GET %s -> 404 naming it" % path, st == 404 and doc.get("id") == want and want in doc["detail"], (st, doc))
    st, _, doc = d.json("DELETE", "/v1/simulations/sim_gone")
    check("DELETE of a missing id -> 404 naming it", st == 404 and doc.get("id") == "sim_gone", (st, doc))
    d.stop()


def sections(binary):
    return [test_sim_names, lambda start, check: test_unstored_runs(start, check, binary), test_bulk_delete,
            test_t_eval_span, test_errors_at_once]
