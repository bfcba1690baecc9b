"""pinnfit.py: the PINN route of POST /v1/fits through a real daemon.

A short PINN fit (fewer epochs than the defaults, 2 members) of the
synthetic damped run of tests/http (x and theta measured, sigma 1e-3 and
2e-3, a gap and missing samples) must:
  - succeed with the document of its kind: estimates with value, spread
    and members, stderr and ci95 null, the uncertainty labelled, a model_id
    and a simulation_id;
  - give a model_id that is a normal model: predict returns all four
    states and its v and omega follow the truth (solve_ivp, rtol 1e-12);
    compare and export work on it;
  - recover the parameters near the truth.
Failure paths: PINN settings out of range -> 422 naming pinn.FIELD, an
unknown pinn field, pinn settings with least squares, two runs; a fit that
diverges (a learning rate that blows the loss up) ends failed with a
message; cancel of a running PINN fit; a PINN fit interrupted by the
shutdown is queued again and finishes after the restart; `pendulumd fit`
offline with --model writes a model file that `pendulumd predict` reads.
"""
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "http"))
sys.path.insert(0, os.path.join(ROOT, "tests", "ref"))
from pdclient import Daemon  # noqa: E402
import fits_sections as fs  # noqa: E402
from check_scipy import rhs  # noqa: E402

BUILD = sys.argv[1] if len(sys.argv) > 1 else "build"
BIN = os.path.abspath(os.path.join(BUILD, "pendulumd"))
SHORT = {"pretrain_epochs": 300, "adam_epochs": 1500, "lbfgs_iterations": 1500, "seeds": 2}
passed = failed = 0


def check(name, cond, detail=""):
    global passed, failed
    if cond:
        passed += 1
        print("ok   " + name)
    else:
        failed += 1
        print("FAIL %s: %s" % (name, str(detail)[:2000]))
    return cond


def pinn_request(dsid, **kw):
    body = fs.fit_request(dsid, method="pinn", pinn=dict(SHORT))
    body.update(kw)
    return body


def truth_states(t):
    p = dict(fs.TRUTH, F0=0.0, Omega=0.0)
    y0 = [fs.Y0[k] for k in ("x", "theta", "v", "omega")]
    sol = solve_ivp(rhs, (0.0, float(t[-1])), y0, method="DOP853", t_eval=t, rtol=1e-12, atol=1e-14, args=(p,))
    return sol.y


