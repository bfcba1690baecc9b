"""suite.py BUILD_DIR: end-to-end tests of `pendulumd serve`, the HTTP/JSON API daemon.

Every section starts its own daemon(s) on free loopback ports with a
database in a temporary folder, so sections are independent. Results are
one line per check and "N passed, N failed" last; the exit status is 1 when
anything failed. No timing assertions: speed is bench/http.sh's business.
"""
import json
import os
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
import traceback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pdclient import Daemon, Tally, kill_all, raw_exchange  # noqa: E402
from slowclients import test_slow_clients  # noqa: E402
from daemontrain import test_daemon_training  # noqa: E402
import fits_sections  # noqa: E402
import events_sections  # noqa: E402
import sens_sections  # noqa: E402
import sweeps_sections  # noqa: E402
import experiments_sections  # noqa: E402
import jobs_sections  # noqa: E402
import runs_sections  # noqa: E402
import predict_sections  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = sys.argv[1] if len(sys.argv) > 1 else "build"
BIN = os.path.abspath(os.path.join(ROOT, BUILD, "pendulumd")) if not os.path.isabs(BUILD) else os.path.join(BUILD, "pendulumd")
TOKEN = "test-token-0123456789abcdef"

TALLY = Tally()
check = TALLY.check
daemons = []


def section(fn):
    """Run a section; an exception is one failure, daemons are stopped."""
    try:
        fn()
    except Exception:
        check(fn.__name__, False, traceback.format_exc())


def start(name, **kw):
    d = Daemon(BIN, WORK, name=name, **kw).start()
    daemons.append(d)
    return d


def cases():
    with open(os.path.join(ROOT, "data", "cases.json")) as f:
        data = json.load(f)
    specs = []
    for c in data["cases"]:
        specs.append((c["name"], {"params": data["params"], "y0": c["y0"], "t_span": data["t_span"],
                                  "n_points": data["n_points"]}))
    return specs


def no_busy_problems(log):
    """Lines reporting a locked database (none may appear)."""
    return [l for l in log.splitlines() if "event=db_busy" in l or "database is locked" in l
            or "event=db_error" in l]


def shortest_reals(text):
    """Whether every real in a JSON text is written short (jtext), not as
    %.17g: at most one digit more than Python's shortest repr of it."""
    reals = []
    json.loads(text, parse_float=lambda tok: reals.append(tok) or float(tok))

    def digits(tok):
        mant = tok.lower().split("e")[0].replace("-", "").replace(".", "").strip("0")
        return len(mant) or 1
    return bool(reals) and all(digits(t) <= digits(repr(float(t))) + 1 for t in reals)


def stored(db, sql, *args):
    con = sqlite3.connect(db)
    try:
        return con.execute(sql, args).fetchone()
    finally:
        con.close()


def problem_field(doc):
    return [e.get("field") for e in (doc or {}).get("errors", [])]


def is_problem(h, doc, status):
    return (h.get("content-type", "").startswith("application/problem+json") and doc is not None
            and doc.get("status") == status and "title" in doc and "type" in doc and "detail" in doc)


# ---- sections -------------------------------------------------------------------

def test_simulations():
    d = start("sims", args=["--api-token-file", TOKEN_FILE], token=TOKEN)
    st, h, doc = d.json("GET", "/healthz", auth=False)
    check("healthz open without token", st == 200 and doc == {"status": "ok"}, (st, doc))
    st, _, doc = d.json("GET", "/readyz", auth=False)
    check("readyz", st == 200 and doc.get("status") == "ready", (st, doc))

    bodies = {}
    for name, spec in cases():
        st, h, raw = d.request("POST", "/v1/simulations", spec)
        doc = json.loads(raw) if raw else {}
        ok = st == 201 and h.get("location") == "/v1/simulations/" + doc.get("id", "?")
        ok = ok and doc.get("status") == "success" and len(doc.get("t", [])) == 1001
        ok = ok and all(len(doc["y"][k]) == 1001 for k in ("x", "theta", "v", "omega"))
        ok = ok and doc["y"]["theta"][0] == spec["y0"][1] and "created_at" in doc and doc["nonfinite"] == 0
        check("simulate %s: 201, Location, 1001 points" % name, ok, (st, h, raw[:300]))
        if st == 201:
            bodies[doc["id"]] = raw
            cli = subprocess.run([BIN, "simulate", "-"], input=json.dumps(spec).encode(), capture_output=True)
            ref = json.loads(cli.stdout)
            same = ref["t"] == doc["t"] and ref["y"] == doc["y"] and ref["energy"] == doc["energy"]
            check("simulate %s: same numbers as `pendulumd simulate`" % name, same)
    ids = list(bodies)
    sid = ids[-1]
    st, _, raw = d.request("GET", "/v1/simulations/" + sid)
    check("GET equals the POST body byte for byte", st == 200 and raw == bodies[sid], (st, raw[:200]))
    st, h, doc = d.json("GET", "/v1/simulations/%s?fields=summary" % sid)
    check("fields=summary has no arrays", st == 200 and "t" not in doc and "y" not in doc
          and "values" not in doc["energy"] and doc["n_points"] == 1001, doc)
    st, h, raw = d.request("GET", "/v1/simulations/%s?format=csv" % sid)
    lines = raw.decode().splitlines()
    check("format=csv", st == 200 and h["content-type"].startswith("text/csv")
          and lines[0] == "t,x,theta,v,omega,energy" and len(lines) == 1002, (st, h, lines[:2]))
    st, h, raw2 = d.request("GET", "/v1/simulations/" + sid, headers={"Accept": "text/csv"})
    check("Accept: text/csv", st == 200 and raw2 == raw, st)

    # integer and real numbers alike; request_id idempotency
    spec = {"y0": [0, 1, 0, 0], "t_span": [0, 2], "n_points": 21.0, "request_id": "nb-retry-1"}
    st1, h1, r1 = d.request("POST", "/v1/simulations", spec)
    st2, h2, r2 = d.request("POST", "/v1/simulations", spec)
    check("integers and reals alike (n_points 21.0)", st1 == 201 and json.loads(r1)["n_points"] == 21, (st1, r1[:200]))
    check("request_id retry returns the same resource", st2 == 200 and r1 == r2
          and h2.get("location") == h1.get("location"), (st2, r2[:200]))
    ids.append(json.loads(r1)["id"])

    # pagination: newest first, limit + cursor, no duplicates
    seen, cursor, pages = [], None, 0
    while True:
        path = "/v1/simulations?limit=2" + ("&cursor=" + cursor if cursor else "")
        st, _, doc = d.json("GET", path)
        if st != 200:
            break
        pages += 1
        seen += [it["id"] for it in doc["items"]]
        check("list items are summaries", all("t" not in it for it in doc["items"]))
        cursor = doc["next_cursor"]
        if not cursor or pages > 10:
            break
    check("pagination walks every simulation newest first", seen == list(reversed(ids)) and pages == 3,
          (seen, ids, pages))

    # delete
    victim = ids[0]
    st, _, raw = d.request("DELETE", "/v1/simulations/" + victim)
    check("DELETE 204", st == 204 and raw == b"", st)
    st, _, doc = d.json("GET", "/v1/simulations/" + victim)
    check("GET after DELETE 404", st == 404, st)
    st, _, doc = d.json("DELETE", "/v1/simulations/" + victim)
    check("DELETE twice 404", st == 404, st)

    st, _, doc = d.json("GET", "/metrics", auth=False)
    st, _, raw = d.request("GET", "/metrics", auth=False)
    text = raw.decode()
    check("metrics: requests by route and status", st == 200 and
          'pendulumd_http_requests_total{method="POST",route="/v1/simulations",status="201"} 6' in text, text[:600])
    check("metrics: latency histogram", 'pendulumd_http_request_duration_seconds_bucket{method="GET",route="/v1/simulations/{id}",le="+Inf"}' in text)
    log = d.log_text()
    check("request log line", "event=request method=POST route=\"/v1/simulations\" path=\"/v1/simulations\" status=201 duration_ms=" in log, log[-500:])
    rc = d.stop()
    check("SIGTERM exits 0", rc == 0, rc)
    check("shutdown logged", "event=stopped status=0" in d.log_text())
    return bodies


