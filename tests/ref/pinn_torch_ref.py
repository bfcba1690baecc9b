#!/usr/bin/python3
"""PyTorch float64 correctness reference for the pendulumd PINN losses and gradients.

Given a network and a batch (JSON, see below), computes the three PINN loss terms, the weighted
total, and d(total)/d(every weight and bias) with torch autograd, and prints them as JSON.  The
C trainer's losses/gradients can be compared against this output entry by entry.

Formulation (state y = [x, theta, v, omega]):
  tau   = (t - mu_t) / s_t                       network input (n_in == 1)
  yhat  = N(tau)    hidden layers tanh, last layer linear, h_{k+1} = act(W_k h_k + b_k)
  y     = mu_y + s_y * yhat                      (per component)
  dy/dt = s_y * dyhat/dtau / s_t                 dyhat/dtau by torch.autograd.grad, one call per
                                                 output component, create_graph=True
  L_data    = mean_{N x 4} (yhat(t_data) - (y_data - mu_y)/s_y)^2
  L_physics = mean_{Nc x 4} ((dy/dt - f(y, t)) / s_y)^2      at t_colloc
  L_ic      = mean_4 ((y(t0) - y0) / s_y)^2
  total     = lambda_data L_data + lambda_physics L_physics + lambda_ic L_ic
  f(y,t) = [v, omega, x'', theta''] with K = k1 + k2, F = F0 cos(Omega t),
    R1 = m l omega^2 sin(theta) - K x + F - c_x v,   R2 = -g sin(theta) - c_theta omega/(m l),
    D = M + m sin^2(theta),  x'' = (R1 - m cos(theta) R2)/D,
    theta'' = ((M+m) R2 - cos(theta) R1)/(l D).
An empty t_data (or t_colloc) gives that loss term 0.

INPUT (argv[1], or stdin if absent or "-"):
{
  "layers": [n_in, h1, ..., 4],          sizes; n_in == 1
  "W": [[...], ...],                     per layer k, row-major (out x in) flattened,
                                         i.e. W[k][i*n_in_k + j] = weight from input j to unit i
  "b": [[...], ...],                     per layer, length out
  "mu_t": float, "s_t": float, "mu_y": [4], "s_y": [4],
  "params": {"M","m","l","k1","k2","g","c_x","c_theta","F0","Omega"},
  "t_data": [N], "y_data": [[x...],[theta...],[v...],[omega...]],   physical units, 4 columns
  "t_colloc": [Nc],
  "t0": float, "y0": [4],
  "lambda_data": float, "lambda_physics": float, "lambda_ic": float
}

OUTPUT (stdout, one JSON object; floats printed by json.dumps = shortest repr, round-trips
exactly in float64):
{
  "loss_data", "loss_physics", "loss_ic", "loss_total": float,
  "grad_W": same layout as W (per layer, row-major out x in, flattened),
  "grad_b": same layout as b,
  "y_pred":    [[x...],[theta...],[v...],[omega...]]   y (physical units) at t_data, 4 columns
  "dydt_pred": [[...],[...],[...],[...]]               dy/dt (physical units) at t_colloc
}

Usage:
  /usr/bin/python3 pinn_torch_ref.py case.json > out.json
  /usr/bin/python3 pinn_torch_ref.py --selfcheck        # finite-difference check of itself
  /usr/bin/python3 pinn_torch_ref.py --example > case.json   # write a small random input
"""
import json
import sys

import numpy as np
import torch

torch.set_default_dtype(torch.float64)
PARAM_NAMES = ("M", "m", "l", "k1", "k2", "g", "c_x", "c_theta", "F0", "Omega")


def rhs(y, t, p):
    """f(y, t); y is a tuple of 4 tensors (x, theta, v, omega), t a tensor."""
    x, th, v, om = y
    M, m, l, g = p["M"], p["m"], p["l"], p["g"]
    K = p["k1"] + p["k2"]
    F = p["F0"] * torch.cos(p["Omega"] * t)
    s, c = torch.sin(th), torch.cos(th)
    R1 = m * l * om ** 2 * s - K * x + F - p["c_x"] * v
    R2 = -g * s - p["c_theta"] * om / (m * l)
    D = M + m * s ** 2
    return [v, om, (R1 - m * c * R2) / D, ((M + m) * R2 - c * R1) / (l * D)]


