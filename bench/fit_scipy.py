"""fit_scipy.py: SciPy's half of `make bench`'s fit section, and its report.

  fit_scipy.py write PROBLEM.txt    the synthetic problem of tests/fitref/fitprob.py
                                    (one noise draw), for fit_bench
  fit_scipy.py time                 least_squares(method='lm') on the same data, as a
                                    SciPy user would call it (default 2-point Jacobian
                                    and tolerances, solve_ivp DOP853 rtol 1e-10),
                                    REPEATS times; prints "median_s S ... cost C"
  fit_scipy.py report C.txt S.txt   the speed ratio and PASS/MISSED against the target
  fit_scipy.py table OUT            both routes on the same data (pinnfit_bench's OUT.txt and
                                    OUT.grid): estimate, error against the truth, stderr or
                                    spread, time, the unmeasured v and omega against the true
                                    trajectory, and PASS/MISSED against the PINN targets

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


PINN_TOL = {"k1": 0.01, "l": 0.01, "y0.x": 0.01, "y0.theta": 0.01, "c_x": 0.10, "c_theta": 0.10}
PINN_STATE_TOL, PINN_SECONDS = 5e-3, 300.0


def read_routes(path):
    routes, info = {"ls": {}, "pinn": {}}, {}
    with open(path) as f:
        for line in f:
            w = line.split()
            if w and w[0] in routes:
                routes[w[0]][w[1]] = (float(w[2]), float(w[3]))
            elif w:
                info[w[0]] = w[1:]
    return routes, info


def model_states(x, t):
    """All four states at times t (from t = 0) for the free values x, DOP853 rtol 1e-12."""
    from scipy.integrate import solve_ivp
    p, y0 = fp.unpack(x)
    sol = solve_ivp(fp.rhs, (0.0, float(t[-1])), y0, method="DOP853", t_eval=t, rtol=1e-12, atol=1e-14,
                    args=(p,))
    return sol.y


def state_errors(t, y):
    """max |y - truth| per component over the grid."""
    ref = model_states(fp.TRUE_X, t)
    return np.max(np.abs(y - ref), axis=1)


def table(out):
    routes, info = read_routes(out + ".txt")
    truth = dict(zip(fp.FREE, fp.TRUE_X))
    g = np.loadtxt(out + ".grid")
    t = g[:, 0]
    ls_x = np.array([routes["ls"][k][0] for k in fp.FREE])
    err = {"ls": state_errors(t, model_states(ls_x, t)), "pinn": state_errors(t, g[:, 1:].T)}
    secs = {"ls": float(info["ls_seconds"][0]), "pinn": float(info["pinn_seconds"][0])}
    print("fit routes on the same data (6 free values, 300 samples over 12 s, x and theta):")
    print("| value | truth | least squares | error | stderr | PINN | error | spread | PINN target |")
    print("|---|---|---|---|---|---|---|---|---|")
    ok = info["pinn_seconds"][2] == "ok"
    for k in fp.FREE:
        (lv, ls), (pv, ps) = routes["ls"][k], routes["pinn"][k]
        tr = truth[k]
        pe = (pv - tr) / tr
        hit = abs(pe) <= PINN_TOL[k]
        ok &= hit
        print(f"| {k} | {tr:g} | {lv:.6f} | {(lv - tr) / tr:+.3%} | {ls:.2e} | {pv:.6f} | {pe:+.3%} | "
              f"{ps:.1e} | {PINN_TOL[k]:.0%}: {'PASS' if hit else 'MISSED'} |")
    for c, name in ((2, "v"), (3, "omega")):
        hit = err["pinn"][c] <= PINN_STATE_TOL
        ok &= hit
        print(f"| max abs {name} (unmeasured) | | | {err['ls'][c]:.2e} | | | {err['pinn'][c]:.2e} | | "
              f"{PINN_STATE_TOL:g}: {'PASS' if hit else 'MISSED'} |")
    hit = secs["pinn"] <= PINN_SECONDS
    ok &= hit
    print(f"| time (s, wall) | | {secs['ls']:.3f} | | | {secs['pinn']:.1f} | | | "
          f"{PINN_SECONDS:.0f} s: {'PASS' if hit else 'MISSED'} |")
    cpu = float(info.get("pinn_cpu_seconds", ["nan"])[0])
    print(f"  PINN CPU time {cpu:.1f} s over its threads; load average during the run "
          f"{os.getloadavg()[0]:.1f} (3 members on 2 threads: on an idle machine the wall time "
          f"would be about 2/3 of the CPU time, {cpu * 2 / 3:.0f} s)")
    print(f"  PINN chi2_reduced {info['chi2_reduced'][0]}; losses {' '.join(info['losses'])}")
    print(f"  PINN targets: {'PASS' if ok else 'MISSED'}")


def main():
    cmd = sys.argv[1] if len(sys.argv) > 1 else ""
    if cmd == "write" and len(sys.argv) == 3:
        t, obs = data()
        fp.write_problem(sys.argv[2], t, [obs], absolute=False)
    elif cmd == "time":
        time_scipy()
    elif cmd == "report" and len(sys.argv) == 4:
        report(sys.argv[2], sys.argv[3])
    elif cmd == "table" and len(sys.argv) == 3:
        table(sys.argv[2])
    else:
        print(__doc__, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