def test_errors():
    d = start("errors", args=["--max-body", "64K", "--max-points", "5000"])
    base = {"y0": [0, 1, 0, 0], "t_span": [0, 1]}

    def refuse(name, body, status, field, **kw):
        st, h, doc = d.json("POST", "/v1/simulations", body, **kw)
        ok = st == status and is_problem(h, doc, status)
        if field is not None:
            ok = ok and field in problem_field(doc)
        check("%s -> %d %s" % (name, status, field or ""), ok, (st, doc))

    refuse("malformed JSON", '{"y0": [0,', 400, None, ctype="application/json")
    refuse("duplicate keys", '{"y0":[0,1,0,0],"y0":[0,1,0,0],"t_span":[0,1]}', 400, None, ctype="application/json")
    refuse("NaN", '{"y0":[0,NaN,0,0],"t_span":[0,1]}', 422, "y0[1]", ctype="application/json")
    refuse("negative mass", dict(base, params={"M": -1}), 422, "params.M")
    refuse("reversed t_span", {"y0": [0, 1, 0, 0], "t_span": [1, 0]}, 422, "t_span")
    refuse("more points than allowed", dict(base, n_points=5001), 422, "n_points")
    refuse("unknown key", dict(base, colour="red"), 422, "colour")
    refuse("unknown nested key", dict(base, params={"mass": 1}), 422, "params.mass")
    refuse("wrong type", dict(base, method=5), 422, "method")
    refuse("bad request_id", dict(base, request_id=""), 422, "request_id")
    refuse("text/plain body", json.dumps(base), 415, None, ctype="text/plain")
    refuse("no content type", json.dumps(base), 415, None, ctype="")
    big = json.dumps(dict(base, t_eval=[i * 1e-6 for i in range(20000)]))
    refuse("Content-Length over the cap", big, 413, None, ctype="application/json")
    # Chunked upload without a length: cut off while reading.
    chunk = b"[" + b"0," * 40000
    req = (b"POST /v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
           b"Transfer-Encoding: chunked\r\n\r\n" + (b"%x\r\n" % len(chunk)) + chunk + b"\r\n0\r\n\r\n")
    out = raw_exchange(d.port, req)
    check("chunked body over the cap -> 413", out.startswith(b"HTTP/1.1 413"), out[:200])

    st, h, doc = d.json("GET", "/v1/simulations/sim_doesnotexist")
    check("unknown id -> 404", st == 404 and is_problem(h, doc, 404), (st, doc))
    out = raw_exchange(d.port, b"GET /v1/simulations/a%0Aevent=forged HTTP/1.1\r\nHost: x\r\n"
                       b"Connection: close\r\n\r\n")
    check("a decoded newline in the path stays inside its log line", out.startswith(b"HTTP/1.1 404")
          and not any(l.startswith("event=forged") for l in d.log_text().splitlines()), out[:100])
    st, h, doc = d.json("GET", "/v1/nothing")
    check("unknown route -> 404", st == 404 and is_problem(h, doc, 404), (st, doc))
    st, h, doc = d.json("PUT", "/v1/simulations")
    check("405 with Allow", st == 405 and is_problem(h, doc, 405) and h.get("allow") == "POST, GET, HEAD, DELETE", (st, h))
    st, h, doc = d.json("PUT", "/v1/simulations/x")
    check("405 with Allow on an item", st == 405 and h.get("allow") == "GET, HEAD, DELETE, PATCH", (st, h))
    for q, field in (("limit=0", "limit"), ("limit=abc", "limit"), ("cursor=zzz", "cursor")):
        st, h, doc = d.json("GET", "/v1/simulations?" + q)
        check("list ?%s -> 422 %s" % (q, field), st == 422 and field in problem_field(doc), (st, doc))
    st, _, raw = d.request("POST", "/v1/simulations", dict(base, n_points=3))
    sid = json.loads(raw)["id"]
    for q, field in (("format=xml", "format"), ("fields=some", "fields"), ("format=csv&fields=summary", "fields")):
        st, h, doc = d.json("GET", "/v1/simulations/%s?%s" % (sid, q))
        check("get ?%s -> 422 %s" % (q, field), st == 422 and field in problem_field(doc), (st, doc))
    st, h, doc = d.json("DELETE", "/v1/simulations/%s?cascade=maybe" % sid)
    check("delete ?cascade=maybe -> 422 cascade", st == 422 and "cascade" in problem_field(doc), (st, doc))
    # A solver that stops early is a stored result, not an error.
    st, _, doc = d.json("POST", "/v1/simulations", dict(base, max_steps=3))
    check("solver stopping early is reported, non-finite as null",
          st == 201 and doc["status"] == "step_limit" and doc["nonfinite"] > 0 and None in doc["y"]["x"], (st, str(doc)[:300]))
    d.stop()


