"""fit_scipy.py: SciPy's half of `make bench`'s fit section, and its report.

  fit_scipy.py write PROBLEM.txt    the synthetic problem of tests/fitref/fitprob.py
                                    (one noise draw), for fit_bench
  fit_scipy.py time                 least_squares(method='lm') on the same data, as a
                                    SciPy user would call it (default 2-point Jacobian
                                    and tolerances, solve_ivp DOP853 rtol 1e-10),
                                    REPEATS times; prints "median_s S ... cost C"
  fit_scipy.py report C.txt S.txt   the speed ratio and PASS/MISSED against the target

A missed target is printed, not signalled.
"""
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests",
                                "fitref"))
import fitprob as fp  # noqa: E402

REPEATS = 3
SPEEDUP_TARGET = 100.0


def data():
    rng = np.random.default_rng(7)
    t = fp.sample_times(rng)
    return t, fp.noisy_data(t, rng, 1)[0]


def time_scipy():
    t, obs = data()
    times, res = [], None
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        res = fp.scipy_fit(t, obs, jac="2-point", tol=1e-8)
        times.append(time.perf_counter() - t0)
    print(f"median_s {float(np.median(times)):.6g} repeats {REPEATS} status "
          f"{'success' if res.success else 'failed'} iterations 0 nfev {res.nfev} "
          f"cost {res.cost!r}")


def fields(path):
    with open(path) as f:
        w = f.read().split()
    return dict(zip(w[0::2], w[1::2]))


def report(c_path, s_path):
    c, s = fields(c_path), fields(s_path)
    tc, ts = float(c["median_s"]), float(s["median_s"])
    ratio = ts / tc
    print(f"fit (6 free values, 300 samples over 12 s, x and theta):")
    print(f"  pendulumd fit_solve  {tc * 1e3:9.2f} ms  ({c['iterations']} iterations, "
          f"{c['nfev']} sensitivity solves, cost {float(c['cost']):.6f}, {c['status']})")
    print(f"  scipy least_squares  {ts * 1e3:9.2f} ms  ({s['nfev']} residual solves, 2-point Jacobians "
          f"included, cost {float(s['cost']):.6f}, {s['status']})")
    verdict = "PASS" if ratio >= SPEEDUP_TARGET else "MISSED"
    print(f"  speed ratio {ratio:.0f}x (target >= {SPEEDUP_TARGET:.0f}x): {verdict}")


def main():
    cmd = sys.argv[1] if len(sys.argv) > 1 else ""
    if cmd == "write" and len(sys.argv) == 3:
        t, obs = data()
        fp.write_problem(sys.argv[2], t, [obs], absolute=False)
    elif cmd == "time":
        time_scipy()
    elif cmd == "report" and len(sys.argv) == 4:
        report(sys.argv[2], sys.argv[3])
    else:
        print(__doc__, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
