"""Independent reference for the solver and the physics: SciPy's solve_ivp.

Runs `pendulumd simulate` on the five standard cases (data/cases.json) and on
a damped, forced case, and compares the trajectories with SciPy's DOP853 at
tight tolerance on a right-hand side written here, independently, from the
Lagrangian in docs/MODEL.md. A sign error or a wrong term in the C physics,
or a solver that does not deliver its tolerance, fails here.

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
        for method, rtol in (("dop853", 1e-12), ("dopri5", 1e-10), ("rkf45", 1e-10)):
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
    print(f"scipy: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
