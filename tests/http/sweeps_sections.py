"""sweeps_sections.py: the daemon suite's sections for parameter sweeps
(/v1/sweeps), run by suite.py with its start() and check().

The columns are checked against the runs themselves (GET .../runs/{i}, and
POST /v1/simulations of the same spec) and, for a few runs, against SciPy's
solve_ivp DOP853 on the independent right-hand side of tests/ref.
"""
import csv
import io
import json
import os
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "ref"))
from check_scipy import rhs  # noqa: E402

STD = {"M": 1.0, "m": 0.5, "l": 1.0, "k1": 5.0, "k2": 5.0, "g": 9.81, "c_x": 0.0, "c_theta": 0.0, "F0": 0.0,
       "Omega": 0.0}
BASE = {"y0": {"x": 0.0, "theta": 0.5, "v": 0.0, "omega": 0.0}, "t_span": [0, 5], "n_points": 51,
        "params": {"c_theta": 0.05}, "events": [{"name": "up", "variable": "theta", "direction": 1}]}


def fields(doc):
    return [e.get("field") for e in (doc or {}).get("errors", [])]


def wait_sweep(d, sid, timeout=120):
    deadline = time.time() + timeout
    doc = None
    while time.time() < deadline:
        st, _, doc = d.json("GET", "/v1/sweeps/" + sid)
        if st == 200 and doc["status"] not in ("queued", "running"):
            return doc
        time.sleep(0.1)
    return doc