def unpack(cfg):
    """JSON dict -> list of leaf tensors W_k (out x in) and b_k, requiring grad."""
    sizes = cfg["layers"]
    assert sizes[0] == 1 and sizes[-1] == 4, "layers must be [1, ..., 4]"
    Ws, bs = [], []
    for k, (nin, nout) in enumerate(zip(sizes[:-1], sizes[1:])):
        W = torch.tensor(cfg["W"][k], dtype=torch.float64)
        b = torch.tensor(cfg["b"][k], dtype=torch.float64)
        assert W.numel() == nout * nin and b.numel() == nout, "bad shape in layer %d" % k
        Ws.append(W.reshape(nout, nin).clone().requires_grad_(True))
        bs.append(b.clone().requires_grad_(True))
    return Ws, bs


def net(tau, Ws, bs):
    """tau (N,1) -> yhat (N,4): tanh hidden layers, linear output."""
    h = tau
    for W, b in zip(Ws[:-1], bs[:-1]):
        h = torch.tanh(h @ W.t() + b)
    return h @ Ws[-1].t() + bs[-1]


def losses(cfg, Ws, bs):
    """Returns (L_data, L_physics, L_ic, total, y_pred, dydt_pred) as tensors."""
    p = {k: float(cfg["params"][k]) for k in PARAM_NAMES}
    mu_t, s_t = float(cfg["mu_t"]), float(cfg["s_t"])
    mu_y = torch.tensor(cfg["mu_y"], dtype=torch.float64)
    s_y = torch.tensor(cfg["s_y"], dtype=torch.float64)
    zero = torch.zeros(())

    # --- data term
    t_d = torch.tensor(cfg.get("t_data", []), dtype=torch.float64).reshape(-1)
    if t_d.numel():
        yref = torch.tensor(cfg["y_data"], dtype=torch.float64).reshape(4, -1).t()   # (N,4)
        yhat_d = net(((t_d - mu_t) / s_t).unsqueeze(1), Ws, bs)
        L_data = torch.mean((yhat_d - (yref - mu_y) / s_y) ** 2)
        y_pred = mu_y + s_y * yhat_d
    else:
        L_data, y_pred = zero, torch.zeros(0, 4)

    # --- physics term (reverse-mode d/dtau, one grad call per component, as in the paper)
    t_c = torch.tensor(cfg.get("t_colloc", []), dtype=torch.float64).reshape(-1)
    if t_c.numel():
        tau = ((t_c - mu_t) / s_t).unsqueeze(1).requires_grad_(True)
        yhat = net(tau, Ws, bs)
        dyhat = torch.stack([torch.autograd.grad(yhat[:, i].sum(), tau, create_graph=True)[0][:, 0]
                             for i in range(4)], 1)
        y = mu_y + s_y * yhat
        dydt = s_y * dyhat / s_t
        f = torch.stack(rhs(y.unbind(1), t_c, p), 1)
        L_phys = torch.mean(((dydt - f) / s_y) ** 2)
    else:
        L_phys, dydt = zero, torch.zeros(0, 4)

    # --- initial-condition term
    tau0 = torch.tensor([[(float(cfg["t0"]) - mu_t) / s_t]])
    y_t0 = mu_y + s_y * net(tau0, Ws, bs)[0]
    L_ic = torch.mean(((y_t0 - torch.tensor(cfg["y0"], dtype=torch.float64)) / s_y) ** 2)

    total = (float(cfg["lambda_data"]) * L_data + float(cfg["lambda_physics"]) * L_phys
             + float(cfg["lambda_ic"]) * L_ic)
    return L_data, L_phys, L_ic, total, y_pred, dydt


def evaluate(cfg):
    Ws, bs = unpack(cfg)
    L_data, L_phys, L_ic, total, y_pred, dydt = losses(cfg, Ws, bs)
    gW = torch.autograd.grad(total, Ws + bs, allow_unused=True)
    gW = [torch.zeros_like(v) if g is None else g for g, v in zip(gW, Ws + bs)]
    n = len(Ws)
    return {
        "loss_data": float(L_data), "loss_physics": float(L_phys), "loss_ic": float(L_ic),
        "loss_total": float(total),
        "grad_W": [g.reshape(-1).tolist() for g in gW[:n]],
        "grad_b": [g.reshape(-1).tolist() for g in gW[n:]],
        "y_pred": y_pred.detach().t().tolist(),
        "dydt_pred": dydt.detach().t().tolist(),
    }


