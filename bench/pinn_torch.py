#!/usr/bin/python3
"""PyTorch speed benchmark for the pendulumd PINN trainer (reference for the C code).

Times one training epoch of the dual-spring-pendulum PINN in float64 on the CPU:

  (a) data phase     : forward on the 1001 reference points, MSE, backward, AdamW(lr 1e-3)
  (b) physics "paper": dy/dt by one torch.autograd.grad(create_graph=True) call per output
                       component (4 calls), loss = data + physics + IC, backward, AdamW(lr 1e-4)
  (c) physics "fwd"  : dyhat/dtau by forward-mode AD, same loss/backward/step.  Three forward-mode
                       implementations are timed (all exist in torch 1.13):
                         fwd         torch.autograd.forward_ad dual numbers   (the headline figure)
                         fwd_functorch functorch.jvp (torch.func does not exist before torch 2.0)
                         fwd_manual  hand-written tangent propagation through the tanh layers

Network: tau = (t - mu_t)/s_t -> `layers` hidden tanh layers of `width` -> linear 4 (z-scored
state); Glorot-uniform weights, zero biases.  Reference data: scipy solve_ivp DOP853
(rtol = atol = 1e-12) for case 4, y0 = [0.3, 1.0, 0, 0], t in [0, 10], 1001 points, standard
parameters.  Collocation: 2000 stratified-random times, resampled every physics epoch (the
resampling is inside the timed region).

Threads: --threads T calls torch.set_num_threads(T).  The Debian torch uses the *pthreads*
OpenBLAS for GEMM, whose thread pool torch.set_num_threads does NOT control, so by default this
script also calls openblas_set_num_threads(T) via ctypes (--blas-threads overrides; -1 leaves
OpenBLAS alone).

Environment: the caller MUST set OMP_WAIT_POLICY=PASSIVE (before python starts; it is read when
libgomp loads).  Otherwise torch's idle OpenMP workers spin and steal the cores from the
OpenBLAS threads.  A warning is printed if it is not set.

Memory allocator: with default glibc malloc every 2000x256 float64 temporary (4 MB) is mmap'd,
page-faulted in and munmap'd again each epoch; on this VM that costs 2-3x in the physics epochs.
--tune-malloc re-executes the script with MALLOC_MMAP_THRESHOLD_ and MALLOC_TRIM_THRESHOLD_ set
to 4 GiB (both are needed: setting either one disables glibc's dynamic threshold), which keeps
freed blocks in the heap, closer to a C trainer with preallocated buffers.  The JSON records it.

Usage:
  OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 pinn_torch.py [--threads 2] [--width 256]
         [--layers 4] [--epochs 30] [--warmup 3] [--json] [--no-extra] [--tune-malloc]
  ... --check      compare the gradients of the four physics variants (should be ~1e-16)
"""
import argparse
import ctypes
import json
import os
import statistics
import sys
import time

import numpy as np
import torch
import torch.autograd.forward_ad as fwAD
from scipy.integrate import solve_ivp

torch.set_default_dtype(torch.float64)

# ----------------------------------------------------------------------------- physics
STD_PARAMS = dict(M=1.0, m=0.5, l=1.0, k1=5.0, k2=5.0, g=9.81,
                  c_x=0.0, c_theta=0.0, F0=0.0, Omega=0.0)
CASE4_Y0 = [0.30, 1.00, 0.0, 0.0]


def rhs(y, t, p, lib):
    """f(y, t) for the dual-spring pendulum.  y = (x, theta, v, omega) as 4 arrays/tensors.
    `lib` is numpy or torch (for sin/cos)."""
    x, th, v, om = y
    M, m, l, g = p["M"], p["m"], p["l"], p["g"]
    K = p["k1"] + p["k2"]
    F = p["F0"] * lib.cos(p["Omega"] * t)
    s, c = lib.sin(th), lib.cos(th)
    R1 = m * l * om ** 2 * s - K * x + F - p["c_x"] * v
    R2 = -g * s - p["c_theta"] * om / (m * l)
    D = M + m * s ** 2
    xdd = (R1 - m * c * R2) / D
    thdd = ((M + m) * R2 - c * R1) / (l * D)
    return [v, om, xdd, thdd]


