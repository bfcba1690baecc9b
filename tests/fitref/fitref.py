"""fitref.py: the fit of core/fit.h against SciPy, and its calibration.

1. One noisy synthetic run (fitprob.py): SciPy's least_squares(method='lm')
   with a central-difference Jacobian over solve_ivp DOP853 (rtol 1e-10)
   against fit_driver (fit_solve, curve_fit's absolute_sigma=False). The
   C optimum must lie within 0.05 SciPy standard errors of SciPy's, and
   the C standard errors within 20% of SciPy's Gauss-Newton ones,
   (J^T J)^-1 scaled by chi2_reduced as curve_fit does.
2. Calibration: 200 noise draws fitted by fit_driver with the known sigma
   (absolute_sigma): (estimate - truth) / stderr must have a standard
   deviation within [0.8, 1.2] for every free value, a mean within
   +-0.3, and every fit must converge.

usage: /usr/bin/python3 tests/fitref/fitref.py FIT_DRIVER OUT_DIR
Prints one line per check and "N passed, N failed" last; exit 1 on failure.
"""
import os
import subprocess
import sys

import numpy as np

import fitprob as fp

DRAWS = 200


class Tally:
    def __init__(self):
        self.passed = self.failed = 0

    def check(self, ok, text):
        print(f"{'ok  ' if ok else 'FAIL'} {text}")
        if ok:
            self.passed += 1
        else:
            self.failed += 1


def run_driver(driver, path):
    out = subprocess.run([driver, path], capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"fit_driver failed: {out.stderr.strip()}")
    names, fits = fp.parse_fits(out.stdout)
    order = [names.index(n) for n in fp.FREE]  # C orders by parameter index
    for f in fits:
        f["est"], f["se"] = f["est"][order], f["se"][order]
    return fits


def against_scipy(driver, out_dir, t, obs, tally):
    path = os.path.join(out_dir, "one.txt")
    fp.write_problem(path, t, [obs], absolute=False)
    c = run_driver(driver, path)[0]
    ref = fp.scipy_fit(t, obs, jac="central")
    tally.check(ref.success, f"scipy least_squares(lm): {ref.message} ({ref.nfev} evaluations)")
    se_ref, chi2 = fp.curve_fit_stderr(ref.x, t, obs)
    tally.check(c["status"] == "success" and c["identifiable"] == 1,
                f"fit_solve: {c['status']}, {c['iterations']} iterations, {c['nfev']} "
                f"evaluations, rank {c['rank']}")
    tally.check(abs(c["chi2"] - chi2) < 1e-6 * chi2,
                f"chi2_reduced {c['chi2']:.9f} (scipy {chi2:.9f})")
    for j, name in enumerate(fp.FREE):
        dev = abs(c["est"][j] - ref.x[j]) / se_ref[j]
        ratio = c["se"][j] / se_ref[j]
        tally.check(dev < 0.05, f"{name}: C {c['est'][j]:.10g}, scipy {ref.x[j]:.10g}: "
                    f"{dev:.2e} standard errors apart")
        tally.check(0.8 <= ratio <= 1.2, f"{name}: stderr C {c['se'][j]:.4e}, scipy "
                    f"{se_ref[j]:.4e}: ratio {ratio:.6f}")


def calibration(driver, out_dir, t, draws, tally):
    path = os.path.join(out_dir, "calibration.txt")
    fp.write_problem(path, t, draws, absolute=True)
    fits = run_driver(driver, path)
    ok = [f for f in fits if f["status"] == "success" and f["identifiable"] == 1]
    tally.check(len(fits) == DRAWS and len(ok) == DRAWS,
                f"calibration: {len(ok)} of {DRAWS} fits converged and identifiable")
    pulls = np.array([(f["est"] - fp.TRUE_X) / f["se"] for f in ok])
    for j, name in enumerate(fp.FREE):
        sd, mean = float(np.std(pulls[:, j], ddof=1)), float(np.mean(pulls[:, j]))
        tally.check(0.8 <= sd <= 1.2 and abs(mean) < 0.3,
                    f"calibration {name}: (estimate - truth) / stderr has std {sd:.3f}, "
                    f"mean {mean:+.3f}")


def main():
    driver, out_dir = sys.argv[1], sys.argv[2]
    rng = np.random.default_rng(20240601)
    t = fp.sample_times(rng)
    draws = fp.noisy_data(t, rng, DRAWS + 1)
    tally = Tally()
    against_scipy(driver, out_dir, t, draws[0], tally)
    calibration(driver, out_dir, t, draws[1:], tally)
    print(f"fitref: {tally.passed} passed, {tally.failed} failed")
    return 1 if tally.failed else 0


if __name__ == "__main__":
    sys.exit(main())
