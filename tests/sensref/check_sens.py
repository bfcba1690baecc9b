"""Independent reference for a simulation's sensitivities: SciPy.

`pendulumd simulate` with "sensitivities" gives dy/dq from the variational
equations (core/sens). Here each column is recomputed as a central finite
difference of solve_ivp DOP853 at rtol = atol = 1e-12 on the right-hand side
written independently in tests/ref/check_scipy.py (docs/MODEL.md's
Lagrangian), with a relative step of 1e-4: truncation and rounding both
stay near 1e-8 of a column's scale, so a column must agree to 1e-6 of its
scale (max |dy/dq| over the grid). Every one of the 14 quantities, on a
damped and forced case, with dop853 and dopri5; and the CSV's columns are
the JSON's numbers under the documented names.

usage: /usr/bin/python3 tests/sensref/check_sens.py BUILD_DIR
"""
import csv
import io
import json
import os
import subprocess
import sys

import numpy as np
from scipy.integrate import solve_ivp

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "ref"))
from check_scipy import PARAM_ORDER, rhs  # noqa: E402  (the independent physics)

STATES = ("x", "theta", "v", "omega")
QUANTITIES = list(PARAM_ORDER) + ["y0." + s for s in STATES]
PARAMS = {"M": 1.3, "m": 0.4, "l": 1.1, "k1": 3.0, "k2": 5.1, "g": 9.81, "c_x": 0.2, "c_theta": 0.05,
          "F0": 0.6, "Omega": 1.7}
Y0 = [0.1, 0.55, 0.2, -0.1]
T1, N = 6.0, 61
BOUND = 1e-6


def reference(p, y0, t_eval):
    sol = solve_ivp(rhs, (0.0, T1), y0, method="DOP853", t_eval=t_eval, rtol=1e-12, atol=1e-12, args=(p,))
    assert sol.success, sol.message
    return sol.y


def finite_difference(q, t_eval):
    """d y / d q on t_eval by a central difference of relative step 1e-4."""
    if q.startswith("y0."):
        c = STATES.index(q[3:])
        h = 1e-4 * max(1.0, abs(Y0[c]))
        up, dn = list(Y0), list(Y0)
        up[c] += h
        dn[c] -= h
        return (reference(PARAMS, up, t_eval) - reference(PARAMS, dn, t_eval)) / (2 * h)
    h = 1e-4 * max(1.0, abs(PARAMS[q]))
    up, dn = dict(PARAMS), dict(PARAMS)
    up[q] += h
    dn[q] -= h
    return (reference(up, Y0, t_eval) - reference(dn, Y0, t_eval)) / (2 * h)


def simulate(bin_path, spec, fmt="json"):
    out = subprocess.run([os.path.join(bin_path, "pendulumd"), "simulate", "-", "--format", fmt],
                         input=json.dumps(spec).encode(), capture_output=True, check=True)
    return out.stdout.decode()


def main():
    build = sys.argv[1]
    passed = failed = 0
    t_eval = np.linspace(0.0, T1, N)
    fd = {q: finite_difference(q, t_eval) for q in QUANTITIES}
    for method in ("dop853", "dopri5"):
        spec = {"params": PARAMS, "y0": dict(zip(STATES, Y0)), "t_span": [0, T1], "n_points": N,
                "method": method, "rtol": 1e-10, "atol": 1e-12, "sensitivities": QUANTITIES}
        doc = json.loads(simulate(build, spec))
        ok_run = doc["status"] == "success" and doc["sensitivity_stats"]["status"] == "success" \
            and list(doc["sensitivities"]) == QUANTITIES and doc["nonfinite"] == 0
        print(f"{'ok  ' if ok_run else 'FAIL'} {method}: every quantity, in the spec's order, finite")
        passed, failed = (passed + 1, failed) if ok_run else (passed, failed + 1)
        worst = 0.0
        for q in QUANTITIES:
            ours = np.array([doc["sensitivities"][q][s] for s in STATES])
            scale = float(np.max(np.abs(fd[q])))
            err = float(np.max(np.abs(ours - fd[q]))) / scale
            worst = max(worst, err)
            ok = err <= BOUND
            print(f"{'ok  ' if ok else 'FAIL'} {method} d y/d {q}: max error {err:.1e} of its scale "
                  f"{scale:.3g} vs SciPy central differences (bound {BOUND:g})")
            passed, failed = (passed + 1, failed) if ok else (passed, failed + 1)
        print(f"     {method}: worst relative error {worst:.1e}")
        rows = list(csv.reader(io.StringIO(simulate(build, spec, "csv"))))
        names = [f"d{s}/d{q}" for q in QUANTITIES for s in STATES]
        cols = {name: [float(r[i]) for r in rows[1:]] for i, name in enumerate(rows[0])}
        ok = rows[0] == ["t", "x", "theta", "v", "omega", "energy"] + names and all(
            cols[f"d{s}/d{q}"] == doc["sensitivities"][q][s] for q in QUANTITIES for s in STATES)
        print(f"{'ok  ' if ok else 'FAIL'} {method} CSV: columns dx/dM ... domega/dy0.omega hold the JSON's numbers")
        passed, failed = (passed + 1, failed) if ok else (passed, failed + 1)
    print(f"sensref: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