def reference_solution(y0, p, n=1001, t1=10.0):
    t = np.linspace(0.0, t1, n)
    sol = solve_ivp(lambda tt, yy: rhs(yy, tt, p, np), (0.0, t1), y0, method="DOP853",
                    t_eval=t, rtol=1e-12, atol=1e-12)
    assert sol.success, sol.message
    return t, sol.y.T.copy()          # (n, 4)


# ----------------------------------------------------------------------------- network
def make_params(sizes, gen):
    """Glorot-uniform W (out x in), zero b, as leaf tensors requiring grad."""
    Ws, bs = [], []
    for nin, nout in zip(sizes[:-1], sizes[1:]):
        a = (6.0 / (nin + nout)) ** 0.5
        W = (torch.rand(nout, nin, generator=gen) * 2 - 1) * a
        Ws.append(W.requires_grad_(True))
        bs.append(torch.zeros(nout, requires_grad=True))
    return Ws, bs


def net(tau, Ws, bs):
    """tau (N,1) -> yhat (N,4)."""
    h = tau
    for W, b in zip(Ws[:-1], bs[:-1]):
        h = torch.tanh(torch.addmm(b, h, W.t()))
    return torch.addmm(bs[-1], h, Ws[-1].t())


def net_manual_jvp(tau, Ws, bs):
    """Forward pass plus the tangent d/dtau propagated by hand (input tangent = 1)."""
    h = tau
    dh = None                                   # tangent of h; for the input it is ones(N,1)
    for i, (W, b) in enumerate(zip(Ws[:-1], bs[:-1])):
        h = torch.tanh(torch.addmm(b, h, W.t()))
        dz = W[:, 0].expand(h.shape) if i == 0 else dh @ W.t()   # dz = dh_prev W^T
        dh = (1 - h * h) * dz
    return torch.addmm(bs[-1], h, Ws[-1].t()), dh @ Ws[-1].t()