def test_auth():
    d = start("auth", args=["--api-token-file", TOKEN_FILE], token=TOKEN)
    st, h, doc = d.json("GET", "/v1/simulations", auth=False)
    check("no token -> 401", st == 401 and is_problem(h, doc, 401) and "www-authenticate" in h, (st, h))
    st, _, _ = d.json("GET", "/v1/simulations", headers={"Authorization": "Bearer " + TOKEN[:-1] + "X"})
    check("wrong token -> 401", st == 401, st)
    st, _, _ = d.json("GET", "/v1/simulations", headers={"Authorization": "Bearer " + TOKEN + "extra"})
    check("longer token -> 401", st == 401, st)
    st, _, _ = d.json("GET", "/v1/simulations", headers={"Authorization": "Basic " + TOKEN})
    check("other scheme -> 401", st == 401, st)
    st, _, _ = d.json("GET", "/v1/simulations")
    check("right token -> 200", st == 200, st)
    st, _, _ = d.json("POST", "/v1/simulations", {"y0": [0, 1, 0, 0], "t_span": [0, 1]}, auth=False)
    check("POST without token -> 401", st == 401, st)
    for p in ("/healthz", "/readyz", "/metrics"):
        st, _, _ = d.request("GET", p, auth=False)
        check("%s open" % p, st == 200, st)
    d.stop()


def test_durability():
    d = start("durable")
    bodies = {}
    for i, (name, spec) in enumerate(cases()):
        st, _, raw = d.request("POST", "/v1/simulations", dict(spec, n_points=201))
        if st == 201:
            bodies[json.loads(raw)["id"]] = raw
    rc = d.kill9()
    check("kill -9", rc == -signal.SIGKILL, rc)
    d.start()
    same = all(d.request("GET", "/v1/simulations/" + i)[2] == b for i, b in bodies.items())
    check("every 201 survives kill -9 byte for byte", len(bodies) == 5 and same)
    d.stop()
    d.start()
    same = all(d.request("GET", "/v1/simulations/" + i)[2] == b for i, b in bodies.items())
    check("and a clean restart", same)
    latest = len([f for f in os.listdir(os.path.join(ROOT, "migrations")) if f.endswith(".sql")])
    check("migrations not re-applied", d.log_text().count("schema_from=%d schema_to=%d" % (latest, latest)) == 2,
          d.log_text()[-800:])
    d.stop()
    # A database from a newer binary is refused.
    con = sqlite3.connect(d.db)
    con.execute("PRAGMA user_version = 99")
    con.commit()
    con.close()
    p = subprocess.run([BIN, "serve", "--listen", "127.0.0.1:0", "--db", d.db], capture_output=True, timeout=30)
    check("newer database refused", p.returncode == 1 and b"newer" in p.stderr, (p.returncode, p.stderr[-300:]))
    # A bad --listen is a usage error found before anything is created on disk.
    fresh = os.path.join(os.path.dirname(d.db), "not-created", "x.db")
    for bad in ("localhost", "localhost:18089", "127.0.0.1:+1", "127.0.0.1:", "[::1]8080"):
        p = subprocess.run([BIN, "serve", "--listen", bad, "--db", fresh], capture_output=True, timeout=30)
        check("bad --listen %s: exit 2, named, no folder created" % bad,
              p.returncode == 2 and b"--listen" in p.stderr and not os.path.exists(os.path.dirname(fresh)),
              (p.returncode, p.stderr[-300:]))