# ----------------------------------------------------------------------------- self-check
def example_case(seed=1, sizes=(1, 8, 8, 4), n_data=25, n_colloc=30):
    """Small random network + random (but physically plausible) batch, in the input format.
    Uses non-zero damping and forcing so every term of f is exercised."""
    rng = np.random.default_rng(seed)
    W, b = [], []
    for nin, nout in zip(sizes[:-1], sizes[1:]):
        a = (6.0 / (nin + nout)) ** 0.5
        W.append(rng.uniform(-a, a, nout * nin).tolist())
        b.append(rng.normal(0, 0.3, nout).tolist())          # non-zero so bias grads matter
    t_data = np.sort(rng.uniform(0, 10, n_data))
    y_data = np.stack([0.3 * np.cos(2 * t_data), 1.0 * np.cos(3 * t_data),
                       -0.6 * np.sin(2 * t_data), -3.0 * np.sin(3 * t_data)])
    y_data += rng.normal(0, 0.05, y_data.shape)
    return {
        "layers": list(sizes), "W": W, "b": b,
        "mu_t": 5.0, "s_t": float(np.std(np.linspace(0, 10, 1001))),
        "mu_y": y_data.mean(1).tolist(), "s_y": y_data.std(1).tolist(),
        "params": dict(M=1.0, m=0.5, l=1.0, k1=5.0, k2=5.0, g=9.81, c_x=0.1, c_theta=0.05,
                       F0=0.2, Omega=1.3),
        "t_data": t_data.tolist(), "y_data": y_data.tolist(),
        "t_colloc": np.sort(rng.uniform(0, 10, n_colloc)).tolist(),
        "t0": 0.0, "y0": [0.3, 1.0, 0.0, 0.0],
        "lambda_data": 1.0, "lambda_physics": 0.7, "lambda_ic": 2.0,
    }


def selfcheck(h=1e-6, per_layer=3):
    """Central finite differences of loss_total vs. autograd for a few entries per layer."""
    cfg = example_case()
    out = evaluate(cfg)
    rng = np.random.default_rng(7)

    def total_at(key, k, idx, delta):
        c = json.loads(json.dumps(cfg))
        c[key][k][idx] += delta
        Ws, bs = unpack(c)
        with torch.enable_grad():
            return float(losses(c, Ws, bs)[3])

    worst = 0.0
    for key, gkey in (("W", "grad_W"), ("b", "grad_b")):
        for k in range(len(cfg[key])):
            for idx in rng.choice(len(cfg[key][k]), size=min(per_layer, len(cfg[key][k])),
                                  replace=False):
                fd = (total_at(key, k, idx, h) - total_at(key, k, idx, -h)) / (2 * h)
                ad = out[gkey][k][idx]
                rel = abs(fd - ad) / max(abs(fd), abs(ad), 1e-6)
                worst = max(worst, rel)
                print("  %s[%d][%3d]  autograd % .12e  fd % .12e  rel %.2e"
                      % (key, k, idx, ad, fd, rel))
    # dy/dt check: compare autograd dydt with a finite difference of y(t) on the data times
    print("losses: data %.6g physics %.6g ic %.6g total %.6g"
          % (out["loss_data"], out["loss_physics"], out["loss_ic"], out["loss_total"]))
    c2 = dict(cfg, t_data=cfg["t_colloc"], y_data=[[0.0] * len(cfg["t_colloc"])] * 4)
    hp = dict(c2, t_data=[t + 1e-5 for t in c2["t_data"]])
    hm = dict(c2, t_data=[t - 1e-5 for t in c2["t_data"]])
    yp, ym = np.array(evaluate(hp)["y_pred"]), np.array(evaluate(hm)["y_pred"])
    dfd = (yp - ym) / 2e-5
    dad = np.array(out["dydt_pred"])
    drel = np.max(np.abs(dfd - dad)) / np.max(np.abs(dad))
    print("dydt_pred vs finite difference of y_pred: max rel err %.2e" % drel)
    worst = max(worst, drel)
    print("max relative error %.3e -> %s" % (worst, "PASS" if worst < 1e-6 else "FAIL"))
    return worst < 1e-6


def main():
    args = sys.argv[1:]
    if args and args[0] == "--selfcheck":
        sys.exit(0 if selfcheck() else 1)
    if args and args[0] == "--example":
        print(json.dumps(example_case()))
        return
    if not args or args[0] == "-":
        cfg = json.load(sys.stdin)
    else:
        with open(args[0]) as fh:
            cfg = json.load(fh)
    print(json.dumps(evaluate(cfg)))


if __name__ == "__main__":
    main()
