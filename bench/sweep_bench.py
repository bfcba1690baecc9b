"""The sweep section of `make bench` (bench/sweep.sh): a 30 x 30 grid over
y0.theta and params.k1 (10 s spans) in one POST /v1/sweeps through a real
daemon, against a Python loop of SciPy's solve_ivp RK45 over the same 900
runs at the same tolerances, measured one after the other in this process
(never sharing the CPU). Then every run's final state is checked against
solve_ivp DOP853 at rtol = atol = 1e-12 (|diff| <= 1e-6).

usage: /usr/bin/python3 bench/sweep_bench.py BUILD_DIR
Prints the medians, the ratio, the worst error and PASS/MISSED against the
targets (>= 100x, <= 1e-6); exit 1 only when something fails to run.
"""
import json
import os
import statistics
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "http"))
sys.path.insert(0, os.path.join(ROOT, "tests", "ref"))
from pdclient import Daemon  # noqa: E402
from check_scipy import rhs  # noqa: E402

N = 30
THETA = [float(v) for v in np.linspace(0.1, 1.5, N)]
K1 = [float(v) for v in np.linspace(1.0, 10.0, N)]
BASE = {"y0": {"x": 0.0, "theta": 0.0, "v": 0.0, "omega": 0.0}, "t_span": [0, 10], "n_points": 101,
        "method": "dopri5", "rtol": 1e-9, "atol": 1e-12}
PARAMS = {"M": 1.0, "m": 0.5, "l": 1.0, "k1": 5.0, "k2": 5.0, "g": 9.81, "c_x": 0.0, "c_theta": 0.0,
          "F0": 0.0, "Omega": 0.0}
REPEATS = 5


def runs():
    """(theta0, k1) of run i, the grid's order (first axis slowest)."""
    return [(th, k) for th in THETA for k in K1]


def daemon_sweep(d):
    body = {"base": BASE, "vary": {"y0.theta": THETA, "params.k1": K1}, "mode": "grid"}
    t0 = time.perf_counter()
    st, _, doc = d.json("POST", "/v1/sweeps", body)
    dt = time.perf_counter() - t0
    if st != 201:
        raise SystemExit("POST /v1/sweeps answered %s: %s" % (st, doc))
    return dt, doc


def scipy_loop(method, rtol, atol, t_eval):
    finals = []
    t0 = time.perf_counter()
    for th, k in runs():
        p = dict(PARAMS, k1=k)
        r = solve_ivp(rhs, (0.0, 10.0), [0.0, th, 0.0, 0.0], method=method, rtol=rtol, atol=atol,
                      t_eval=t_eval, args=(p,))
        finals.append(r.y[:, -1])
    return time.perf_counter() - t0, np.array(finals)


def main():
    build = sys.argv[1]
    work = tempfile.mkdtemp(prefix="pendulumd-sweep-bench-")
    d = Daemon(os.path.join(build, "pendulumd"), work, name="sweep").start()
    try:
        times, doc = [], None
        for _ in range(REPEATS):
            dt, doc = daemon_sweep(d)
            times.append(dt)
    finally:
        d.stop()
    cols = doc["columns"]
    ours = np.array([cols["final." + k] for k in ("x", "theta", "v", "omega")]).T
    order_ok = cols["y0.theta"] == [th for th, _ in runs()] and cols["params.k1"] == [k for _, k in runs()]
    t_eval = np.linspace(0.0, 10.0, BASE["n_points"])
    print("running the solve_ivp RK45 loop over the %d runs (rtol %g, atol %g, %d output times) ..."
          % (len(runs()), BASE["rtol"], BASE["atol"], len(t_eval)))
    t_scipy, _ = scipy_loop("RK45", BASE["rtol"], BASE["atol"], t_eval)
    print("running the DOP853 reference at 1e-12 ...")
    _, ref = scipy_loop("DOP853", 1e-12, 1e-12, [10.0])
    err = float(np.max(np.abs(ours - ref)))
    med = statistics.median(times)
    ratio = t_scipy / med
    print("sweep 30x30 (y0.theta x params.k1, 10 s, dopri5 rtol 1e-9): pendulumd POST /v1/sweeps "
          "median %.3f s over %d requests (server-side %.3f s), solve_ivp RK45 loop %.2f s: %.0fx"
          % (med, REPEATS, doc["seconds"], t_scipy, ratio))
    print("  %s speed: %.0fx (target >= 100x)" % ("PASS" if ratio >= 100 else "MISSED", ratio))
    print("  %s accuracy: worst |final state - DOP853@1e-12| over the %d runs %.2e (target <= 1e-6)"
          % ("PASS" if err <= 1e-6 and order_ok else "MISSED", len(ours), err))
    print("  cores: %d" % os.cpu_count())
    return 0


if __name__ == "__main__":
    sys.exit(main())