# ----------------------------------------------------------------------------- benchmark
class Problem:
    def __init__(self, width, layers, n_colloc=2000, seed=0):
        self.p = STD_PARAMS
        t, Y = reference_solution(CASE4_Y0, self.p)
        self.mu_t, self.s_t = float(t.mean()), float(t.std())          # population std
        self.mu_y, self.s_y = torch.tensor(Y.mean(0)), torch.tensor(Y.std(0))
        self.t_data = torch.tensor(t)
        self.tau_data = ((self.t_data - self.mu_t) / self.s_t).unsqueeze(1)
        self.yz_data = (torch.tensor(Y) - self.mu_y) / self.s_y
        self.t0, self.t1 = 0.0, 10.0
        self.y0 = torch.tensor(CASE4_Y0)
        self.tau0 = torch.tensor([[(self.t0 - self.mu_t) / self.s_t]])
        self.n_colloc = n_colloc
        self.gen = torch.Generator().manual_seed(seed)
        self.Ws, self.bs = make_params([1] + [width] * layers + [4], self.gen)
        self.params = self.Ws + self.bs
        self.opt_data = torch.optim.AdamW(self.params, lr=1e-3)
        self.opt_phys = torch.optim.AdamW(self.params, lr=1e-4)
        self.lam = (1.0, 1.0, 1.0)            # lambda_data, lambda_physics, lambda_ic

    def colloc(self):
        """Stratified random collocation times in [t0, t1] (one uniform point per bin)."""
        n = self.n_colloc
        u = torch.rand(n, generator=self.gen)
        return self.t0 + (torch.arange(n) + u) * ((self.t1 - self.t0) / n)

    # --- loss pieces
    def loss_data(self):
        return torch.mean((net(self.tau_data, self.Ws, self.bs) - self.yz_data) ** 2)

    def loss_ic(self):
        y = self.mu_y + self.s_y * net(self.tau0, self.Ws, self.bs)[0]
        return torch.mean(((y - self.y0) / self.s_y) ** 2)

    def loss_phys_from(self, t, yhat, dyhat):
        y = self.mu_y + self.s_y * yhat
        dydt = self.s_y * dyhat / self.s_t
        f = torch.stack(rhs(y.unbind(1), t, self.p, torch), 1)
        return torch.mean(((dydt - f) / self.s_y) ** 2)

    def total(self, lp):
        ld, li = self.loss_data(), self.loss_ic()
        return self.lam[0] * ld + self.lam[1] * lp + self.lam[2] * li

    # --- epochs
    def epoch_data(self):
        self.opt_data.zero_grad(set_to_none=True)
        loss = self.loss_data()
        loss.backward()
        self.opt_data.step()
        return loss.item()

    def _phys_step(self, lp):
        loss = self.total(lp)
        loss.backward()
        self.opt_phys.step()
        return loss.item()

    def epoch_paper(self):
        self.opt_phys.zero_grad(set_to_none=True)
        t = self.colloc()
        tau = ((t - self.mu_t) / self.s_t).unsqueeze(1).requires_grad_(True)
        yhat = net(tau, self.Ws, self.bs)
        dyhat = torch.stack([torch.autograd.grad(yhat[:, i].sum(), tau, create_graph=True)[0][:, 0]
                             for i in range(4)], 1)
        return self._phys_step(self.loss_phys_from(t, yhat, dyhat))

    def epoch_fwd(self):                                  # forward_ad dual numbers
        self.opt_phys.zero_grad(set_to_none=True)
        t = self.colloc()
        tau = ((t - self.mu_t) / self.s_t).unsqueeze(1)
        with fwAD.dual_level():
            out = net(fwAD.make_dual(tau, torch.ones_like(tau)), self.Ws, self.bs)
            yhat, dyhat = fwAD.unpack_dual(out)
            lp = self.loss_phys_from(t, yhat, dyhat)
        return self._phys_step(lp)

    def epoch_fwd_functorch(self):
        import functorch
        self.opt_phys.zero_grad(set_to_none=True)
        t = self.colloc()
        tau = ((t - self.mu_t) / self.s_t).unsqueeze(1)
        yhat, dyhat = functorch.jvp(lambda z: net(z, self.Ws, self.bs), (tau,),
                                    (torch.ones_like(tau),))
        return self._phys_step(self.loss_phys_from(t, yhat, dyhat))

    def epoch_fwd_manual(self):
        self.opt_phys.zero_grad(set_to_none=True)
        t = self.colloc()
        tau = ((t - self.mu_t) / self.s_t).unsqueeze(1)
        yhat, dyhat = net_manual_jvp(tau, self.Ws, self.bs)
        return self._phys_step(self.loss_phys_from(t, yhat, dyhat))


def check_variants(prob):
    """Gradients of the physics-phase total at the initial weights by all four methods;
    returns max |difference| relative to the largest gradient entry (should be ~1e-15)."""
    grads = {}
    saved = [p.detach().clone() for p in prob.params]
    for name in ("paper", "fwd", "fwd_functorch", "fwd_manual"):
        gen_state = prob.gen.get_state()              # same collocation points for every method
        getattr(prob, "epoch_" + name)()
        prob.gen.set_state(gen_state)
        grads[name] = torch.cat([p.grad.reshape(-1) for p in prob.params])
        with torch.no_grad():                         # undo the optimiser step
            for p, s in zip(prob.params, saved):
                p.copy_(s)
    prob.opt_phys = torch.optim.AdamW(prob.params, lr=1e-4)
    ref = grads["paper"]
    return {k: float((g - ref).abs().max() / ref.abs().max()) for k, g in grads.items()}


def time_epochs(fn, epochs, warmup):
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(epochs):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts)


def set_blas_threads(n):
    """Set the OpenBLAS pthread pool size (torch.set_num_threads does not).  Returns the
    resulting OpenBLAS thread count, or None if OpenBLAS is not loaded."""
    for name in ("libopenblas.so.0", "libopenblas.so", "libblas.so.3"):
        try:
            lib = ctypes.CDLL(name)
            get = lib.openblas_get_num_threads
        except (OSError, AttributeError):
            continue
        if n is not None and n > 0:
            lib.openblas_set_num_threads(int(n))
        return int(get())
    return None


