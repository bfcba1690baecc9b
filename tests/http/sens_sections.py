"""sens_sections.py: the daemon suite's section for a simulation's
sensitivities (spec "sensitivities"), run by suite.py with its start() and
check().

The numbers come from the daemon over HTTP and are checked against central
finite differences of SciPy's solve_ivp DOP853 at rtol = atol = 1e-12 on
the independent physics of tests/ref/check_scipy.py; the stored simulation
keeps them (GET equals POST byte for byte, JSON and CSV, also after a
restart); a summary leaves them out; each bad list is a 422 naming its field.
"""
import csv
import io
import json
import os
import sys

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "ref"))
from check_scipy import rhs  # noqa: E402  (the independent physics)

STATES = ("x", "theta", "v", "omega")
PARAMS = {"M": 1.3, "m": 0.4, "l": 1.0, "k1": 3.0, "k2": 5.1, "g": 9.81, "c_x": 0.1, "c_theta": 0.04,
          "F0": 0.0, "Omega": 1.0}
Y0 = {"x": 0.1, "theta": 0.55, "v": 0.0, "omega": 0.0}
SPEC = {"params": PARAMS, "y0": Y0, "t_span": [0, 5], "n_points": 51, "method": "dop853", "rtol": 1e-10,
        "atol": 1e-12, "sensitivities": ["k1", "y0.theta", "c_theta"]}


def fields(doc):
    return [e.get("field") for e in (doc or {}).get("errors", [])]


def scipy_fd(q, t_eval, rel=1e-4):
    """d y / d q by central differences of solve_ivp DOP853 at 1e-12."""
    def run(p, y0):
        sol = solve_ivp(rhs, (0.0, 5.0), y0, method="DOP853", t_eval=t_eval, rtol=1e-12, atol=1e-12, args=(p,))
        assert sol.success, sol.message
        return sol.y
    y0 = [Y0[s] for s in STATES]
    if q.startswith("y0."):
        c = STATES.index(q[3:])
        h = rel * max(1.0, abs(y0[c]))
        up, dn = list(y0), list(y0)
        up[c] += h
        dn[c] -= h
        return (run(PARAMS, up) - run(PARAMS, dn)) / (2 * h)
    h = rel * max(1.0, abs(PARAMS[q]))
    return (run(dict(PARAMS, **{q: PARAMS[q] + h}), y0) - run(dict(PARAMS, **{q: PARAMS[q] - h}), y0)) / (2 * h)


def test_sensitivities(start, check):
    d = start("sensitivities", args=["--max-points", "500"])
    st, h, raw = d.request("POST", "/v1/simulations", SPEC)
    doc = json.loads(raw) if st == 201 else {}
    sens = doc.get("sensitivities", {})
    check("POST with sensitivities -> 201, one entry per name in order, four columns of n_points",
          st == 201 and list(sens) == SPEC["sensitivities"]
          and all(len(sens[q][s]) == 51 for q in sens for s in STATES)
          and doc["sensitivity_stats"]["status"] == "success" and doc["spec"]["sensitivities"] == SPEC["sensitivities"],
          (st, raw[:300]))
    t_eval = np.array(doc.get("t", []))
    worst = 0.0
    for q in SPEC["sensitivities"]:
        if not sens:
            break
        ref = scipy_fd(q, t_eval)
        ours = np.array([sens[q][s] for s in STATES])
        worst = max(worst, float(np.max(np.abs(ours - ref)) / np.max(np.abs(ref))))
    check("the daemon's dy/dk1, dy/dy0.theta, dy/dc_theta within 1e-6 of SciPy's finite differences (%.1e)" % worst,
          bool(sens) and worst <= 1e-6, worst)
    sid = doc.get("id", "?")
    st2, _, raw2 = d.request("GET", "/v1/simulations/" + sid)
    check("GET equals POST byte for byte, sensitivities included", st2 == 200 and raw2 == raw, (st2, raw2[:200]))
    st, h, text = d.request("GET", "/v1/simulations/%s?format=csv" % sid)
    rows = list(csv.reader(io.StringIO(text.decode())))
    want = ["t", "x", "theta", "v", "omega", "energy"] + ["d%s/d%s" % (s, q) for q in SPEC["sensitivities"] for s in STATES]
    same = st == 200 and rows[0] == want and len(rows) == 52 and all(
        float(rows[1 + k][want.index("dtheta/dy0.theta")]) == sens["y0.theta"]["theta"][k] for k in range(51))
    check("GET ?format=csv: columns dx/dk1 ... domega/dc_theta with the JSON's numbers", same, rows[:1])
    st, _, summ = d.json("GET", "/v1/simulations/%s?fields=summary" % sid)
    check("a summary leaves the sensitivities out (the spec still names them)",
          st == 200 and "sensitivities" not in summ and summ["spec"]["sensitivities"] == SPEC["sensitivities"], summ)
    d.stop()
    d.start()
    st3, _, raw3 = d.request("GET", "/v1/simulations/" + sid)
    check("after a restart the stored sensitivities read back the same", st3 == 200 and raw3 == raw, st3)
    bad = [({"sensitivities": ["k1", "speed"]}, "sensitivities[1]"),
           ({"sensitivities": ["k1", "l", "k1"]}, "sensitivities[2]"),
           ({"sensitivities": "k1"}, "sensitivities"),
           ({"sensitivities": ["k1"], "n_points": 251}, "sensitivities")]  # 251 x 2 > --max-points 500
    for extra, field in bad:
        st, h, doc = d.json("POST", "/v1/simulations", dict(SPEC, **extra))
        check("422 naming %s for %s" % (field, json.dumps(extra)),
              st == 422 and h.get("content-type", "").startswith("application/problem+json") and field in fields(doc),
              (st, doc))
    st, _, doc = d.json("POST", "/v1/simulations", dict(SPEC, sensitivities=["k1"], n_points=250))
    check("250 times x (1 + 1) = --max-points 500 is accepted", st == 201, (st, doc))
    stop = [{"name": "down", "variable": "theta", "value": 0, "direction": -1, "terminal": True}]
    st, _, doc = d.json("POST", "/v1/simulations", dict(SPEC, events=stop))
    n = doc.get("n_points", 0) if st == 201 else 0
    check("a terminal event cuts the sensitivities with the grid (same values to 1e-7: only the last step differs)",
          st == 201 and doc["status"] == "event" and 0 < n < 51
          and all(len(doc["sensitivities"][q][s]) == n for q in SPEC["sensitivities"] for s in STATES)
          and np.allclose(doc["sensitivities"]["k1"]["x"], sens["k1"]["x"][:n], rtol=1e-7, atol=1e-9),
          (st, n, doc.get("sensitivities", {}).get("k1", {}).get("x"), sens["k1"]["x"][:n]))


SECTIONS = [test_sensitivities]
