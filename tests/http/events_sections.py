"""events_sections.py: the daemon suite's sections for simulation events
(POST /v1/simulations with "events", GET .../events as JSON and CSV), run by
suite.py with its start() and check().

The event times are checked against SciPy's solve_ivp (DOP853 at 1e-12 on
a right-hand side written in tests/ref/check_scipy.py, independently of the
C physics); the stored run must give the same events after a restart.
"""
import csv
import io
import json
import os
import sys

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "ref"))
from check_scipy import energy, rhs  # noqa: E402

PARAMS = {"M": 1.0, "m": 0.5, "l": 1.0, "k1": 2.0, "k2": 3.0, "g": 9.81, "c_x": 0.2, "c_theta": 0.05,
          "F0": 0.8, "Omega": 2.0}
Y0 = [0.1, 0.8, 0.0, 0.5]
EVENTS = [{"name": "theta_up", "variable": "theta", "value": 0, "direction": 1, "terminal": False},
          {"name": "x_any", "variable": "x", "value": 0.05},
          {"name": "omega_turn", "variable": "omega", "direction": -1},
          {"name": "low_energy", "variable": "energy", "value": -3.5, "direction": -1}]


def fields(doc):
    return [e.get("field") for e in (doc or {}).get("errors", [])]


def scipy_times(t1, events):
    def make(e):
        q = ("x", "theta", "v", "omega", "energy").index(e["variable"])
        value = e.get("value", 0.0)

        def g(t, y, p):
            return (energy(y, p) if q == 4 else y[q]) - value
        g.direction = e.get("direction", 0)
        return g
    ref = solve_ivp(rhs, (0.0, t1), Y0, method="DOP853", rtol=1e-12, atol=1e-12, args=(PARAMS,),
                    events=[make(e) for e in events])
    return [[t for t in te if t > 0.0] for te in ref.t_events]  # no event at t0 (the convention)


