"""pinninv_grad.py BUILD_DIR: the loss of the PINN route (core/pinn_inv.h) and
its gradient with respect to the joint vector (every window's weights and
the log-parameters), C against PyTorch float64 autograd.

The PyTorch side is written from the definition in pinn_inv.h and
docs/PINN.md, not from the C code: windows of equal length over
[t0, t_last], samples in [t_start, t_end) (the last window's end
included), z-scores of the observed columns and of the finite differences
for v and omega, tau = (t - mid) / (width / sqrt 12), time features
sin/cos(w (t - t_start)) at the harmonics k = 1.. of the normal modes of the
start values (harmonic-major: w1, w2, 2 w1, 2 w2, ...) (from the linearised equations, by numpy's eigvals), dy/dt by
autograd, the right-hand side of tests/ref/pinn_torch_ref.py. Cases: the
synthetic problem of tests/fitref (x and theta, missing samples, a gap) at
random vectors, with 1 and 3 windows, and a free start velocity.
"""
import importlib.util
import os
import subprocess
import sys

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "fitref"))
import fitprob as fp  # noqa: E402

spec = importlib.util.spec_from_file_location("ref", os.path.join(ROOT, "tests", "ref", "pinn_torch_ref.py"))
ref = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ref)
torch.set_default_dtype(torch.float64)
TOL = 1e-9
D = 4


def normal_modes(p):
    K = p["k1"] + p["k2"]
    Mm = np.array([[p["M"] + p["m"], p["m"] * p["l"]], [1.0, p["l"]]])
    Km = np.diag([K, p["g"]])
    lam = np.sort(np.real(np.linalg.eigvals(np.linalg.solve(Mm, Km))))
    return [float(np.sqrt(v)) for v in lam if v > 0]


def scales(t, obs):
    """mu, s per component: observed columns' stats, FD std for v, omega."""
    mu, s = np.zeros(D), np.ones(D)
    h = 3.0 * (t[-1] - t[0]) / (len(t) - 1)
    for c in range(2):
        o = obs[c]
        f = np.isfinite(o)
        mu[c], s[c] = o[f].mean(), o[f].std()
        ok = np.isfinite(o[:-1]) & np.isfinite(o[1:]) & (np.diff(t) <= h)
        s[c + 2] = (np.diff(o) / np.diff(t))[ok].std()
    return mu, s


def torch_loss(prob, vec, cfg):
    t, obs, y0, p0, free, y0_free, sigma = prob
    W, L, width, nc, tf = cfg["windows"], cfg["hidden_layers"], cfg["width"], cfg["n_collocation"], cfg["time_features"]
    freq = [k * w for k in range(1, tf + 1) for w in normal_modes(p0)]  # harmonic-major, as pinn_config.h says
    n_in = 1 + 2 * len(freq)
    sizes = [n_in] + [width] * L + [D]
    npw = sum(o * i + o for i, o in zip(sizes[:-1], sizes[1:]))
    x = torch.tensor(vec, requires_grad=True)
    mu, s = scales(t, obs)
    p = dict(p0)
    q = x[W * npw:]
    for i, name in enumerate(free):
        p[name] = torch.exp(q[i])
    nobs = sum(int(np.isfinite(o).sum()) for o in obs)
    kappa = min((sigma[c] / s[c]) ** 2 for c in range(2))
    wc = [kappa * (s[c] / sigma[c]) ** 2 / nobs for c in range(2)]
    t0, t1 = 0.0, t[-1]
    h = (t1 - t0) / W
    data = phys = cont = ic = 0.0
    edges = []
    for k in range(W):
        ts, te = t0 + h * k, (t1 if k == W - 1 else t0 + h * (k + 1))
        seg = x[k * npw:(k + 1) * npw]
        Ws, bs, off = [], [], 0
        for i, o in zip(sizes[:-1], sizes[1:]):
            Ws.append(seg[off:off + o * i].reshape(o, i)); off += o * i
            bs.append(seg[off:off + o]); off += o
        mid, st = 0.5 * (ts + te), (te - ts) / np.sqrt(12.0)

        def yhat(tt):
            cols = [(tt - mid) / st]
            for w in freq:
                cols += [torch.sin(w * (tt - ts)), torch.cos(w * (tt - ts))]
            hh = torch.stack(cols, 1)
            for Wl, bl in zip(Ws[:-1], bs[:-1]):
                hh = torch.tanh(hh @ Wl.t() + bl)
            return hh @ Ws[-1].t() + bs[-1]
        last = k == W - 1
        sel = (t >= ts) & ((t < te) | (last & (t <= te)))
        td = torch.tensor(t[sel])
        yd = yhat(td)
        for c in range(2):
            o = obs[c][sel]
            f = np.isfinite(o)
            r = yd[torch.tensor(f), c] - torch.tensor((o[f] - mu[c]) / s[c])
            data = data + wc[c] * (r ** 2).sum()
        tc = torch.tensor(ts + (te - ts) / nc * (np.arange(nc) + 0.5), requires_grad=True)
        yc = yhat(tc)
        y = [mu[c] + s[c] * yc[:, c] for c in range(D)]
        dydt = [torch.autograd.grad(y[c].sum(), tc, create_graph=True)[0] for c in range(D)]
        f = ref.rhs(y, tc, p)
        phys = phys + sum((((dydt[c] - f[c]) / s[c]) ** 2).mean() for c in range(D)) / D / W
        edges.append((yhat(torch.tensor([ts]))[0], yhat(torch.tensor([te]))[0]))
    for k in range(W - 1):
        cont = cont + ((edges[k][1] - edges[k + 1][0]) ** 2).sum() / (D * (W - 1))
    fixed = [c for c in range(D) if not y0_free[c]]
    for c in fixed:
        ic = ic + (edges[0][0][c] - (y0[c] - mu[c]) / s[c]) ** 2 / len(fixed)
    total = data + cfg["lambda_physics"] * phys + cfg["lambda_continuity"] * cont + cfg["lambda_ic"] * ic
    total.backward()
    terms = [float(v) for v in (data, phys, cont, ic)]
    return float(total), terms, x.grad.numpy(), npw


