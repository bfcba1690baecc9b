"""ode_report.py: the table and the verdicts of `make bench`'s ODE section.

Joins ode_bench's JSON (pendulumd and GSL, with the reference end point) and
ode_scipy.py's JSON (SciPy; its end-point errors are computed here against
the same reference) and prints: the reference check, one table at rtol =
atol = 1e-6, 1e-9, 1e-12, the targets with PASS/MISSED, the whole tolerance
sweep, and a work-precision summary (time to reach a given end-point error,
interpolated in log(time) against log(error) across the sweep).

usage: /usr/bin/python3 bench/ode_report.py ODE_C.json ODE_SCIPY.json
Exit status 0 unless the input is unusable; a missed target is printed,
not signalled.
"""
import json
import math
import sys

TABLE_TOLS = (1e-6, 1e-9, 1e-12)
WP_ERRORS = (1e-6, 1e-9)
SPEEDUP_TARGET = 50.0
ORDER = ("dopri5", "tsit5", "gsl_rkf45", "scipy_RK45", "rkf45", "gsl_rkck",
         "dop853", "vern7", "vern8", "vern9", "gsl_rk8pd", "scipy_DOP853")
HIGH_ORDER = ("dop853", "vern7", "vern8", "vern9")
FIT_SPAN = 30.0  # the smoothed check fits the sweep points within this factor of E
RK8PD_TARGET = 0.9  # the fastest of HIGH_ORDER at rk8pd's error: at most this x its time


def fmt_time(s):
    if s is None:
        return "n/a"
    if s < 1e-3:
        return f"{s * 1e6:.1f} us"
    if s < 1.0:
        return f"{s * 1e3:.3f} ms"
    return f"{s:.3f} s"


def verdict(ok):
    return "PASS" if ok else "MISSED"


def end_error(y, ref):
    return max(abs(a - b) for a, b in zip(y, ref))


def load(c_path, scipy_path):
    with open(c_path) as f:
        c = json.load(f)
    with open(scipy_path) as f:
        s = json.load(f)
    ref = c["reference"]["y"]
    for r in s["results"]:
        r["err"] = end_error(r["y"], ref)
    cells = {}
    for r in c["results"] + s["results"]:
        cells[(r["solver"], r["tol"])] = r
    return c, s, cells


def sweep(cells, solver):
    """The solver's cells, loosest tolerance first."""
    return sorted((r for (name, _), r in cells.items() if name == solver),
                  key=lambda r: -r["tol"])


def time_at_error(points, target, key="time"):
    """Time (or another cost, `key`) to reach end-point error `target`:
    log-log interpolation between the first two consecutive sweep points
    (loosest first) that bracket it. Returns (cost, note); cost is None
    when the sweep never gets there."""
    if not points:
        return None, "no data"
    if points[0]["err"] <= target:
        return points[0][key], "<= (loosest tol already)"
    for a, b in zip(points, points[1:]):
        if a["err"] >= target >= b["err"] and a["err"] > b["err"]:
            w = math.log(a["err"] / target) / math.log(a["err"] / b["err"])
            return math.exp((1 - w) * math.log(a[key]) + w * math.log(b[key])), ""
    return None, f"not reached (best {min(p['err'] for p in points):.2g})"


def time_at_error_fit(points, target, key="time"):
    """The same cost from a least-squares line of log(cost) against
    log(error) through the sweep points within FIT_SPAN of `target` (at
    least 3): the end-point error of one solve wanders around the trend
    (cancellations at t = 100), and a single point, such as rk8pd's own at
    tol T, can sit above or below it. Returns None with fewer points."""
    near = [p for p in points if target / FIT_SPAN <= p["err"] <= target * FIT_SPAN]
    if len(near) < 3:
        return None
    xs = [math.log(p["err"]) for p in near]
    ys = [math.log(p[key]) for p in near]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    if sxx == 0:
        return None
    beta = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
    return math.exp(my + beta * (math.log(target) - mx))


