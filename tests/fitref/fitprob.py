"""fitprob.py: the synthetic fit problem of tests/fitref and bench/fit.sh.

One damped run of the dual-spring pendulum, x and theta observed (sigma
1e-3 m and 2e-3 rad), 300 irregular samples over 12 s with a gap and a few
missing samples, 6 free values (k1, l, c_x, c_theta, y0.x, y0.theta; M, m,
k2, g fixed). The physics is tests/ref/check_scipy.py's right-hand side,
written in Python from docs/MODEL.md independently of the C code; the model
is solve_ivp DOP853 at rtol 1e-10, fitted by least_squares(method='lm').
Also writes and reads the plain-text problem of tests/fitref/fit_input.h.
"""
import os
import sys

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "ref"))
from check_scipy import rhs  # noqa: E402  (the independent physics)

PARAM_NAMES = ("M", "m", "l", "k1", "k2", "g", "c_x", "c_theta", "F0", "Omega")
TRUTH = dict(M=1.0, m=0.5, l=1.0, k1=5.0, k2=5.0, g=9.81, c_x=0.2, c_theta=0.05, F0=0.0,
             Omega=0.0)
Y0 = (0.1, 0.5, 0.0, 0.0)
FREE = ("k1", "l", "c_x", "c_theta", "y0.x", "y0.theta")
TRUE_X = np.array([5.0, 1.0, 0.2, 0.05, 0.1, 0.5])
START_X = np.array([4.5, 1.1, 0.1, 0.1, 0.09, 0.45])
SIGMA = np.array([1e-3, 2e-3])
N, T_END, GAP = 300, 12.0, (6.0, 6.8)
RTOL, ATOL = 1e-10, 1e-12


def sample_times(rng):
    """N sorted, distinct, irregular times in (0, T_END] outside the gap."""
    t = np.empty(0)
    while t.size < N:
        u = rng.uniform(0.0, T_END, 4 * N)
        u = u[(u > 0.01) & ((u < GAP[0]) | (u > GAP[1]))]
        t = np.unique(np.concatenate([t, u]))
    return np.sort(rng.choice(t, N, replace=False))


def unpack(x):
    p = dict(TRUTH)
    for name, v in zip(FREE[:4], x[:4]):
        p[name] = float(v)
    return p, [float(x[4]), float(x[5]), Y0[2], Y0[3]]


def model(x, t, rtol=RTOL, atol=ATOL):
    """x(t) and theta(t) at the sample times (2 x N), or None on failure."""
    p, y0 = unpack(x)
    sol = solve_ivp(rhs, (0.0, float(t[-1])), y0, method="DOP853", t_eval=t, rtol=rtol,
                    atol=atol, args=(p,))
    return sol.y[:2] if sol.success else None


def noisy_data(t, rng, draws):
    """draws noise draws around the truth (rtol 1e-12), with ~3% missing."""
    clean = model(TRUE_X, t, 1e-12, 1e-14)
    out = []
    for _ in range(draws):
        obs = clean + SIGMA[:, None] * rng.standard_normal(clean.shape)
        obs[rng.uniform(size=obs.shape) < 0.03] = np.nan
        out.append(obs)
    return out


def residuals(x, t, obs):
    y = model(x, t)
    if y is None:
        return np.full(int(np.isfinite(obs).sum()), 1e6)
    r = (y - obs) / SIGMA[:, None]
    return r[np.isfinite(obs)]


def central_jacobian(x, t, obs, rel=1e-5):
    cols = []
    for j in range(x.size):
        h = rel * max(abs(x[j]), 0.1)
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        cols.append((residuals(xp, t, obs) - residuals(xm, t, obs)) / (2 * h))
    return np.column_stack(cols)


def scipy_fit(t, obs, jac="2-point", tol=1e-10):
    """least_squares(method='lm'); jac '2-point' (SciPy's default) or 'central'."""
    j = central_jacobian if jac == "central" else "2-point"
    return least_squares(residuals, START_X, jac=j, method="lm", args=(t, obs), ftol=tol,
                         xtol=tol, gtol=tol)


def curve_fit_stderr(x, t, obs):
    """Gauss-Newton covariance (J^T J)^-1 at x, scaled by chi2_reduced as curve_fit does."""
    J = central_jacobian(x, t, obs)
    r = residuals(x, t, obs)
    chi2_red = float(r @ r) / (r.size - x.size)
    cov = np.linalg.inv(J.T @ J) * chi2_red
    return np.sqrt(np.diag(cov)), chi2_red


def write_problem(path, t, datasets, absolute):
    with open(path, "w") as f:
        start = dict(TRUTH, **{k: float(v) for k, v in zip(FREE[:4], START_X[:4])})
        f.write("params " + " ".join(repr(start[k]) for k in PARAM_NAMES) + "\n")
        f.write(f"free {len(FREE)} " + " ".join(FREE) + "\n")
        f.write(f"y0 {START_X[4]!r} {START_X[5]!r} {Y0[2]!r} {Y0[3]!r}\n")
        f.write(f"sigma {SIGMA[0]!r} {SIGMA[1]!r} 0 0\nabsolute {int(absolute)}\nt0 0\n")
        f.write(f"times {t.size} " + " ".join(repr(float(v)) for v in t) + "\n")
        f.write(f"observed 2 x theta\ndatasets {len(datasets)}\n")
        for obs in datasets:
            for k in range(t.size):
                f.write(f"{obs[0, k]!r} {obs[1, k]!r}\n")


def parse_fits(text):
    """The driver's lines: names, then (status, iterations, nfev, cost, est, se) per dataset."""
    lines = text.split("\n")
    names = lines[0].split()[1:]
    n = len(names)
    fits = []
    for line in lines[1:]:
        w = line.split()
        if not w or w[0] != "fit":
            continue
        fits.append(dict(status=w[2], iterations=int(w[3]), nfev=int(w[4]), cost=float(w[5]),
                         chi2=float(w[6]), rank=int(w[7]), identifiable=int(w[8]),
                         est=np.array([float(v) for v in w[9:9 + n]]),
                         se=np.array([float(v) for v in w[9 + n:9 + 2 * n]])))
    return names, fits