def write_problem(path, t, obs, y0, p0, free_names, sigma):
    with open(path, "w") as f:
        f.write("params " + " ".join(repr(float(p0[k])) for k in fp.PARAM_NAMES) + "\n")
        f.write("free %d %s\n" % (len(free_names), " ".join(free_names)))
        f.write("y0 %s\nsigma %r %r 0 0\nabsolute 1\nt0 0\n" % (" ".join(map(repr, y0)), sigma[0], sigma[1]))
        f.write("times %d %s\nobserved 2 x theta\ndatasets 1\n" % (len(t), " ".join(map(repr, t))))
        for k in range(len(t)):
            f.write("%s %s\n" % tuple("nan" if not np.isfinite(o[k]) else repr(float(o[k])) for o in obs))


def case(name, driver, work, rng, cfg, free, y0_free):
    t = fp.sample_times(rng)[:120]
    obs = fp.noisy_data(t, rng, 1)[0]
    p0 = dict(fp.TRUTH, k1=4.5, l=1.1, c_x=0.1, c_theta=0.1)
    y0 = [0.09, 0.45, 0.0, 0.0]
    names = free + ["y0." + n for n, fr in zip(("x", "theta", "v", "omega"), y0_free) if fr]
    prob_path, vec_path = os.path.join(work, name + ".txt"), os.path.join(work, name + ".vec")
    write_problem(prob_path, t, obs, y0, p0, names, fp.SIGMA)
    sizes = [1 + 4 * cfg["time_features"]] + [cfg["width"]] * cfg["hidden_layers"] + [D]
    npw = sum(o * i + o for i, o in zip(sizes[:-1], sizes[1:]))
    q = [np.log(p0[n]) + 0.05 * rng.standard_normal() for n in fp.PARAM_NAMES if n in free]
    vec = np.concatenate([0.4 * rng.standard_normal(cfg["windows"] * npw), q])
    np.savetxt(vec_path, vec, fmt="%.17g")
    args = ["%s=%s" % kv for kv in cfg.items()]
    out = subprocess.run([driver, prob_path, vec_path] + args, capture_output=True, text=True, check=True).stdout.split("\n")
    c_total = float(out[0].split()[1])
    c_terms = [float(v) for v in out[1].split()[1:]]
    c_grad = np.array([float(v) for v in out[2].split()[1:]])
    prob = (t, obs, y0, p0, [n for n in fp.PARAM_NAMES if n in free], y0_free, fp.SIGMA)
    t_total, t_terms, t_grad, _ = torch_loss(prob, vec, cfg)
    rel_l = max(abs(a - b) / max(abs(b), 1e-300) for a, b in zip([c_total] + c_terms, [t_total] + t_terms) if b != 0)
    rel_g = float(np.max(np.abs(c_grad - t_grad)) / np.max(np.abs(t_grad)))
    rel_p = float(np.max(np.abs(c_grad[-len(q):] - t_grad[-len(q):]) / np.maximum(np.abs(t_grad[-len(q):]), 1e-300)))
    ok = len(c_grad) == len(t_grad) and rel_l < TOL and rel_g < TOL and rel_p < 1e-7 and all(v > 0 for v in t_terms[:2] + t_terms[3:]) and (t_terms[2] > 0) == (cfg["windows"] > 1)
    print("%s %s: loss terms %.1e, gradient %.1e (of max), parameter entries %.1e" %
          ("ok  " if ok else "FAIL", name, rel_l, rel_g, rel_p))
    return ok


def main():
    build = sys.argv[1]
    work = os.path.join(build, "pinnfit")
    os.makedirs(work, exist_ok=True)
    driver = os.path.join(work, "pinninv_driver")
    objs = sorted(os.path.join(build, "core", f) for f in os.listdir(os.path.join(build, "core")) if f.endswith(".o"))
    cflags = subprocess.run(["pkg-config", "--cflags", "openblas"], capture_output=True, text=True).stdout.split()
    libs = subprocess.run(["pkg-config", "--libs", "openblas"], capture_output=True, text=True).stdout.split()
    subprocess.run(["cc", "-std=c11", "-D_POSIX_C_SOURCE=200809L", "-O2", "-Wall", "-Wextra", "-Werror",
                    "-I" + os.path.join(ROOT, "core")] + cflags + ["-o", driver, os.path.join(HERE, "pinninv_driver.c")]
                   + objs + libs + ["-lm"], check=True)
    rng = np.random.default_rng(3)
    base = dict(hidden_layers=2, width=5, time_features=1, n_collocation=7, lambda_physics=0.7,
                lambda_continuity=1.3, lambda_ic=2.1)
    ok = case("three_windows", driver, work, rng, dict(base, windows=3), ["k1", "l", "c_x", "c_theta"], [1, 1, 0, 0])
    ok &= case("one_window_no_features", driver, work, rng, dict(base, windows=1, time_features=0, lambda_continuity=0.0),
               ["k1", "l"], [1, 1, 0, 0])
    ok &= case("free_v0_two_features", driver, work, rng, dict(base, windows=2, time_features=2), ["k1", "c_theta"], [1, 0, 1, 0])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