def print_reference(c):
    r = c["reference"]
    print(f"reference at t={c['t_end']:g}: {r['method']} ({r['nfev']} RHS evaluations)")
    print("  y       = [" + ", ".join(f"{v:.15g}" for v in r["y"]) + "]")
    print(f"  cross-check: {r['cross_check']}")
    print("  y_rk4ld = [" + ", ".join(f"{v:.15g}" for v in r["y_rk4_ld"]) + "]")
    print(f"  agreement max|dy| = {r['agreement']:.2g} (required <= {r['required']:.0e}); "
          f"RK4 Richardson error estimate {r['rk4_richardson_estimate']:.2g}")
    print("  end error = max over the 4 components of |y(100) - y_ref(100)|; "
          "'*' marks errors within 3x the agreement (at the reference's floor)")


def print_table(cells, floor, tols):
    print()
    print(f"{'solver':<13} {'tol':>6} {'time/solve':>11} {'nfev':>8} {'naccept':>8} "
          f"{'nreject':>8} {'end error':>10}  repeats")
    for solver in ORDER:
        for tol in tols:
            r = cells.get((solver, tol))
            if r is None:
                continue
            rej = "?" if r["nreject"] is None else r["nreject"]
            mark = "*" if r["err"] < 3 * floor else " "
            print(f"{solver:<13} {tol:>6.0e} {fmt_time(r['time']):>11} {r['nfev']:>8} "
                  f"{r['naccept']:>8} {rej:>8} {r['err']:>10.2e}{mark} {r['repeats']}")
        print()


def target_a(cells, tols):
    print("(a) dopri5 vs GSL rkf45 at equal tolerance: error no worse, fewer RHS evals, "
          "less time")
    for tol in tols:
        o, g = cells.get(("dopri5", tol)), cells.get(("gsl_rkf45", tol))
        if not o or not g:
            continue
        print(f"  tol {tol:.0e}: error {o['err']:.2e} vs {g['err']:.2e} "
              f"(x{o['err'] / g['err']:.2f}) {verdict(o['err'] <= g['err'])}; "
              f"nfev {o['nfev']} vs {g['nfev']} (x{o['nfev'] / g['nfev']:.2f}) "
              f"{verdict(o['nfev'] < g['nfev'])}; "
              f"time {fmt_time(o['time'])} vs {fmt_time(g['time'])} "
              f"(x{o['time'] / g['time']:.2f}) {verdict(o['time'] < g['time'])}")


def target_b(cells):
    print(f"(b) fastest of {', '.join(HIGH_ORDER)} vs GSL rk8pd at equal end-point error: "
          f"E = rk8pd's error at tol T; each method's time to E interpolated from its sweep; "
          f"target <= {RK8PD_TARGET:g}x rk8pd's time")
    for tol in (1e-9, 1e-12):
        g = cells.get(("gsl_rk8pd", tol))
        if not g:
            continue
        best = None
        for name in HIGH_ORDER:
            t, note = time_at_error(sweep(cells, name), g["err"])
            if t is None:
                print(f"  T {tol:.0e}: E {g['err']:.2e}: {name} {note}")
                continue
            n, _ = time_at_error(sweep(cells, name), g["err"], key="nfev")
            print(f"  T {tol:.0e}: E {g['err']:.2e}: {name} {fmt_time(t)} {note}vs rk8pd "
                  f"{fmt_time(g['time'])}: x{t / g['time']:.2f} of rk8pd's time "
                  f"({n:.0f} vs {g['nfev']} RHS evaluations: x{n / g['nfev']:.2f})")
            if best is None or t < best[1]:
                best = (name, t)
        if best is None:
            print(f"  T {tol:.0e}: no method reaches E MISSED")
            continue
        ratio = best[1] / g["time"]
        print(f"  T {tol:.0e}: fastest {best[0]} at x{ratio:.2f} of rk8pd's time "
              f"{verdict(ratio <= RK8PD_TARGET)}")
        # Fairness check: both sides from their own fitted trend at E, so
        # that neither is judged on one lucky or unlucky end-point error.
        ours = time_at_error_fit(sweep(cells, best[0]), g["err"])
        theirs = time_at_error_fit(sweep(cells, "gsl_rk8pd"), g["err"])
        if ours and theirs:
            n_o = time_at_error_fit(sweep(cells, best[0]), g["err"], key="nfev")
            n_t = time_at_error_fit(sweep(cells, "gsl_rk8pd"), g["err"], key="nfev")
            print(f"  T {tol:.0e}: check, both from their fitted trends at E (points within "
                  f"x{FIT_SPAN:g}): {best[0]} {fmt_time(ours)} vs rk8pd {fmt_time(theirs)}: "
                  f"x{ours / theirs:.2f} of the time, x{n_o / n_t:.2f} of the evaluations")