def test_concurrency():
    d = start("conc", args=["--max-conns-per-ip", "64"])
    statuses, lock = [], threading.Lock()
    spec = {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 10], "n_points": 1001}

    def client(k):
        for j in range(6):
            st, _, raw = d.request("POST", "/v1/simulations", spec)
            got = [st]
            if st == 201:
                sid = json.loads(raw)["id"]
                got.append(d.request("GET", "/v1/simulations/" + sid + "?fields=summary")[0])
                got.append(d.request("GET", "/v1/simulations?limit=5")[0])
                if j % 3 == 0:
                    got.append(d.request("DELETE", "/v1/simulations/" + sid)[0])
            with lock:
                statuses.extend(got)

    threads = [threading.Thread(target=client, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    bad = [s for s in statuses if s >= 500]
    check("8 parallel clients: no 5xx", not bad and len(statuses) > 100, (len(statuses), bad[:5]))
    log = d.log_text()
    check("no SQLITE_BUSY in the log", not no_busy_problems(log))
    d.stop()


# ---- models -----------------------------------------------------------------------

TINY = {"preset": "accurate", "network": {"hidden_layers": 2, "width": 16},
        "training": {"pretrain_epochs": 300, "physics_epochs": 300, "lbfgs_iterations": 50,
                     "n_collocation": 100, "windows": 1}}
SIM_SHORT = {"y0": [0.05, 0.05, 0, 0], "t_span": [0, 2], "n_points": 101}


def wait_model(d, mid, states=("succeeded", "failed", "cancelled"), timeout=120, pred=None):
    deadline = time.time() + timeout
    doc = None
    while time.time() < deadline:
        st, _, doc = d.json("GET", "/v1/models/" + mid)
        if st == 200 and (doc["status"] in states if pred is None else pred(doc)):
            return doc
        time.sleep(0.2)
    return doc


def test_models():
    d = start("models", args=["--api-token-file", TOKEN_FILE], token=TOKEN)
    st, h, sim = d.json("POST", "/v1/simulations", SIM_SHORT)
    sid = sim["id"]
    body = dict(TINY, simulation_id=sid, name="tiny-1", request_id="train-1")
    st, h, doc = d.json("POST", "/v1/models", body)
    check("POST /v1/models -> 202 with Location, status and job", st == 202 and doc["status"] in ("queued", "running")
          and h.get("location") == "/v1/models/" + doc["id"] and doc["job"]["id"].startswith("job_")
          and set(doc["progress"]) >= {"phase", "epoch", "epochs_total", "fraction", "epochs_per_s", "eta_s"}, (st, doc))
    mid = doc["id"]
    st2, _, doc2 = d.json("POST", "/v1/models", body)
    check("request_id retry returns the same model", st2 == 200 and doc2["id"] == mid, (st2, doc2))
    doc = wait_model(d, mid)
    check("training succeeds", doc["status"] == "succeeded" and doc["metrics"] and doc["timings"]
          and doc["progress"]["fraction"] == 1.0 and doc["error"] is None, doc)
    check("metrics per component", {"x", "theta", "v", "omega"} <= set(doc["metrics"])
          and set(doc["metrics"]["x"]) == {"mae", "rmse", "max_abs", "rel_l2"}, doc.get("metrics"))
    st, _, byname = d.json("GET", "/v1/models/tiny-1")
    check("a model by its name", st == 200 and byname["id"] == mid, st)

    st, _, p = d.json("POST", "/v1/models/%s/predict" % mid, {"t": [0, 0.5, 1.0]})
    check("predict t list", st == 200 and p["t"] == [0, 0.5, 1.0] and len(p["y"]["theta"]) == 3
          and abs(p["y"]["x"][0] - 0.05) < 1e-9, (st, p))
    st, _, p = d.json("POST", "/v1/models/tiny-1/predict", {"t_span": [0, 2], "n_points": 1000})
    check("predict t_span + n_points", st == 200 and p["n_points"] == 1000 and len(p["y"]["omega"]) == 1000, st)
    st, _, c = d.json("GET", "/v1/models/%s/compare?n_points=51" % mid)
    ok = st == 200 and c["n_points"] == 51 and set(c) >= {"t", "reference", "pinn", "abs_error", "metrics"}
    ok = ok and set(c["metrics"]) == {"x", "theta", "v", "omega"} and c["metrics"]["x"]["max_abs"] < 0.05
    check("compare with RK45", ok, (st, str(c)[:300]))
    st, _, hist = d.json("GET", "/v1/models/%s/history" % mid)
    cols = hist["columns"] if st == 200 else {}
    check("history as columns", st == 200 and hist["n"] > 5 and set(cols) >= {"epoch", "phase", "loss", "loss_data", "loss_physics"}
          and all(len(v) == hist["n"] for v in cols.values()), (st, str(hist)[:300]))

    st, h, blob = d.request("GET", "/v1/models/%s/export" % mid)
    check("export the model file", st == 200 and h["content-type"] == "application/octet-stream" and blob[:8] == b"PNDMODEL", (st, h))
    st, h, imp = d.json("POST", "/v1/models/import?name=imported-1", blob, ctype="application/octet-stream")
    check("import it", st == 201 and imp["status"] == "succeeded" and imp["name"] == "imported-1"
          and h.get("location") == "/v1/models/" + imp["id"], (st, imp))
    spec_text, norm_text = stored(d.db, "SELECT spec, normalisation FROM models WHERE id = ?", imp["id"]) or ("", "")
    check("an imported model's spec and normalisation are stored as jtext (shortest reals)",
          norm_text and shortest_reals(norm_text) and json.loads(spec_text)["source"] == "import", (spec_text, norm_text))
    st, _, p2 = d.json("POST", "/v1/models/imported-1/predict", {"t": [0, 0.5, 1.0]})
    st1, _, p1 = d.json("POST", "/v1/models/%s/predict" % mid, {"t": [0, 0.5, 1.0]})
    check("imported model predicts the same", st == 200 and p2["y"] == p1["y"], (st, p2))
    st, _, c2 = d.json("GET", "/v1/models/imported-1/compare?n_points=11")
    check("compare an imported model (reference from the file)", st == 200 and c2["metrics"]["x"]["max_abs"] < 0.05, (st, str(c2)[:200]))
    st, h, doc = d.json("POST", "/v1/models/import", blob[:100], ctype="application/octet-stream")
    check("truncated model file -> 422 body", st == 422 and "body" in problem_field(doc), (st, doc))
    st, h, doc = d.json("POST", "/v1/models/import", b"x" * 200, ctype="application/octet-stream")
    check("foreign file -> 422 body", st == 422 and "body" in problem_field(doc), (st, doc))
    st, h, doc = d.json("POST", "/v1/models/import", blob, ctype="application/json")
    check("import with a JSON content type -> 415", st == 415, st)
    st, h, doc = d.json("POST", "/v1/models/import?name=imported-1", blob, ctype="application/octet-stream")
    check("import under a taken name -> 409 name", st == 409 and "name" in problem_field(doc), (st, doc))

    # Open Inference Protocol v2
    st, _, doc = d.json("GET", "/v2", auth=False)
    check("OIP server metadata", st == 200 and doc["name"] == "pendulumd", (st, doc))
    st, _, doc = d.json("GET", "/v2/health/live", auth=False)
    check("OIP live", st == 200 and doc == {"live": True}, doc)
    st, _, doc = d.json("GET", "/v2/health/ready", auth=False)
    check("OIP ready", st == 200 and doc == {"ready": True}, doc)
    st, _, doc = d.json("GET", "/v2/models/tiny-1")
    check("OIP model metadata", st == 200 and doc["inputs"] == [{"name": "t", "datatype": "FP64", "shape": [-1, 1]}]
          and doc["outputs"] == [{"name": "state", "datatype": "FP64", "shape": [-1, 4]},
                                 {"name": "extrapolated", "datatype": "BOOL", "shape": [-1]}], doc)
    st, _, doc = d.json("GET", "/v2/models/%s/ready" % mid)
    check("OIP model ready", st == 200 and doc["ready"] is True, doc)
    inf = {"id": "req-7", "inputs": [{"name": "t", "shape": [3, 1], "datatype": "FP64", "data": [0, 0.5, 1.0]}]}
    st, _, doc = d.json("POST", "/v2/models/tiny-1/infer", inf)
    out = doc["outputs"][0] if st == 200 else {}
    check("OIP infer", st == 200 and doc["id"] == "req-7" and out.get("shape") == [3, 4] and out.get("datatype") == "FP64"
          and out["data"][0::4] == p1["y"]["x"] and out["data"][1::4] == p1["y"]["theta"], (st, doc))
    st, h, doc = d.json("POST", "/v2/models/tiny-1/infer", dict(inf, inputs=[dict(inf["inputs"][0], datatype="FP32")]))
    check("OIP error format", st == 400 and h["content-type"] == "application/json" and "error" in doc, (st, doc))
    st, _, doc = d.json("POST", "/v2/models/none/infer", inf)
    check("OIP unknown model -> 404 error", st == 404 and "error" in doc, (st, doc))
    st, _, doc = d.json("POST", "/v2/models/tiny-1/infer", inf, auth=False)
    check("OIP infer needs the token", st == 401 and "error" in doc, (st, doc))
    st, h, doc = d.json("POST", "/v2/models/tiny-1/infer", json.dumps(inf), ctype="text/plain")
    check("OIP infer wrong Content-Type -> 415 OIP error (as in openapi.json)", st == 415
          and h["content-type"] == "application/json" and "error" in doc, (st, doc))

    # list, filters, errors
    st, _, doc = d.json("GET", "/v1/models?status=succeeded&limit=1")
    check("list models with a status filter and pagination", st == 200 and len(doc["items"]) == 1 and doc["next_cursor"], doc)
    st, _, doc = d.json("GET", "/v1/models?status=bogus")
    check("list ?status=bogus -> 422 status", st == 422 and "status" in problem_field(doc), doc)
    st, _, doc = d.json("POST", "/v1/models", dict(TINY, simulation_id="sim_nope"))
    check("unknown simulation_id -> 422 simulation_id", st == 422 and "simulation_id" in problem_field(doc), doc)
    st, _, doc = d.json("POST", "/v1/models", dict(TINY, simulation=SIM_SHORT, network={"width": -3}))
    check("bad network value -> 422 naming it", st == 422 and any("width" in f for f in problem_field(doc)), doc)
    st, _, doc = d.json("POST", "/v1/models", dict(TINY, simulation=SIM_SHORT, colour=1))
    check("unknown key -> 422", st == 422 and "colour" in problem_field(doc), doc)
    st, _, doc = d.json("POST", "/v1/models", dict(TINY, simulation=SIM_SHORT, name="tiny-1"))
    check("taken name -> 409", st == 409, (st, doc))
    st, _, doc = d.json("POST", "/v1/models/%s/predict" % mid, {"t": ["a"]})
    check("predict bad t -> 422", st == 422 and any(f.startswith("t") for f in problem_field(doc)), doc)
    st, _, doc = d.json("POST", "/v1/models/%s/predict" % mid, {"t": [0], "x": 1})
    check("predict unknown key -> 422", st == 422, doc)
    st, _, doc = d.json("GET", "/v1/models/%s/compare?n_points=1" % mid)
    check("compare ?n_points=1 -> 422 n_points", st == 422 and "n_points" in problem_field(doc), doc)
    st, _, doc = d.json("POST", "/v1/models/%s/cancel" % mid)
    check("cancel a finished job -> 409", st == 409, st)

    # A bad reference fails the job with a message; the daemon carries on.
    st, _, doc = d.json("POST", "/v1/models", dict(TINY, simulation=dict(SIM_SHORT, max_steps=5)))
    bad = wait_model(d, doc["id"]) if st == 202 else {}
    check("bad reference -> failed with a message", bad.get("status") == "failed" and "reference" in (bad.get("error") or ""), bad)
    st, _, doc = d.json("POST", "/v1/models/%s/predict" % bad.get("id", "x"), {"t": [0]})
    check("predict on a failed model -> 409", st == 409, (st, doc))

    # Cancel a running job (takes effect within an epoch) and a queued one.
    long_spec = dict(TINY, simulation=SIM_SHORT, training=dict(TINY["training"], pretrain_epochs=10 ** 6))
    st, _, run = d.json("POST", "/v1/models", long_spec)
    st, _, queued = d.json("POST", "/v1/models", long_spec)
    wait_model(d, run["id"], pred=lambda doc: doc["status"] == "running")
    st, _, doc = d.json("POST", "/v1/models/%s/cancel" % queued["id"])
    check("cancel a queued job: at once", st == 202 and doc["status"] == "cancelled", (st, doc))
    st, _, doc = d.json("POST", "/v1/models/%s/cancel" % run["id"])
    check("cancel a running job: 202", st == 202 and doc["job"]["cancel_requested"] is True, (st, doc))
    doc = wait_model(d, run["id"], timeout=20)
    check("running job ends cancelled", doc["status"] == "cancelled", doc)
    st, _, doc = d.json("POST", "/v1/models/%s/predict" % run["id"], {"t": [0]})
    check("predict on a cancelled model -> 409", st == 409, st)

    # Deleting: models referencing a simulation block its delete.
    st, _, doc = d.json("DELETE", "/v1/simulations/" + sid)
    check("DELETE a referenced simulation -> 409", st == 409 and is_problem({"content-type": "application/problem+json"}, doc, 409), (st, doc))
    st, _, _ = d.json("DELETE", "/v1/simulations/%s?cascade=true" % sid)
    st2, _, _ = d.json("GET", "/v1/models/" + mid)
    check("?cascade=true deletes the simulation and its models", st == 204 and st2 == 404, (st, st2))
    st, _, _ = d.json("POST", "/v1/models/%s/predict" % mid, {"t": [0]})
    check("a deleted model is evicted from the cache", st == 404, st)
    st, _, _ = d.json("DELETE", "/v1/models/imported-1")
    st2, _, _ = d.json("POST", "/v1/models/imported-1/predict", {"t": [0]})
    check("DELETE a model", st == 204 and st2 == 404, (st, st2))
    text = d.request("GET", "/metrics", auth=False)[2].decode()
    check("metrics: jobs by state, queue depth, epochs/s",
          'pendulumd_jobs{state="cancelled"} 2' in text and "pendulumd_queue_depth 0" in text
          and "pendulumd_training_epochs_per_second" in text, text[-1500:])
    log = d.log_text()
    check("job state changes logged", "event=job_state" in log and "state=succeeded" in log and "state=cancelled" in log)
    d.stop()


def test_resume_after_kill():
    """kill -9 mid-training; the job resumes from its checkpoint (epoch > 0) and succeeds."""
    d = start("resume", args=["--checkpoint-interval", "1"])
    spec = dict(TINY, simulation={"y0": [0.1, -0.2, 0, 0], "t_span": [0, 2], "n_points": 201},
                training=dict(TINY["training"], pretrain_epochs=30000))
    st, _, doc = d.json("POST", "/v1/models", spec)
    mid = doc["id"]
    sims = {}
    for i in range(3):
        st, _, raw = d.request("POST", "/v1/simulations", dict(SIM_SHORT, y0=[0.01 * i, 0.1, 0, 0]))
        sims[json.loads(raw)["id"]] = raw
    doc = wait_model(d, mid, pred=lambda m: (m["job"]["checkpoint_epoch"] or 0) > 0 or m["status"] != "running" and m["status"] != "queued", timeout=60)
    ck = doc["job"]["checkpoint_epoch"] or 0
    check("a checkpoint exists mid-training", doc["status"] == "running" and ck > 0, doc)
    d.kill9()
    d.start()
    doc = wait_model(d, mid, timeout=120)
    log = d.log_text()
    resumed = [l for l in log.splitlines() if "state=running attempt=2" in l]
    ep = int(resumed[0].split("resume_epoch=")[1].split()[0]) if resumed else 0
    check("after kill -9 the job resumes from its checkpoint (epoch > 0)", ep >= ck > 0, (ep, ck, resumed))
    check("and succeeds", doc["status"] == "succeeded" and doc["job"]["attempts"] == 2, doc)
    same = all(d.request("GET", "/v1/simulations/" + i)[2] == b for i, b in sims.items())
    check("simulations created before the kill are intact", same)
    # SIGTERM while training: checkpoint, requeue, exit 0, resume on start.
    st, _, doc = d.json("POST", "/v1/models", spec)
    mid2 = doc["id"]
    wait_model(d, mid2, pred=lambda m: m["progress"]["epoch"] > 100, timeout=60)
    rc = d.stop()
    log = d.log_text()
    check("SIGTERM during training: checkpoint, requeue, exit 0",
          rc == 0 and "reason=shutdown" in log and "event=stopped status=0" in log, (rc, log[-600:]))
    con = sqlite3.connect(d.db)
    state, ck2 = con.execute("SELECT state, checkpoint_epoch FROM jobs WHERE model_id = ?", (mid2,)).fetchone()
    con.close()
    check("the job is queued with a checkpoint", state == "queued" and ck2 and ck2 > 0, (state, ck2))


def test_predict_while_training():
    d = start("busy")
    st, _, doc = d.json("POST", "/v1/models", dict(TINY, simulation=SIM_SHORT))
    small = wait_model(d, doc["id"])
    st, _, doc = d.json("POST", "/v1/models", dict(TINY, simulation=SIM_SHORT,
                                                   training=dict(TINY["training"], pretrain_epochs=10 ** 6)))
    trainer = doc["id"]
    wait_model(d, trainer, pred=lambda m: m["status"] == "running")
    statuses, lock = [], threading.Lock()

    def client(k):
        got = []
        for j in range(15):
            got.append(d.request("POST", "/v1/models/%s/predict" % small["id"], {"t_span": [0, 2], "n_points": 1000})[0])
            if j % 5 == 0:
                got.append(d.request("POST", "/v1/simulations", SIM_SHORT)[0])
            got.append(d.request("GET", "/v1/models/" + trainer)[0])
        with lock:
            statuses.extend(got)

    threads = [threading.Thread(target=client, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    st, _, doc = d.json("GET", "/v1/models/" + trainer)
    check("parallel predictions and simulations while a job trains: no 5xx",
          statuses and all(s < 500 for s in statuses) and doc["status"] == "running", (len(statuses), sorted(set(statuses))))
    check("no SQLITE_BUSY while training", not no_busy_problems(d.log_text()))
    d.json("POST", "/v1/models/%s/cancel" % trainer)
    d.stop()


def test_post_equals_get():
    """POST replies are rendered from the run in memory; the row holds the same
    bytes, so a GET of the same id answers the same body in every view."""
    d = start("replies")
    spec = {"y0": [0.1, 0.2, 0, 0], "t_span": [0, 3], "n_points": 301, "atol": 1e-10}
    for q in ("", "?fields=summary", "?format=csv"):
        st, h, raw = d.request("POST", "/v1/simulations" + q, spec)
        loc = h.get("location", "")
        st2, h2, raw2 = d.request("GET", loc + q)
        check("POST%s then GET%s: the same body byte for byte" % (q, q),
              st == 201 and st2 == 200 and raw == raw2 and len(raw) > 100
              and h.get("content-type") == h2.get("content-type")
              and h.get("content-disposition") == h2.get("content-disposition"), (st, st2, raw[:200], raw2[:200]))
    sid = loc.rsplit("/", 1)[-1]
    spec_text, stats_text = stored(d.db, "SELECT spec, stats FROM simulations WHERE id = ?", sid)
    check("a simulation's spec is stored as jtext (shortest reals)",
          '"y0":{"x":0.1,"theta":0.2,' in spec_text and shortest_reals(spec_text)
          and json.loads(stats_text)["nfev"] > 0, spec_text)
    st, _, doc = d.json("POST", "/v1/models", dict(TINY, simulation=spec, training=dict(TINY["training"], pretrain_epochs=10 ** 6)))
    mid = doc["id"] if st == 202 else "x"
    text = (stored(d.db, "SELECT spec FROM models WHERE id = ?", mid) or ("",))[0]
    check("a model's training spec is stored as jtext (shortest reals)",
          st == 202 and '"x":0.1,"theta":0.2,' in text and shortest_reals(text), (st, text[:300]))
    d.json("POST", "/v1/models/%s/cancel" % mid)
    d.stop()


def test_db_pool():
    """With --db-pool 1 every request that needs the database borrows the one
    connection on first use and the server takes it back when the handler
    returns, whichever way: concurrent requests of every kind, successes and
    errors alike, neither deadlock nor leak it (a leaked connection would hang
    every later request)."""
    d = start("pool", args=["--db-pool", "1", "--max-conns-per-ip", "64"])
    sim = {"y0": [0.1, 0.2, 0, 0], "t_span": [0, 1], "n_points": 11}
    st, _, doc = d.json("POST", "/v1/simulations", sim)
    sid = doc["id"] if st == 201 else "x"
    inf = {"inputs": [{"name": "t", "shape": [1, 1], "datatype": "FP64", "data": [0]}]}
    calls = [
        ("POST", "/v1/simulations", sim, {201}),
        ("POST", "/v1/simulations", dict(sim, request_id="pool-retry"), {200, 201}),
        ("POST", "/v1/simulations", dict(sim, colour=1), {422}),
        ("GET", "/v1/simulations/" + sid, None, {200}),
        ("GET", "/v1/simulations/%s?format=csv" % sid, None, {200}),
        ("GET", "/v1/simulations/%s?format=xml" % sid, None, {422}),
        ("GET", "/v1/simulations/sim_missing", None, {404}),
        ("GET", "/v1/simulations?limit=3", None, {200}),
        ("DELETE", "/v1/simulations/sim_missing", None, {404}),
        ("POST", "/v1/models", dict(TINY, simulation_id="sim_missing"), {422}),
        ("GET", "/v1/models", None, {200}),
        ("GET", "/v1/models/missing", None, {404}),
        ("GET", "/v1/models/missing/history", None, {404}),
        ("POST", "/v1/models/missing/cancel", None, {404}),
        ("DELETE", "/v1/models/missing", None, {404}),
        ("POST", "/v1/models/missing/predict", {"t": [0]}, {404}),
        ("GET", "/v1/models/missing/compare", None, {404}),
        ("GET", "/v1/models/missing/export", None, {404}),
        ("GET", "/v2/models/missing", None, {404}),
        ("GET", "/v2/models/missing/ready", None, {404}),
        ("POST", "/v2/models/missing/infer", inf, {404}),
        ("GET", "/v2/health/ready", None, {200}),
        ("GET", "/readyz", None, {200}),
        ("GET", "/metrics", None, {200}),
    ]
    wrong, lock = [], threading.Lock()

    def client(k):
        for i in range(3 * len(calls)):
            m, path, body, want = calls[(i + k) % len(calls)]
            try:
                st = d.request(m, path, body, timeout=30)[0]
            except OSError as e:  # a timeout: the connection is stuck somewhere
                st = repr(e)
            if st not in want:
                with lock:
                    wrong.append((m, path, st))
                if not isinstance(st, int):
                    return

    threads = [threading.Thread(target=client, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    check("--db-pool 1, 8 clients, every handler on success and error paths: no deadlock, expected statuses",
          not wrong, wrong[:10])
    st, _, doc = d.json("GET", "/readyz", timeout=20)
    st2, _, doc2 = d.json("POST", "/v1/simulations", sim, timeout=20)
    st3 = d.request("GET", "/v1/simulations/" + (doc2 or {}).get("id", "x"), timeout=20)[0]
    check("the one connection is back afterwards (readyz, POST, GET answer)",
          st == 200 and st2 == 201 and st3 == 200, (st, st2, st3))
    check("no SQLITE_BUSY with one connection", not no_busy_problems(d.log_text()))
    check("SIGTERM exits 0 after the storm", d.stop() == 0)


# ---- OpenAPI -----------------------------------------------------------------------

REDOCLY_VERSION = "2.77.0"


def redocly():
    """@redocly/cli from the npm registry, cached under BUILD_DIR/npm."""
    prefix = os.path.join(os.path.dirname(BIN), "npm")
    exe = os.path.join(prefix, "node_modules", ".bin", "redocly")
    if not os.path.exists(exe):
        os.makedirs(prefix, exist_ok=True)
        subprocess.run(["npm", "install", "--prefix", prefix, "--no-audit", "--no-fund", "--silent",
                        "@redocly/cli@" + REDOCLY_VERSION], capture_output=True, timeout=600)
    return exe


def server_routes():
    """(method, pattern) of every route in serve.c's table."""
    import re
    with open(os.path.join(ROOT, "server", "serve.c")) as f:
        text = f.read()
    return set(re.findall(r'\{"(GET|POST|PUT|DELETE|PATCH)", "([^"]+)", api_', text))


def test_openapi():
    path = os.path.join(ROOT, "server", "openapi.json")
    with open(path) as f:
        spec = json.load(f)
    documented = {(m.upper(), p.replace("{name}", "{id}")) for p, ops in spec["paths"].items() for m in ops if m != "parameters"}
    routes = {(m, p.replace("{name}", "{id}")) for m, p in server_routes()}
    check("openapi.json documents exactly the server's routes", documented == routes,
          ("undocumented", sorted(routes - documented), "not served", sorted(documented - routes)))
    d = start("openapi")
    st, h, raw = d.request("GET", "/openapi.json")
    with open(path, "rb") as f:
        check("GET /openapi.json serves the document", st == 200 and raw == f.read(), st)
    for m, p in sorted(documented):
        st, h, raw = d.request(m, p.replace("{id}", "x"), body=b"{}" if m == "POST" else None,
                               headers={"Content-Type": "application/octet-stream" if p.endswith("/import") else "application/json"})
        check("route answers: %s %s" % (m, p), st not in (405,) and b"no such route" not in raw, (st, raw[:200]))
    d.stop()
    exe = redocly()
    if not check("@redocly/cli installed", os.path.exists(exe), exe):
        return
    env = dict(os.environ, REDOCLY_TELEMETRY="off", REDOCLY_SUPPRESS_UPDATE_NOTICE="true", NO_UPDATE_NOTIFIER="1")
    r = subprocess.run([exe, "lint", path], capture_output=True, stdin=subprocess.DEVNULL, timeout=300, env=env)
    out = (r.stdout + r.stderr).decode("utf-8", "replace")
    check("redocly lint server/openapi.json: valid, no warnings", r.returncode == 0 and "is valid" in out
          and "You have" not in out, out[-1500:])


def test_slow_idle_clients():
    test_slow_clients(start, check)


def test_daemon_model():
    test_daemon_training(start, check, BIN, WORK)


def main():
    global WORK, TOKEN_FILE
    if not os.path.exists(BIN):
        print("no binary at " + BIN)
        print("0 passed, 1 failed")
        return 1
    WORK = tempfile.mkdtemp(prefix="pendulumd-http-")
    TOKEN_FILE = os.path.join(WORK, "token")
    with open(TOKEN_FILE, "w") as f:
        f.write(TOKEN + "\n")
    os.chmod(TOKEN_FILE, 0o600)
    try:
        for fn in SECTIONS:
            section(fn)
    finally:
        kill_all(daemons)
        if TALLY.failed == 0:
            shutil.rmtree(WORK, ignore_errors=True)
        else:
            print("logs kept in " + WORK)
    print("http: %d passed, %d failed" % (TALLY.passed, TALLY.failed))
    return 1 if TALLY.failed else 0


SECTIONS = [test_simulations, test_errors, test_auth, test_durability, test_concurrency, test_post_equals_get,
            test_db_pool, test_slow_idle_clients, test_models, test_resume_after_kill, test_predict_while_training, test_daemon_model,
            test_openapi]
SECTIONS += [lambda fn=fn: fn(start, check) for fn in fits_sections.SECTIONS]  # datasets and fits
SECTIONS += [lambda fn=fn: fn(start, check) for fn in events_sections.SECTIONS]  # events
SECTIONS += [lambda fn=fn: fn(start, check) for fn in sens_sections.SECTIONS]  # sensitivities
SECTIONS += [lambda fn=fn: fn(start, check) for fn in sweeps_sections.SECTIONS]  # sweeps
SECTIONS += [lambda fn=fn: fn(start, check) for fn in experiments_sections.SECTIONS]  # versions, tags, comparisons
SECTIONS += [lambda fn=fn: fn(start, check) for fn in jobs_sections.SECTIONS]  # the job queue
SECTIONS += [lambda fn=fn: fn(start, check) for fn in runs_sections.sections(BIN)]  # names, unstored runs, bulk deletes
SECTIONS += [lambda fn=fn: fn(start, check, BIN, WORK) for fn in predict_sections.SECTIONS]  # spans, partial, CSV, imports

if __name__ == "__main__":
    sys.exit(main())
