#!/usr/bin/python3
"""compare.py DRIVER REF_SCRIPT WORKDIR: C core vs PyTorch reference, case by case.

Each case is a random network + batch made with the reference's own example_case() (varied
seeds, shapes, batch sizes and loss weights, damping and forcing on); both programs evaluate
it, and every loss term and every gradient entry must agree to a relative error below 1e-10
(gradients relative to the largest entry of their layer, so that entries that are tiny by
cancellation do not demand more digits than the arithmetic has).
"""
import importlib.util
import json
import os
import subprocess
import sys

TOL = 1e-10


def load_ref(path):
    spec = importlib.util.spec_from_file_location("pinn_torch_ref", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def cases(ref):
    shapes = [(1, 8, 8, 4), (1, 16, 4), (1, 5, 6, 7, 4), (1, 32, 32, 32, 4), (1, 3, 4)]
    out = []
    for i, sizes in enumerate(shapes):
        for seed in (1 + 10 * i, 2 + 10 * i):
            c = ref.example_case(seed=seed, sizes=sizes, n_data=17 + 5 * i, n_colloc=23 + 7 * i)
            out.append(("%s_seed%d" % ("x".join(map(str, sizes)), seed), c))
    c = ref.example_case(seed=99)
    c.update(lambda_data=0.0, lambda_physics=1.0, lambda_ic=0.0)
    out.append(("physics_only", c))
    c = ref.example_case(seed=98)
    c.update(lambda_data=0.0, lambda_physics=0.0, lambda_ic=1.0, t0=0.37)
    out.append(("ic_only_t0_inside", c))
    c = ref.example_case(seed=97)
    c.update(t_colloc=[])
    out.append(("no_collocation", c))
    return out


def rel(a, b, scale):
    return abs(a - b) / max(abs(a), abs(b), scale, 1e-300)


def compare(t, c):
    worst = 0.0
    for k in ("loss_data", "loss_physics", "loss_ic", "loss_total"):
        worst = max(worst, rel(t[k], c[k], 0.0))
    for key in ("grad_W", "grad_b"):
        for lt, lc in zip(t[key], c[key]):
            if len(lt) != len(lc):
                return float("inf")
            scale = max([abs(v) for v in lt] + [1e-300])
            for a, b in zip(lt, lc):
                worst = max(worst, abs(a - b) / scale)
    return worst


def main():
    driver, ref_path, work = sys.argv[1:4]
    ref = load_ref(ref_path)
    passed = failed = 0
    for name, case in cases(ref):
        path = os.path.join(work, name + ".json")
        with open(path, "w") as fh:
            json.dump(case, fh)
        try:
            t = json.loads(subprocess.run([sys.executable, ref_path, path], check=True,
                                          capture_output=True, text=True).stdout)
            c = json.loads(subprocess.run([driver, path], check=True, capture_output=True,
                                          text=True).stdout)
            worst = compare(t, c)
        except (subprocess.CalledProcessError, ValueError) as e:
            print("FAIL %s: %s" % (name, e))
            failed += 1
            continue
        if worst < TOL:
            passed += 1
            print("ok   %s (max rel err %.2e)" % (name, worst))
        else:
            failed += 1
            print("FAIL %s: max rel err %.3e >= %.0e" % (name, worst, TOL))
    print("%d passed, %d failed" % (passed, failed))
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
