"""Independent reference for the solver and the physics: SciPy's solve_ivp.

Runs `pendulumd simulate` on the five standard cases (data/cases.json) and on
a damped, forced case, and compares the trajectories with SciPy's DOP853 at
tight tolerance on a right-hand side written here, independently, from the
Lagrangian in docs/MODEL.md. A sign error or a wrong term in the C physics,
or a solver that does not deliver its tolerance, fails here.

Then events, through `pendulumd simulate` with the spec's "events" (the
path of POST /v1/simulations): on a damped and a forced case, every event
time of every method at rtol = atol = 1e-12 within 1e-8 of solve_ivp DOP853
at the same tolerance, the same counts, the state at each event close to
SciPy's, and terminal stops at the N-th occurrence (status "event", the
output grid cut at the stop, exit status 0; SciPy 1.10's terminal is a
flag: the N-th occurrence is taken from its non-terminal run). SciPy
reports a zero of g at t0 (omega = 0 at rest starts); pendulumd does not,
by convention, so those are dropped from SciPy's lists before comparing.

Then the energy balance of the damped, forced case: SciPy integrates the
power dE/dt = F(t) v - c_x v^2 - c_theta omega^2 (written here again) as a
fifth state with DOP853 at 1e-12, so E(t) - E(0) - W(t) is its own solver
error; pendulumd's energy.balance_max_rel (its quadrature on the dense
output) must sit at its solver error too (<= 1e-8 at rtol 1e-10, every
method) while the plain drift, the same as SciPy's, is O(1).

usage: /usr/bin/python3 tests/ref/check_scipy.py BUILD_DIR
Prints one line per check and "N passed, N failed" last; exit 1 on failure.
"""
import json
import math
import os
import subprocess
import sys

import numpy as np
from scipy.integrate import solve_ivp

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def rhs(t, y, p):
    """Euler-Lagrange equations of the dual-spring pendulum, solved for the accelerations."""
    x, th, v, w = y
    K = p["k1"] + p["k2"]
    s, c = math.sin(th), math.cos(th)
    force = p["F0"] * math.cos(p["Omega"] * t)
    # mass matrix [[M+m, m l cos], [m l cos, m l^2]] and generalised forces
    a11, a12, a22 = p["M"] + p["m"], p["m"] * p["l"] * c, p["m"] * p["l"] ** 2
    f1 = p["m"] * p["l"] * w * w * s - K * x + force - p["c_x"] * v
    f2 = -p["m"] * p["g"] * p["l"] * s - p["c_theta"] * w
    det = a11 * a22 - a12 * a12
    xdd = (a22 * f1 - a12 * f2) / det
    thdd = (a11 * f2 - a12 * f1) / det
    return [v, w, xdd, thdd]


def energy(y, p):
    """Kinetic + spring + gravity energy (docs/MODEL.md), written out again."""
    x, th, v, w = y
    kin = 0.5 * (p["M"] + p["m"]) * v * v + p["m"] * p["l"] * v * w * math.cos(th) \
        + 0.5 * p["m"] * p["l"] ** 2 * w * w
    return kin + 0.5 * (p["k1"] + p["k2"]) * x * x - p["m"] * p["g"] * p["l"] * math.cos(th)


PARAM_ORDER = ("M", "m", "l", "k1", "k2", "g", "c_x", "c_theta", "F0", "Omega")
EVENT_METHODS = ("dopri5", "dop853", "tsit5", "vern7", "vern8", "vern9")
EVENT_TOL = 1e-12
EVENT_BOUND = 1e-8


def scipy_event(q, value, direction):
    def g(t, y, p):
        return (energy(y, p) if q == 4 else y[q]) - value
    g.direction = direction
    return g


VARIABLES = ("x", "theta", "v", "omega", "energy")


def run_events(bin_path, method, p, y0, t1, events):
    """`pendulumd simulate` with events [(q, value, direction, terminal N)]."""
    spec = {"params": p, "y0": y0, "t_span": [0.0, t1], "n_points": 201, "method": method,
            "rtol": EVENT_TOL, "atol": EVENT_TOL,
            "events": [{"name": "e%d" % i, "variable": VARIABLES[q], "value": v, "direction": d,
                        "terminal": n if n else False} for i, (q, v, d, n) in enumerate(events)]}
    out = subprocess.run([bin_path, "simulate", "-"], input=json.dumps(spec).encode(),
                         capture_output=True)
    doc = json.loads(out.stdout)
    doc["exit"] = out.returncode
    doc["times"] = [doc["events"]["e%d" % i]["t"] for i in range(len(events))]
    doc["states"] = [np.array([doc["events"]["e%d" % i]["y"][k] for k in VARIABLES[:4]])
                     for i in range(len(events))]
    return doc