def test_fit(d, dsid, data):
    st, h, doc = d.json("POST", "/v1/fits", pinn_request(dsid))
    check("POST /v1/fits method pinn -> 202 with Location", st == 202 and h.get("location") == "/v1/fits/" + doc.get("id", "?"), (st, doc))
    t0 = time.time()
    doc = fs.wait_fit(d, doc["id"], timeout=600)
    secs = time.time() - t0
    check("the PINN fit succeeds (%.0f s)" % secs, doc["status"] == "succeeded" and doc["error"] is None and doc["method"] == "pinn", doc)
    est = doc.get("estimates", {})
    shape = sorted(est) == sorted(fs.FREE) and all(
        e["stderr"] is None and e["ci95"] is None and e["spread"] >= 0 and len(e["members"]) == 2
        and abs(np.mean(e["members"]) - e["value"]) <= 1e-12 * max(1, abs(e["value"])) for e in est.values())
    check("document: value = mean of members, spread, stderr and ci95 null", shape, est)
    unc = doc.get("uncertainty", {})
    check("document: the uncertainty says what it is", unc.get("kind") == "seed_ensemble" and unc.get("members") == 2
          and "not a statistical standard error" in unc.get("description", ""), unc)
    check("document: losses, chi2, residual RMS, y0, params, pinn settings", set(doc.get("losses", {})) == {"data", "physics", "continuity", "ic"}
          and set(doc.get("residual_rms", {})) == {"x", "theta"} and doc["pinn"]["seeds"] == 2
          and doc["pinn"]["windows"] == 6 and len(doc["y0"]) == 1 and doc["params"]["k2"] == 5.1
          and 0.5 < doc["chi2_reduced"] < 2.0, doc)
    truth = dict(fs.TRUTH, **{"y0.x": fs.Y0["x"], "y0.theta": fs.Y0["theta"]})
    rel = {k: (est[k]["value"] - truth[k]) / truth[k] for k in est}
    lim = {"k1": 0.01, "l": 0.01, "y0.x": 0.02, "y0.theta": 0.01, "c_x": 0.3, "c_theta": 0.3}
    check("estimates near the truth (k1, l 1%%; dampings 30%% in this short run): %s" %
          " ".join("%s %+.2e" % kv for kv in sorted(rel.items())), all(abs(rel[k]) <= lim[k] for k in rel), rel)
    mid = doc.get("model_id")
    st, _, m = d.json("GET", "/v1/models/%s" % mid)
    check("model_id is a stored model (succeeded)", st == 200 and m["status"] == "succeeded", (st, m))
    t = np.linspace(0.0, data["t"][-1], 401)
    st, _, pr = d.json("POST", "/v1/models/%s/predict" % mid, {"t": [float(v) for v in t]})
    ok = st == 200 and set(pr.get("y", {})) == {"x", "theta", "v", "omega"}
    check("predict on the fit's model gives all four states", ok, (st, str(pr)[:300]))
    if ok:
        ref = truth_states(t)
        err = {c: float(np.max(np.abs(np.array(pr["y"][c]) - ref[i]))) for i, c in enumerate(("x", "theta", "v", "omega"))}
        check("the unmeasured v and omega follow the truth (max abs %.2e, %.2e <= 2e-2)" % (err["v"], err["omega"]),
              err["v"] <= 2e-2 and err["omega"] <= 2e-2, err)
    st, _, c = d.json("GET", "/v1/models/%s/compare?n_points=101" % mid)
    check("compare works on the fit's model (against the ODE at its estimates)", st == 200 and c["metrics"]["v"]["max_abs"] < 0.05, (st, str(c)[:300]))
    st, h, blob = d.request("GET", "/v1/models/%s/export" % mid)
    check("export works on the fit's model", st == 200 and len(blob) > 1000, (st, h))
    st, _, sim = d.json("GET", "/v1/simulations/%s?fields=summary" % doc.get("simulation_id"))
    check("simulation_id: the ODE at the PINN's estimates", st == 200 and sim["spec"]["params"]["k1"] == doc["params"]["k1"], (st, sim))
    st, _, wr = d.json("GET", "/v1/fits/%s?residuals=true" % doc["id"])
    r = wr.get("residuals", {}).get("runs", [{}])[0]
    check("?residuals=true: model - data, null where missing", len(r.get("x", [])) == len(data["t"]) and r["x"][5] is None, str(r)[:200])


def test_bad(d, dsid):
    bad = [
        ("windows 0", pinn_request(dsid, pinn={"windows": 0}), "pinn.windows"),
        ("seeds too many", pinn_request(dsid, pinn={"seeds": 99}), "pinn.seeds"),
        ("lr <= 0", pinn_request(dsid, pinn={"lr": 0}), "pinn.lr"),
        ("unknown pinn field", pinn_request(dsid, pinn={"epochs": 3}), "pinn.epochs"),
        ("pinn settings with least squares", fs.fit_request(dsid, pinn={"seeds": 2}), "pinn"),
        ("two runs", dict(pinn_request(None), dataset_ids=[dsid, dsid]), "dataset_ids"),
    ]
    for name, b, field in bad:
        b.pop("dataset_id", None) if b.get("dataset_id") is None else None
        st, _, doc = d.json("POST", "/v1/fits", b)
        check("PINN fit 422: %s names %s" % (name, field), st == 422 and field in fs.fields(doc), (st, doc))
    st, _, doc = d.json("POST", "/v1/fits", pinn_request(dsid, pinn={"lr": 0.9, "pretrain_epochs": 0, "adam_epochs": 3000,
                                                                        "lbfgs_iterations": 0, "seeds": 1}))
    doc = fs.wait_fit(d, doc["id"], timeout=300)
    check("a PINN fit that diverges ends failed with a message", doc["status"] == "failed" and "diverged" in (doc["error"] or ""), doc)


