"""ode_scipy.py: SciPy's half of `make bench`'s ODE section.

Solves the problem ode_bench.c solves (standard pendulum, y0 = [0.5, 1.2,
0, 0], t = 0..100, end point only, rtol = atol = TOL) with solve_ivp's RK45
and DOP853 and prints JSON on stdout: per method and tolerance the median
CPU time (time.thread_time, as ode_bench.c times its solves) of a few
solves, nfev, accepted and rejected steps and the end point. The error is computed by ode_report.py against ode_bench's reference.

usage: /usr/bin/python3 bench/ode_scipy.py [--min-time SECONDS] TOL...

The right-hand side is plain scalar Python (math.sin, not NumPy ufuncs),
the fastest way to write a 4-component system for solve_ivp; the equations
are core/pendulum.c's, standard parameters, no damping, no forcing.
"""
import json
import math
import statistics
import sys
import time

import numpy as np
import scipy
from scipy.integrate import solve_ivp

M, m, l, K, g = 1.0, 0.5, 1.0, 10.0, 9.81  # K = k1 + k2
Y0 = [0.5, 1.2, 0.0, 0.0]
T_END = 100.0
MIN_REPEATS, MAX_REPEATS = 3, 15
# Stages evaluated per step attempt (FSAL stage included), as in scipy's rk.py.
STAGES = {"RK45": 6, "DOP853": 12}


def rhs(t, y):
    x, th, v, w = y.tolist()
    s, c = math.sin(th), math.cos(th)
    D = M + m * s * s
    R1 = m * l * w * w * s - K * x
    R2 = -g * s
    return np.array([v, w, (R1 - m * c * R2) / D, ((M + m) * R2 - c * R1) / (l * D)])


def solve(method, tol):
    sol = solve_ivp(rhs, (0.0, T_END), Y0, method=method, rtol=tol, atol=tol)
    if sol.status != 0:
        raise RuntimeError(f"solve_ivp {method} tol={tol}: {sol.message}")
    return sol


def cell(method, tol, min_time):
    sol = solve(method, tol)  # also warms up
    times = []
    while len(times) < MIN_REPEATS or (sum(times) < min_time and len(times) < MAX_REPEATS):
        t0 = time.thread_time()
        solve(method, tol)
        times.append(time.thread_time() - t0)
    naccept = len(sol.t) - 1
    # solve_ivp reports no rejections: nfev = 2 (f(t0), first-step guess)
    # + stages * (accepted + rejected).
    attempts, rest = divmod(sol.nfev - 2, STAGES[method])
    return {
        "solver": "scipy_" + method,
        "impl": "scipy",
        "tol": tol,
        "time": statistics.median(times),
        "repeats": len(times),
        "nfev": int(sol.nfev),
        "naccept": naccept,
        "nreject": attempts - naccept if rest == 0 else None,
        "y": [float(v) for v in sol.y[:, -1]],
    }


def main(argv):
    args, min_time = argv[1:], 0.5
    if args[:1] == ["--min-time"] and len(args) > 1:
        min_time, args = float(args[1]), args[2:]
    tols = [float(a) for a in args]
    if not tols:
        print("usage: ode_scipy.py [--min-time SECONDS] TOL...", file=sys.stderr)
        return 2
    results = []
    for method in ("RK45", "DOP853"):
        for tol in tols:
            r = cell(method, tol, min_time)
            print(f"event=cell solver={r['solver']} tol={tol:g} time_ms={1e3 * r['time']:.1f} "
                  f"repeats={r['repeats']} nfev={r['nfev']}", file=sys.stderr, flush=True)
            results.append(r)
    json.dump({"scipy": scipy.__version__, "numpy": np.__version__, "min_time": min_time,
               "results": results}, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
