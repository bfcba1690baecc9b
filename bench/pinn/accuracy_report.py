#!/usr/bin/python3
"""accuracy_report.py FILE.jsonl...: the accuracy table from pinn_accuracy's JSON lines.

One row per preset / case / stage (paper: after each phase; final), with MAE, RMSE and max
absolute error per component against the fine-grid reference, and the training wall time.
Prints PASS/MISSED for the "accurate" target: max abs error < 1e-4 on every component of
every case, in under 180 s of training per case.
"""
import json
import sys

COMPS = ("x", "theta", "v", "omega")


def main():
    rows = []
    for path in sys.argv[1:]:
        with open(path) as fh:
            rows += [json.loads(line) for line in fh if line.strip()]
    print("| preset | case | stage | time [s] | " +
          " | ".join("%s MAE / RMSE / max" % c for c in COMPS) + " |")
    print("|---|---|---|---:|" + "---|" * len(COMPS))
    for r in rows:
        m = r["metrics"]
        cells = ["%.1e / %.1e / **%.1e**" % (m[c]["mae"], m[c]["rmse"], m[c]["max_abs"])
                 for c in COMPS]
        print("| %s | %s | %s | %.0f | %s |" % (r["preset"], r["case"], r["stage"], r["seconds"],
                                                 " | ".join(cells)))
    acc = [r for r in rows if r["preset"] == "accurate" and r["stage"] == "final"]
    if acc:
        worst = max(r["metrics"][c]["max_abs"] for r in acc for c in COMPS)
        slowest = max(r["seconds"] for r in acc)
        ok = worst < 1e-4 and slowest < 180
        print("\naccurate: worst max abs error %.2e over %d cases, slowest case %.0f s -> %s"
              % (worst, len(acc), slowest, "PASS" if ok else "MISSED"))


if __name__ == "__main__":
    main()