def check_events(bin_path, params):
    """Event times of every method against SciPy; returns (passed, failed)."""
    damped = dict(params, c_x=0.3, c_theta=0.05)
    forced = dict(params, c_x=0.2, c_theta=0.05, F0=0.8, Omega=2.0)
    cases = [("damped", damped, [0.3, 1.0, 0.0, 0.0]),
             ("damped_forced", forced, [0.1, 0.8, 0.0, 0.5])]
    t1 = 20.0
    passed = failed = 0
    for name, p, y0 in cases:
        e0 = energy(y0, p)
        # (quantity, value, direction, terminal N)
        events = [(1, 0.0, 0, 0), (0, 0.05, 1, 0), (3, 0.0, -1, 0), (4, e0 - 0.5, -1, 0),
                  (2, 0.0, 0, 0)]
        ref = solve_ivp(rhs, (0.0, t1), y0, method="DOP853", rtol=EVENT_TOL, atol=EVENT_TOL,
                        args=(p,), events=[scipy_event(q, v, d) for q, v, d, _ in events])
        assert ref.success, ref.message
        keep = [np.array(te) > 0.0 for te in ref.t_events]
        want = [list(np.array(te)[k]) for te, k in zip(ref.t_events, keep)]
        want_y = [np.array(ye).reshape(-1, 4)[k].T for ye, k in zip(ref.y_events, keep)]
        for method in EVENT_METHODS:
            got = run_events(bin_path, method, p, y0, t1, events)
            counts = [len(a) == len(b) for a, b in zip(got["times"], want)]
            worst = max((abs(a - b) for ga, wa in zip(got["times"], want)
                         for a, b in zip(ga, wa)), default=0.0)
            worst_y = max((float(np.max(np.abs(a - b))) for a, b in zip(got["states"], want_y)
                           if a.shape == b.shape and a.size), default=0.0)
            ok = got["status"] == "success" and got["exit"] == 0 and all(counts) and \
                worst <= EVENT_BOUND and worst_y <= 1e-7
            print(f"{'ok  ' if ok else 'FAIL'} events {name}/{method}: counts "
                  f"{[len(a) for a in got['times']]} vs SciPy {[len(b) for b in want]}, "
                  f"max |dt| {worst:.2e} (bound {EVENT_BOUND:g}), max |dy| {worst_y:.2e}")
            passed, failed = (passed + 1, failed) if ok else (passed, failed + 1)
            # terminal: the 3rd zero of theta stops; the other events' lists end there
            n_stop = 3
            stop = want[0][n_stop - 1]
            term = [(q, v, d, n_stop if i == 0 else 0) for i, (q, v, d, _) in enumerate(events)]
            got = run_events(bin_path, method, p, y0, t1, term)
            cut = [[t for t in wa if t <= stop] for wa in want]
            counts = [len(a) == len(b) for a, b in zip(got["times"], cut)]
            worst = max([abs(got["t_end"] - stop)] + [abs(a - b) for ga, wa in
                                                      zip(got["times"], cut)
                                                      for a, b in zip(ga, wa)])
            grid_cut = got["t"][-1] <= got["t_end"] and \
                len(got["t"]) == sum(1 for t in np.linspace(0.0, t1, 201) if t <= got["t_end"])
            ok = got["status"] == "event" and got["stop_event"] == "e0" and got["exit"] == 0 \
                and all(counts) and worst <= EVENT_BOUND and grid_cut
            print(f"{'ok  ' if ok else 'FAIL'} terminal {name}/{method}: stop at "
                  f"{got['t_end']:.12f} vs SciPy's {n_stop}rd zero {stop:.12f}, counts "
                  f"{[len(a) for a in got['times']]}, max |dt| {worst:.2e}, "
                  f"grid cut at {got['t'][-1]:.3f} ({len(got['t'])} points), exit {got['exit']}")
            passed, failed = (passed + 1, failed) if ok else (passed, failed + 1)
    return passed, failed


def power(t, y, p):
    """dE/dt: the forcing's power minus the two dampers' (docs/MODEL.md)."""
    return p["F0"] * math.cos(p["Omega"] * t) * y[2] - p["c_x"] * y[2] ** 2 \
        - p["c_theta"] * y[3] ** 2