def test_events(start, check):
    d = start("events")
    spec = {"params": PARAMS, "y0": Y0, "t_span": [0, 20], "n_points": 401, "method": "dop853",
            "rtol": 1e-12, "atol": 1e-12, "events": EVENTS}
    st, h, raw = d.request("POST", "/v1/simulations", spec)
    doc = json.loads(raw) if st == 201 else {}
    want = scipy_times(20.0, EVENTS)
    got = [doc.get("events", {}).get(e["name"], {}).get("t", []) for e in EVENTS]
    worst = max((abs(a - b) for ga, wa in zip(got, want) for a, b in zip(ga, wa)), default=1.0)
    check("POST with events -> 201, every event time within 1e-8 of solve_ivp DOP853, counts equal",
          st == 201 and doc["status"] == "success" and [len(a) for a in got] == [len(b) for b in want]
          and worst <= 1e-8 and all(len(a) for a in got), (st, [len(a) for a in got], [len(b) for b in want], worst))
    ys = doc.get("events", {}).get("theta_up", {}).get("y", {})
    check("the state at each event: theta = 0 at theta_up, keys x theta v omega",
          sorted(ys) == ["omega", "theta", "v", "x"] and max(abs(v) for v in ys["theta"]) < 1e-12, ys)
    check("the spec echoes the events with their defaults",
          doc.get("spec", {}).get("events", [{}])[1] == {"name": "x_any", "variable": "x", "value": 0.05,
                                                          "direction": 0, "terminal": False}, doc.get("spec"))
    sid = doc.get("id", "x")
    st2, _, raw2 = d.request("GET", "/v1/simulations/" + sid)
    check("GET returns the POST's document byte for byte, events included", st2 == 200 and raw2 == raw,
          (st2, len(raw), len(raw2)))
    st, h, evdoc = d.json("GET", "/v1/simulations/%s/events" % sid)
    check("GET .../events: the same events as the document", st == 200 and evdoc["events"] == doc["events"]
          and evdoc["simulation_id"] == sid and evdoc["status"] == "success", (st, evdoc))
    st, h, raw = d.request("GET", "/v1/simulations/%s/events?format=csv" % sid)
    rows = list(csv.reader(io.StringIO(raw.decode())))
    times = [float(r[1]) for r in rows[1:]]
    check("GET .../events?format=csv: event,t,x,theta,v,omega, one row per occurrence, in time order",
          st == 200 and h["content-type"].startswith("text/csv") and rows[0] == ["event", "t", "x", "theta", "v", "omega"]
          and len(rows) - 1 == sum(len(a) for a in got) and times == sorted(times)
          and [float(r[1]) for r in rows[1:] if r[0] == "theta_up"] == got[0], rows[:3])
    st, h, raw = d.request("GET", "/v1/simulations/%s/events" % sid, headers={"Accept": "text/csv"})
    check("Accept: text/csv on .../events", st == 200 and raw.decode().startswith("event,t,"), st)
    st, _, summ = d.json("GET", "/v1/simulations/%s?fields=summary" % sid)
    check("a summary leaves the events out", st == 200 and "events" not in summ, summ)

    # a terminal stop at the 3rd theta_up
    term = [dict(EVENTS[0], terminal=3)] + EVENTS[1:]
    spec_t = dict(spec, events=term)
    st, _, raw_t = d.request("POST", "/v1/simulations", spec_t)
    tdoc = json.loads(raw_t) if st == 201 else {}
    stop = want[0][2]
    cut = [[t for t in wa if t <= stop] for wa in want]
    gt = [tdoc.get("events", {}).get(e["name"], {}).get("t", []) for e in term]
    n_grid = sum(1 for t in np.linspace(0, 20, 401) if t <= stop)
    check("terminal N = 3: status event, stop_event, t_end at SciPy's 3rd zero, the grid cut there",
          st == 201 and tdoc["status"] == "event" and tdoc["stop_event"] == "theta_up"
          and abs(tdoc["t_end"] - stop) <= 1e-8 and tdoc["n_points"] == n_grid == len(tdoc["t"])
          and tdoc["t"][-1] <= tdoc["t_end"] and [len(a) for a in gt] == [len(b) for b in cut],
          (st, tdoc.get("status"), tdoc.get("t_end"), stop, tdoc.get("n_points"), n_grid))
    tid = tdoc.get("id", "x")
    st, _, tev = d.json("GET", "/v1/simulations/%s/events" % tid)
    check("GET .../events of the stopped run: t_end and stop_event", st == 200 and tev.get("stop_event") == "theta_up"
          and tev.get("t_end") == tdoc.get("t_end"), tev)
    spec1 = dict(spec, events=[dict(EVENTS[2], terminal=True)])
    st, _, one = d.json("POST", "/v1/simulations", spec1)
    check("terminal true stops at the first occurrence", st == 201 and one["status"] == "event"
          and len(one["events"]["omega_turn"]["t"]) == 1 and abs(one["t_end"] - want[2][0]) <= 1e-8,
          (st, one.get("t_end"), want[2][:1]))

    # the t0 convention: omega = 0 at rest is no event at t0
    st, _, rest = d.json("POST", "/v1/simulations", {"y0": [0.1, 0.5, 0, 0], "t_span": [0, 3], "n_points": 11,
                                                     "events": [{"name": "w0", "variable": "omega"}]})
    w0 = rest.get("events", {}).get("w0", {}).get("t", [])
    check("an event exactly at t0 is not reported", st == 201 and w0 and w0[0] > 0.1, (st, w0))

    # validation names the field
    bad = dict(spec, events=EVENTS[:2] + [{"name": "z", "variable": "speed"}])
    st, h, prob = d.json("POST", "/v1/simulations", bad)
    check("422 naming events[2].variable", st == 422 and "events[2].variable" in fields(prob), (st, prob))
    bad = dict(spec, events=[EVENTS[0], dict(EVENTS[1], name="theta_up")])
    st, h, prob = d.json("POST", "/v1/simulations", bad)
    check("422 naming events[1].name for a repeated name", st == 422 and "events[1].name" in fields(prob), (st, prob))
    bad = dict(spec, events=[dict(EVENTS[0], name="e%d" % i) for i in range(17)])
    st, h, prob = d.json("POST", "/v1/simulations", bad)
    check("422 naming events beyond 16 events", st == 422 and "events" in fields(prob), (st, prob))

    # the stored events survive a restart
    d.stop()
    d.start()
    st, _, raw3 = d.request("GET", "/v1/simulations/" + sid)
    check("after a restart GET gives the same document, events included", st == 200 and raw3 == raw2, st)
    d.stop()


SECTIONS = [test_events]