def test_cancel_restart(d, dsid):
    long = pinn_request(dsid, pinn={"adam_epochs": 200000, "seeds": 1})
    st, _, doc = d.json("POST", "/v1/fits", long)
    fid = doc["id"]
    deadline = time.time() + 60
    while time.time() < deadline and d.json("GET", "/v1/fits/" + fid)[2]["status"] != "running":
        time.sleep(0.2)
    time.sleep(1.5)
    st, _, c = d.json("POST", "/v1/fits/%s/cancel" % fid)
    doc = fs.wait_fit(d, fid, timeout=60)
    check("cancel a running PINN fit -> cancelled", st == 202 and doc["status"] == "cancelled", (st, c, doc))
    quick = pinn_request(dsid, pinn={"pretrain_epochs": 100, "adam_epochs": 6000, "lbfgs_iterations": 200, "seeds": 1})
    st, _, doc = d.json("POST", "/v1/fits", quick)
    fid = doc["id"]
    deadline = time.time() + 60
    while time.time() < deadline and d.json("GET", "/v1/fits/" + fid)[2].get("progress") is None:
        time.sleep(0.2)
    d.stop()
    d.start()
    doc = fs.wait_fit(d, fid, timeout=300)
    check("a PINN fit interrupted by the shutdown starts again and succeeds", doc["status"] == "succeeded"
          and doc["job"]["attempts"] >= 2, doc.get("job"))


def test_offline(d, data, work):
    spec = pinn_request(None, dataset=data)
    spec.pop("dataset_id")
    path, model = os.path.join(work, "fit.json"), os.path.join(work, "fit.model")
    with open(path, "w") as f:
        json.dump(spec, f)
    p = subprocess.run([BIN, "fit", path, "--model", model], capture_output=True, text=True, timeout=600)
    doc = json.loads(p.stdout or "{}")
    check("pendulumd fit (pinn) offline prints the document", p.returncode == 0 and doc.get("method") == "pinn"
          and doc["model_id"] is None and abs(doc["estimates"]["k1"]["value"] / fs.TRUTH["k1"] - 1) < 0.01, (p.returncode, p.stderr[-500:]))
    p = subprocess.run([BIN, "predict", "--model", model], input='{"t": [0, 1, 2]}', capture_output=True, text=True, timeout=60)
    check("pendulumd predict reads the fit's model file", p.returncode == 0 and "omega" in p.stdout, (p.returncode, p.stderr[-300:], p.stdout[:200]))


def main():
    work = tempfile.mkdtemp(prefix="pinnfit-")
    d = Daemon(BIN, work, name="pinnfit", args=["--workers", "1"]).start()
    try:
        data = fs.synthetic(d)
        st, _, ds = d.json("POST", "/v1/datasets", data)
        check("synthetic dataset stored", st == 201, (st, ds))
        for fn in (lambda: test_fit(d, ds["id"], data), lambda: test_bad(d, ds["id"]),
                   lambda: test_cancel_restart(d, ds["id"]), lambda: test_offline(d, data, work)):
            try:
                fn()
            except Exception as e:  # one failure, the rest still run
                import traceback
                check("section", False, traceback.format_exc() + repr(e))
    finally:
        d.stop()
    grad = subprocess.run(["/usr/bin/python3", os.path.join(HERE, "pinninv_grad.py"), BUILD], capture_output=True, text=True)
    print(grad.stdout, end="")
    g_pass = grad.stdout.count("\nok ") + grad.stdout.startswith("ok ")
    g_fail = grad.stdout.count("FAIL")
    ok = grad.returncode == 0
    print("%d passed, %d failed" % (passed + g_pass, failed + g_fail + (0 if ok or g_fail else 1)))
    return 0 if failed == 0 and ok else 1


if __name__ == "__main__":
    sys.exit(main())