def check_balance(bin_path, p, y0, t_span):
    n = 401
    t_eval = np.linspace(t_span[0], t_span[1], n)
    aug = solve_ivp(lambda t, z: rhs(t, z[:4], p) + [power(t, z[:4], p)], t_span,
                    list(y0) + [0.0], method="DOP853", t_eval=t_eval, rtol=1e-12, atol=1e-12)
    assert aug.success, aug.message
    e0 = energy(y0, p)
    es = np.array([energy(aug.y[:4, k], p) for k in range(n)])
    s_drift = float(np.max(np.abs(es - e0))) / abs(e0)
    s_resid = float(np.max(np.abs(es - e0 - aug.y[4]))) / abs(e0)
    passed = failed = 0
    for method in ("dopri5", "dop853", "tsit5", "vern7", "vern8", "vern9"):
        spec = {"params": p, "y0": y0, "t_span": t_span, "n_points": n, "method": method,
                "rtol": 1e-10, "atol": 1e-12}
        en = simulate(bin_path, spec)["energy"]
        ok = (en.get("check") == "balance" and en["balance_max_rel"] <= 1e-8
              and s_resid <= 1e-9 and s_drift > 0.1
              and abs(en["max_rel_drift"] - s_drift) <= 1e-6 * s_drift)
        print(f"{'ok  ' if ok else 'FAIL'} balance damped_forced/{method}@1e-10: residual "
              f"{en.get('balance_max_rel', float('nan')):.2e} (SciPy's own {s_resid:.1e}), "
              f"drift {en['max_rel_drift']:.4f} vs SciPy {s_drift:.4f}, check "
              f"{en.get('check')}")
        passed, failed = (passed + 1, failed) if ok else (passed, failed + 1)
    doc = simulate(bin_path, {"y0": y0, "t_span": t_span, "n_points": 11})
    ok = doc["energy"].get("check") == "conservation" and "balance_max_rel" not in doc["energy"]
    print(f"{'ok  ' if ok else 'FAIL'} balance: a conservative run reports "
          f"\"{doc['energy'].get('check')}\" and no residual")
    return (passed + 1, failed) if ok else (passed, failed + 1)


def simulate(bin_path, spec):
    out = subprocess.run([bin_path, "simulate", "-"], input=json.dumps(spec).encode(),
                         capture_output=True, check=True)
    return json.loads(out.stdout)


def main():
    bin_path = os.path.join(sys.argv[1], "pendulumd")
    cases = json.load(open(os.path.join(ROOT, "data", "cases.json")))
    params = dict(cases["params"])
    runs = [(c["name"], params, c["y0"]) for c in cases["cases"]]
    forced = dict(params, c_x=0.2, c_theta=0.05, F0=0.8, Omega=2.0)
    runs.append(("damped_forced", forced, [0.1, 0.8, 0.0, 0.5]))
    t_span = [0.0, 20.0]
    n = 401
    t_eval = np.linspace(t_span[0], t_span[1], n)
    passed = failed = 0
    for name, p, y0 in runs:
        ref = solve_ivp(rhs, t_span, y0, method="DOP853", t_eval=t_eval, rtol=1e-13,
                        atol=1e-14, args=(p,))
        assert ref.success, ref.message
        # Global error grows with the number of steps and the sensitivity of the
        # orbit; a solver that delivers its tolerance stays within a few thousand
        # times rtol of the state's scale over this span (measured here: 2x to 250x).
        scale = max(1.0, float(np.max(np.abs(ref.y))))
        for method, rtol in (("dop853", 1e-12), ("dopri5", 1e-10), ("rkf45", 1e-10),
                             ("tsit5", 1e-10), ("vern7", 1e-12), ("vern8", 1e-12),
                             ("vern9", 1e-12)):
            bound = 3000 * rtol * scale
            spec = {"params": p, "y0": y0, "t_span": t_span, "n_points": n,
                    "method": method, "rtol": rtol, "atol": rtol * 1e-2}
            doc = simulate(bin_path, spec)
            ours = np.array([doc["y"][k] for k in ("x", "theta", "v", "omega")])
            err = float(np.max(np.abs(ours - ref.y)))
            ok = doc["status"] == "success" and np.allclose(doc["t"], t_eval, rtol=0,
                                                            atol=1e-12) and err <= bound
            label = f"{name}/{method}@{rtol:g}"
            print(f"{'ok  ' if ok else 'FAIL'} {label}: max abs error vs SciPy DOP853 "
                  f"{err:.2e} (bound {bound:.0e})")
            passed, failed = (passed + 1, failed) if ok else (passed, failed + 1)
    p, f = check_events(bin_path, params)
    passed, failed = passed + p, failed + f
    p, f = check_balance(bin_path, forced, [0.1, 0.8, 0.0, 0.5], t_span)
    passed, failed = passed + p, failed + f
    print(f"scipy: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
