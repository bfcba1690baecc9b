#!/usr/bin/python3
"""pinn_report.py C.json TORCH.json: the PINN speed table of `make bench`.

Joins pinn_bench's and pinn_torch.py's JSON (both medians per epoch) into epochs/s per phase,
the ratios ours / PyTorch, the achieved GFLOP/s of our epochs against the measured DGEMM rate
on the same GEMM shapes, and PASS/MISSED per trainer target (docs/PINN.md, "Results"):
  physics >= 5x PyTorch paper-style, physics >= 60% of the DGEMM bound, data >= 2x PyTorch.
"""
import json
import sys


def main():
    with open(sys.argv[1]) as fh:
        c = json.load(fh)
    with open(sys.argv[2]) as fh:
        t = json.load(fh)
    print("PINN speed: %d x %d tanh, %d data, %d collocation points, float64, %d threads "
          "(medians; shared machine, noisy)" % (c["layers"], c["width"], c["n_data"],
                                                 c["n_colloc"], c["threads"]))
    if t:
        print("  torch %s, OMP_WAIT_POLICY=%s, load average at start %s" % (
            t.get("torch_version"), t.get("omp_wait_policy"), t.get("loadavg_1min_at_start", "?")))
    rows = [("data (pretrain)", c["data_epochs_per_s"], t.get("data_epochs_per_s"), None),
            ("physics", c["physics_epochs_per_s"], t.get("physics_paper_epochs_per_s"),
             t.get("physics_fwd_epochs_per_s"))]
    print("  %-16s %12s %14s %14s %12s %12s" % ("phase", "ours ep/s", "torch paper", "torch fwd",
                                             "vs paper", "vs fwd"))
    for name, ours, tp, tf in rows:
        r1 = "%.1fx" % (ours / tp) if tp else "-"
        r2 = "%.1fx" % (ours / tf) if tf else "-"
        print("  %-16s %12.2f %14s %14s %12s %12s" % (name, ours, "%.2f" % tp if tp else "-",
                                                  "%.2f" % tf if tf else "-", r1, r2))
    print("  %-16s %12.2f   (L-BFGS iterations/s, %.2f evaluations each, history 10)" % (
        "lbfgs", 1.0 / c["lbfgs_iteration_s"], c["lbfgs_evals_per_iteration"]))
    print("  physics epoch: %.2f GFLOP, %.1f GFLOP/s; bare DGEMM on the same shapes %.1f GFLOP/s "
          "-> %.0f%% of the DGEMM bound" % (c["physics_gflop"], c["physics_gflops"],
                                            c["dgemm_physics_gflops"],
                                            100 * c["physics_fraction_of_dgemm_bound"]))
    print("  data epoch:    %.2f GFLOP, %.1f GFLOP/s; bare DGEMM %.1f GFLOP/s -> %.0f%%" % (
        c["data_gflop"], c["data_gflops"], c["dgemm_data_gflops"],
        100 * c["data_fraction_of_dgemm_bound"]))

    def verdict(ok):
        return "PASS" if ok else "MISSED"
    tp, td = t.get("physics_paper_epochs_per_s"), t.get("data_epochs_per_s")
    if tp:
        r = c["physics_epochs_per_s"] / tp
        print("  target physics >= 5x torch paper-style: %.1fx %s" % (r, verdict(r >= 5)))
    f = c["physics_fraction_of_dgemm_bound"]
    print("  target physics >= 60%% of DGEMM bound:  %.0f%% %s" % (100 * f, verdict(f >= 0.6)))
    if td:
        r = c["data_epochs_per_s"] / td
        print("  target data >= 2x torch:                %.1fx %s" % (r, verdict(r >= 2)))


if __name__ == "__main__":
    main()