MALLOC_ENV = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--blas-threads", type=int, default=None,
                    help="OpenBLAS threads (default: = --threads; -1: leave as is)")
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--layers", type=int, default=4)
    ap.add_argument("--epochs", type=int, default=30, help="timed epochs per phase")
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--n-colloc", type=int, default=2000)
    ap.add_argument("--no-extra", action="store_true",
                    help="skip the functorch / manual forward-mode variants")
    ap.add_argument("--check", action="store_true",
                    help="only compare the gradients of the four physics variants and exit")
    ap.add_argument("--tune-malloc", action="store_true",
                    help="re-exec with MALLOC_MMAP_THRESHOLD_/MALLOC_TRIM_THRESHOLD_ = 4 GiB")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    if a.tune_malloc and MALLOC_ENV[0] not in os.environ:
        env = dict(os.environ, **{k: str(4 << 30) for k in MALLOC_ENV})
        os.execve(sys.executable, [sys.executable] + sys.argv, env)   # glibc reads these at start

    wait = os.environ.get("OMP_WAIT_POLICY")
    if (wait or "").upper() != "PASSIVE":
        print("warning: OMP_WAIT_POLICY=PASSIVE is not set (got %r); timings will be distorted"
              % wait, file=sys.stderr)
    torch.set_num_threads(a.threads)
    blas = set_blas_threads(a.threads if a.blas_threads is None else a.blas_threads)

    prob = Problem(a.width, a.layers, a.n_colloc)
    if a.check:
        print(json.dumps({"max_rel_grad_diff_vs_paper": check_variants(prob)}))
        return
    phases = [("data", prob.epoch_data), ("physics_paper", prob.epoch_paper),
              ("physics_fwd", prob.epoch_fwd)]
    if not a.no_extra:
        phases += [("physics_fwd_functorch", prob.epoch_fwd_functorch),
                   ("physics_fwd_manual", prob.epoch_fwd_manual)]

    res = {"torch_version": torch.__version__, "threads": torch.get_num_threads(),
           "blas_threads": blas, "omp_wait_policy": wait,
           "malloc_env": {k: os.environ[k] for k in MALLOC_ENV if k in os.environ}, "width": a.width,
           "layers": a.layers, "n_data": int(prob.t_data.numel()), "n_colloc": a.n_colloc,
           "epochs": a.epochs, "warmup": a.warmup, "dtype": "float64",
           "fwd_method": "torch.autograd.forward_ad (dual numbers)",
           "loadavg_1min_at_start": os.getloadavg()[0]}     # >~1 here: someone else is busy
    t_start = time.perf_counter()
    for name, fn in phases:
        med, mn = time_epochs(fn, a.epochs, a.warmup)
        res[name + "_epoch_s"] = med
        res[name + "_epoch_min_s"] = mn
        res[name + "_epochs_per_s"] = 1.0 / med
    res["wall_s"] = time.perf_counter() - t_start

    if a.json:
        print(json.dumps(res))
        return
    print("torch %s  float64  threads=%d  openblas_threads=%s  OMP_WAIT_POLICY=%s  malloc=%s"
          % (res["torch_version"], res["threads"], blas, wait,
             "tuned" if res["malloc_env"] else "default"))
    print("network 1 -> %d x %d tanh -> 4;  n_data=%d  n_colloc=%d;  median of %d epochs"
          % (a.layers, a.width, res["n_data"], a.n_colloc, a.epochs))
    for name, _ in phases:
        print("  %-24s %9.2f ms/epoch  (min %8.2f)  %8.2f epochs/s"
              % (name, 1e3 * res[name + "_epoch_s"], 1e3 * res[name + "_epoch_min_s"],
                 res[name + "_epochs_per_s"]))
    print("total timed wall %.1f s" % res["wall_s"])


if __name__ == "__main__":
    main()