def test_sweeps(start, check):
    d = start("sweeps")
    body = {"base": BASE, "vary": {"y0.theta": {"linspace": [0.2, 1.0, 3]}, "params.k1": [2.0, 4.0]}}
    st, h, raw = d.request("POST", "/v1/sweeps", body)
    doc = json.loads(raw) if raw else {}
    sid = doc.get("id", "x")
    cols = doc.get("columns", {})
    names = ["y0.theta", "params.k1", "status", "t_end", "final.x", "final.theta", "final.v", "final.omega",
             "energy_max_rel_drift", "energy_balance_max_rel", "max_abs.x", "max_abs.theta", "max_abs.v", "max_abs.omega",
             "events.up.count", "events.up.first_t"]
    check("POST /v1/sweeps (6 runs) -> 201, Location, grid axes and shape, every column",
          st == 201 and h.get("location") == "/v1/sweeps/" + sid and sid.startswith("swp_") and doc["n_runs"] == 6
          and doc["mode"] == "grid" and doc["grid"] == {"axes": ["y0.theta", "params.k1"], "shape": [3, 2]}
          and list(cols) == names and all(len(cols[k]) == 6 for k in names) and doc["status"] == "succeeded",
          (st, h.get("location"), list(cols)))
    th3 = [0.2, 0.2 + 0.8 * 0.5, 1.0]  # linspace: a + (b - a) k / (n - 1), the end exact
    check("grid order: the first axis varies slowest", cols.get("y0.theta") == [v for v in th3 for _ in (0, 1)]
          and cols.get("params.k1") == [2.0, 4.0] * 3, cols.get("y0.theta"))
    st, _, raw2 = d.request("GET", "/v1/sweeps/" + sid)
    check("GET returns the POST's document byte for byte", st == 200 and raw2 == raw, st)

    # each run's figures are the run's own
    same = True
    for i in (0, 3, 5):
        st, _, run = d.json("GET", "/v1/sweeps/%s/runs/%d" % (sid, i))
        spec = dict(BASE, params=dict(BASE["params"], k1=cols["params.k1"][i]),
                    y0=dict(BASE["y0"], theta=cols["y0.theta"][i]))
        st2, _, sim = d.json("POST", "/v1/simulations", spec)
        same = same and st == 200 and st2 == 201 and run["sweep_id"] == sid and run["run"] == i \
            and run["values"] == {"y0.theta": cols["y0.theta"][i], "params.k1": cols["params.k1"][i]} \
            and all(run["y"][k][-1] == cols["final." + k][i] == sim["y"][k][-1] for k in ("x", "theta", "v", "omega")) \
            and len(run["events"]["up"]["t"]) == cols["events.up.count"][i] \
            and run["events"]["up"]["t"][0] == cols["events.up.first_t"][i] \
            and max(abs(v) for v in run["y"]["x"]) == cols["max_abs.x"][i]
    check("GET .../runs/{i} is run i: its final state, events and max |x| are the columns' (and POST "
          "/v1/simulations of the same spec agrees)", same)
    st, _, _ = d.json("GET", "/v1/sweeps/%s/runs/6" % sid)
    check("GET .../runs/6 of 6 runs -> 404", st == 404, st)

    # against SciPy: a few runs' final state
    worst = 0.0
    for i in (0, 5):
        p = dict(STD, c_theta=0.05, k1=cols["params.k1"][i])
        r = solve_ivp(rhs, (0, 5), [0.0, cols["y0.theta"][i], 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-12,
                      args=(p,))
        worst = max(worst, float(np.max(np.abs(r.y[:, -1] - [cols["final." + k][i] for k in ("x", "theta", "v", "omega")]))))
    check("final states within 1e-6 of solve_ivp DOP853 at 1e-12", worst <= 1e-6, worst)

    st, h, raw = d.request("GET", "/v1/sweeps/%s?format=csv" % sid)
    rows = list(csv.reader(io.StringIO(raw.decode())))
    check("GET ?format=csv: a header of the columns, one row per run",
          st == 200 and h["content-type"].startswith("text/csv") and rows[0] == names and len(rows) == 7
          and float(rows[4][names.index("final.x")]) == cols["final.x"][3] and rows[1][2] == "success", rows[:2])
    st, h, raw = d.request("GET", "/v1/sweeps/" + sid, headers={"Accept": "text/csv"})
    check("Accept: text/csv", st == 200 and raw.decode().startswith("y0.theta,params.k1,"), st)

    # zip, logspace, random
    st, _, z = d.json("POST", "/v1/sweeps", {"base": BASE, "mode": "zip",
                                             "vary": {"y0.theta": [0.1, 0.2, 0.3], "params.k1": {"logspace": [0, 1, 3]}}})
    check("zip: the lists side by side; logspace is 10^a .. 10^b", st == 201 and z["n_runs"] == 3 and "grid" not in z
          and z["columns"]["params.k1"][0] == 1.0 and z["columns"]["params.k1"][2] == 10.0
          and abs(z["columns"]["params.k1"][1] - 10 ** 0.5) < 1e-12, (st, z.get("columns", {}).get("params.k1")))
    rnd = {"base": BASE, "mode": "random", "n": 20, "seed": 5,
           "vary": {"y0.theta": {"uniform": [0.1, 0.3]}, "params.k1": {"uniform": [1, 2]}}}
    st, _, r1 = d.json("POST", "/v1/sweeps", rnd)
    st2, _, r2 = d.json("POST", "/v1/sweeps", rnd)
    st3, _, r3 = d.json("POST", "/v1/sweeps", dict(rnd, seed=6))
    th = r1.get("columns", {}).get("y0.theta", [])
    check("random: n runs in the box, the same seed the same runs, another seed others",
          st == st2 == st3 == 201 and len(th) == 20 and all(0.1 <= v <= 0.3 for v in th)
          and all(1 <= v <= 2 for v in r1["columns"]["params.k1"]) and r1["columns"] == r2["columns"]
          and r3["columns"]["y0.theta"] != th and len(set(th)) == 20, (st, th[:3]))

    # validation names the field
    for name, bad, field in [
        ("zip lists of other lengths", {"base": BASE, "mode": "zip", "vary": {"y0.theta": [1, 2], "params.k1": [1]}}, "vary.params.k1"),
        ("an unknown field to vary", {"base": BASE, "vary": {"y0.speed": [1]}}, "vary.y0.speed"),
        ("an invalid parameter value", {"base": BASE, "vary": {"params.M": [1, -1]}}, "vary.params.M"),
        ("uniform outside random mode", {"base": BASE, "vary": {"params.M": {"uniform": [1, 2]}}}, "vary.params.M"),
        ("random without n", {"base": BASE, "mode": "random", "vary": {"params.M": {"uniform": [1, 2]}}}, "n"),
        ("a bad base", {"base": dict(BASE, t_span=[1, 0]), "vary": {"params.M": [1]}}, "base.t_span"),
        ("a bad event in the base", {"base": dict(BASE, events=[{"name": "a", "variable": "q"}]), "vary": {"params.M": [1]}},
         "base.events[0].variable"),
    ]:
        st, _, prob = d.json("POST", "/v1/sweeps", bad)
        check("422 naming %s: %s" % (field, name), st == 422 and field in fields(prob), (st, prob))

    st, _, page = d.json("GET", "/v1/sweeps?limit=2")
    st2, _, page2 = d.json("GET", "/v1/sweeps?limit=2&cursor=" + str(page.get("next_cursor")))
    check("list: newest first, paginated, no columns", st == 200 and len(page["items"]) == 2 and page["next_cursor"]
          and "columns" not in page["items"][0] and st2 == 200 and page2["items"][0]["id"] != page["items"][0]["id"],
          (st, page.get("next_cursor")))
    st, _, _ = d.json("DELETE", "/v1/sweeps/" + sid)
    st2, _, _ = d.json("GET", "/v1/sweeps/" + sid)
    check("DELETE -> 204, then 404", st == 204 and st2 == 404, (st, st2))
    d.stop()


def test_sweep_limits_and_jobs(start, check):
    d = start("sweepjobs", args=["--max-sweep-runs", "100", "--max-sweep-work", "2000000", "--sweep-sync-runs", "10"])
    big = {"base": BASE, "vary": {"y0.theta": {"linspace": [0.1, 1, 11]}, "params.k1": {"linspace": [1, 5, 10]}}}
    st, _, prob = d.json("POST", "/v1/sweeps", big)
    check("422 beyond --max-sweep-runs, naming vary and the limit", st == 422 and "vary" in fields(prob)
          and "--max-sweep-runs" in prob["errors"][0]["message"], (st, prob))
    heavy = {"base": dict(BASE, max_steps=100000), "vary": {"y0.theta": {"linspace": [0.1, 1, 40]}}}
    st, _, prob = d.json("POST", "/v1/sweeps", heavy)
    check("422 beyond --max-sweep-work, naming base.max_steps", st == 422 and "base.max_steps" in fields(prob)
          and "--max-sweep-work" in prob["errors"][0]["message"], (st, prob))
    job = {"base": BASE, "vary": {"y0.theta": {"linspace": [0.1, 1, 8]}, "params.k1": {"linspace": [1, 5, 5]}}}
    st, h, doc = d.json("POST", "/v1/sweeps", job)
    sid = (doc or {}).get("id", "x")
    check("more runs than --sweep-sync-runs -> 202, a queued job, Location", st == 202 and doc["status"] in ("queued", "running", "succeeded")
          and h.get("location") == "/v1/sweeps/" + sid, (st, doc))
    done = wait_sweep(d, sid)
    check("the job succeeds with its columns and full progress", done and done["status"] == "succeeded"
          and done["progress"]["runs_done"] == 40 and done["progress"]["fraction"] == 1.0
          and len(done["columns"]["final.x"]) == 40 and done["job"]["attempts"] == 1, done and done.get("status"))
    st, _, per = d.json("GET", "/v1/sweeps/%s/runs/39" % sid)
    check("a job's run i reads back as its columns", st == 200 and per["y"]["theta"][-1] == done["columns"]["final.theta"][39], st)
    st, _, small = d.json("POST", "/v1/sweeps", {"base": BASE, "vary": {"params.k1": [1, 2]}})
    check("the per-run max_steps is lowered to fit the work limit: 2e6 / 2 runs - 51 points",
          st == 201 and small["spec"]["base"]["max_steps"] == 2000000 // 2 - 51, (st, small.get("spec", {}).get("base")))
    st, _, q = d.json("POST", "/v1/sweeps", dict(job, **{"async": True, "vary": {"params.k1": [1, 2]}}))
    check("async: true makes even a small sweep a job", st == 202, st)
    wait_sweep(d, q.get("id", "x"))
    st, _, c = d.json("POST", "/v1/sweeps/%s/cancel" % q.get("id", "x"))
    check("cancel once it ended -> 409", st == 409, st)
    d.stop()


SECTIONS = [test_sweeps, test_sweep_limits_and_jobs]