def target_d(cells, tols):
    print("(d) tsit5 vs dopri5 at equal end-point error: E = dopri5's error at tol T; "
          "tsit5's RHS evaluations to E interpolated from its sweep; target: fewer")
    ours = sweep(cells, "tsit5")
    for tol in tols:
        d = cells.get(("dopri5", tol))
        if not d:
            continue
        n, note = time_at_error(ours, d["err"], key="nfev")
        if n is None:
            print(f"  T {tol:.0e}: E {d['err']:.2e}: tsit5 {note} MISSED")
            continue
        t, _ = time_at_error(ours, d["err"])
        print(f"  T {tol:.0e}: E {d['err']:.2e}: tsit5 {n:.0f} {note}vs dopri5 {d['nfev']} RHS "
              f"evaluations (x{n / d['nfev']:.2f}), time x{t / d['time']:.2f} "
              f"{verdict(n < d['nfev'])}")


def target_c(cells, tols):
    print(f"(c) speed-up over SciPy at equal tolerance (target >= {SPEEDUP_TARGET:g}x)")
    for ours, theirs in (("dopri5", "scipy_RK45"), ("dop853", "scipy_DOP853")):
        for tol in tols:
            o, s = cells.get((ours, tol)), cells.get((theirs, tol))
            if not o or not s:
                continue
            x = s["time"] / o["time"]
            print(f"  {ours} vs {theirs} tol {tol:.0e}: {fmt_time(o['time'])} vs "
                  f"{fmt_time(s['time'])}: x{x:.0f} {verdict(x >= SPEEDUP_TARGET)} "
                  f"(nfev {o['nfev']} vs {s['nfev']})")


def print_sweep(cells):
    tols = sorted({tol for (_, tol) in cells}, reverse=True)
    print("tolerance sweep (rtol = atol = tol): time/solve and end error")
    print(f"{'':<18}" + "".join(f"{t:>10.0e}" for t in tols))
    for solver in ORDER:
        rows = [cells.get((solver, t)) for t in tols]
        if not any(rows):
            continue
        print(f"{solver:<13} time" + "".join(
            f"{fmt_time(r['time']).replace(' ', ''):>10}" if r else f"{'':>10}" for r in rows))
        print(f"{'':<13} err " + "".join(
            f"{r['err']:>10.1e}" if r else f"{'':>10}" for r in rows))
        print(f"{'':<13} nfev" + "".join(
            f"{r['nfev']:>10}" if r else f"{'':>10}" for r in rows))


def print_work_precision(cells):
    print("work-precision: time per solve to reach an end-point error of")
    print(f"{'solver':<13}" + "".join(f"{e:>34.0e}" for e in WP_ERRORS))
    for solver in ORDER:
        pts = sweep(cells, solver)
        if not pts:
            continue
        out = []
        for e in WP_ERRORS:
            t, note = time_at_error(pts, e)
            out.append(f"{fmt_time(t)} {note}".strip() if t is not None else note)
        print(f"{solver:<13}" + "".join(f"{s:>34}" for s in out))


def main(argv):
    if len(argv) != 3:
        print("usage: ode_report.py ODE_C.json ODE_SCIPY.json", file=sys.stderr)
        return 2
    c, s, cells = load(argv[1], argv[2])
    tols = [t for t in TABLE_TOLS if any(k[1] == t for k in cells)]
    print(f"ODE bench: standard pendulum, y0 = {c['y0']}, t = 0..{c['t_end']:g}, end point "
          f"only; rtol = atol = tol; SciPy {s['scipy']}, NumPy {s['numpy']}")
    print(f"time/solve: median over repeats of the solving thread's CPU time "
          f"(C: >= {c['min_time']:g} s of repeats per cell, all cells interleaved; "
          f"SciPy: >= 3 repeats, >= {s['min_time']:g} s)")
    print_reference(c)
    print_table(cells, c["reference"]["agreement"], tols)
    target_a(cells, tols)
    target_b(cells)
    target_c(cells, tols)
    target_d(cells, tols)
    print()
    print_sweep(cells)
    print()
    print_work_precision(cells)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
