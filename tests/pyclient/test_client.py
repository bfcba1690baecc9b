"""tests/pyclient: client/python/pendulumd_client.py against a real daemon.

Run by run.sh as `python3 test_client.py BUILD_DIR`: starts two daemons on
free loopback ports (one open, one with a bearer token) with their own
SQLite files in a temporary folder, and exercises every method of the
client, its errors and its helpers. Prints "N passed, N failed" last.
"""
import io
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "client", "python"))
sys.path.insert(0, HERE)

import pendulumd_client as pc  # noqa: E402
from daemon import Daemon, free_port  # noqa: E402

BUILD = None
TOKEN = "pyclient-test-token-0123456789"
SIM = {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 2], "n_points": 101}
TINY = {"network": {"hidden_layers": 2, "width": 16},
        "training": {"pretrain_epochs": 300, "physics_epochs": 300, "lbfgs_iterations": 50,
                     "n_collocation": 100, "windows": 1}}
LONG = dict(TINY, training=dict(TINY["training"], pretrain_epochs=10 ** 6))


def have(module):
    try:
        __import__(module)
        return True
    except ImportError:
        return False


class DaemonCase(unittest.TestCase):
    token = None

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="pyclient-")
        cls.daemon = Daemon(BUILD, cls.tmp.name, token=cls.token).start()
        cls.c = pc.Client(cls.daemon.url, token=cls.token)

    @classmethod
    def tearDownClass(cls):
        cls.daemon.stop()
        cls.tmp.cleanup()

    def wait_timing_out(self, job_id, timeout):
        """What wait(progress=True) writes on stderr until its timeout."""
        err = io.StringIO()
        old, sys.stderr = sys.stderr, err
        try:
            with self.assertRaises(TimeoutError):
                self.c.wait(job_id, progress=True, interval=0.05, timeout=timeout)
        finally:
            sys.stderr = old
        return err.getvalue()


class Simulations(DaemonCase):
    def test_health(self):
        self.assertEqual(self.c.health(), {"status": "ok"})
        self.assertEqual(self.c.ready()["status"], "ready")

    def test_simulate_result_is_plain_dict_of_lists(self):
        r = self.c.simulate(SIM)
        self.assertIsInstance(r, dict)
        self.assertIsInstance(r, pc.Result)
        self.assertEqual(r["status"], "success")
        self.assertEqual(len(r["t"]), 101)
        self.assertEqual(sorted(r["y"]), ["omega", "theta", "v", "x"])
        self.assertIsInstance(r["y"]["x"], list)
        self.assertEqual(r["y"]["theta"][0], 1.0)
        self.assertLess(r["energy"]["max_rel_drift"], 1e-6)

    def test_summary_get_csv(self):
        r = self.c.simulate(SIM, fields="summary")
        self.assertNotIn("t", r)
        g = self.c.get_simulation(r["id"])
        self.assertEqual(len(g["y"]["omega"]), 101)
        self.assertNotIn("y", self.c.get_simulation(r["id"], fields="summary"))
        csv = self.c.get_simulation(r["id"], format="csv")
        self.assertIsInstance(csv, str)
        self.assertEqual(len(csv.strip().splitlines()), 102)
        self.assertIn("theta", csv.splitlines()[0])

    def test_list_pagination_and_delete(self):
        ids = [self.c.simulate(dict(SIM, y0=[0.01 * i, 0.1, 0, 0]), fields="summary")["id"] for i in range(3)]
        page = self.c.simulations(limit=2)
        self.assertEqual(len(page["items"]), 2)
        self.assertTrue(page["next_cursor"])
        self.assertEqual(page["items"][0]["id"], ids[-1])      # newest first
        nxt = self.c.simulations(limit=2, cursor=page["next_cursor"])
        self.assertNotIn(nxt["items"][0]["id"], [s["id"] for s in page["items"]])
        every = [s["id"] for s in self.c.iter_simulations(limit=2)]
        self.assertEqual(len(every), len(set(every)))
        for i in ids:
            self.assertIn(i, every)
        self.c.delete_simulation(ids[0])
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.get_simulation(ids[0])
        self.assertEqual(e.exception.status, 404)
        self.assertIn("Not Found", str(e.exception))

    def test_invalid_spec_names_each_field(self):
        bad = {"params": {"M": -1}, "y0": [0.3, 1.0, 0], "t_span": [0, 2], "n_points": 0}
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.simulate(bad)
        err = e.exception
        self.assertEqual(err.status, 422)
        self.assertEqual(err.title, "Unprocessable Content")
        self.assertEqual(set(err.fields), {"params.M", "y0", "n_points"})
        self.assertEqual(err.problem["status"], 422)
        text = str(err)
        self.assertTrue(text.startswith("Unprocessable Content (422)"), text)
        for field in ("params.M", "y0", "n_points"):
            self.assertIn(field, text)
        self.assertIn(err.fields["n_points"], text)
        self.assertEqual(len(text.splitlines()), 4, text)
        for msg in err.fields.values():              # each once (the detail repeats the first)
            self.assertEqual(text.count(msg), 1, text)

    def test_unknown_field(self):
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.simulate(dict(SIM, tspan=[0, 1]))
        self.assertIn("tspan", str(e.exception))

    def test_unreachable(self):
        c = pc.Client("http://127.0.0.1:%d" % free_port(), timeout=2)
        with self.assertRaises(pc.PendulumdError) as e:
            c.health()
        self.assertEqual(e.exception.status, 0)
        self.assertIn("Cannot reach pendulumd", str(e.exception))

    def test_default_url_from_environment(self):
        os.environ["PENDULUMD_URL"] = self.daemon.url + "/"
        try:
            self.assertEqual(pc.Client().health()["status"], "ok")
        finally:
            del os.environ["PENDULUMD_URL"]

    @unittest.skipUnless(have("numpy"), "numpy not installed")
    def test_to_numpy(self):
        a = self.c.simulate(SIM).to_numpy()
        self.assertEqual(sorted(a), ["energy", "omega", "t", "theta", "v", "x"])
        self.assertEqual(a["x"].shape, (101,))
        self.assertEqual(a["x"].dtype.kind, "f")

    def test_to_pandas_or_clear_message(self):
        r = self.c.simulate(SIM)
        if have("pandas"):
            df = r.to_pandas()
            self.assertEqual(list(df.columns), ["x", "theta", "v", "omega", "energy"])
            self.assertEqual(df.index.name, "t")
        else:
            with self.assertRaises(ImportError) as e:
                r.to_pandas()
            self.assertIn("needs pandas, which is not installed", str(e.exception))

    def test_summary_has_no_series(self):
        with self.assertRaises(ValueError):
            pc._columns(self.c.simulate(SIM, fields="summary"))


class Models(DaemonCase):
    def test_train_wait_and_results(self):
        sim = self.c.simulate(SIM, fields="summary")
        m = self.c.train(dict(TINY, simulation_id=sim["id"], name="pyclient-tiny"))
        self.assertIn(m["status"], ("queued", "running"))
        seen = []
        done = self.c.wait(m["id"], progress=seen.append, interval=0.05, timeout=120)
        self.assertEqual(done["status"], "succeeded")
        self.assertTrue(seen and seen[-1]["status"] == "succeeded")
        self.assertEqual(self.c.model("pyclient-tiny")["id"], m["id"])      # by name
        self.assertIn(m["id"], [x["id"] for x in self.c.models(status="succeeded")["items"]])
        self.assertIn(m["id"], [x["id"] for x in self.c.iter_models(limit=1)])

        h = self.c.history(m["id"])
        self.assertEqual(h["status"], "succeeded")
        for col in ("epoch", "phase", "loss"):
            self.assertEqual(len(h["columns"][col]), h["n"])

        p = self.c.predict(m["id"], {"t_span": [0, 2], "n_points": 11})
        self.assertEqual(p["n_points"], 11)
        self.assertEqual(len(p["y"]["theta"]), 11)
        p2 = self.c.predict(m["id"], {"t": [0.0, 0.5]})
        self.assertEqual(p2["t"], [0.0, 0.5])
        self.assertEqual((p2["span"], p2["partial"]), ([0, 2], False))
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.predict(m["id"], {"t": [0.5, 3.0]})
        self.assertEqual(e.exception.status, 422)
        self.assertIn("t", [f["field"] for f in e.exception.errors])
        p3 = self.c.predict(m["id"], {"t": [0.5, 3.0]}, extrapolate=True)
        self.assertEqual(p3["extrapolated"], [False, True])
        text = self.c.predict(m["id"], {"t": [0.5, 3.0]}, extrapolate=True, format="csv")
        self.assertEqual(text.splitlines()[0], "t,x,theta,v,omega,extrapolated")
        self.assertTrue(text.splitlines()[2].endswith(",true"))

        cmp = self.c.compare(m["id"], n_points=21)
        self.assertEqual(len(cmp["abs_error"]["x"]), 21)
        self.assertEqual(sorted(cmp["metrics"]["theta"]), ["mae", "max_abs", "rel_l2", "rmse"])

        if have("numpy"):
            a = cmp.to_numpy()
            self.assertIn("theta_pinn", a)
            self.assertLess(float(a["theta_abs_error"].max()), 0.5)
            hn = h.to_numpy()
            self.assertEqual(hn["phase"].dtype.kind, "U")

        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "m.pnd")
            blob = self.c.export_model(m["id"], path)
            self.assertGreater(len(blob), 100)
            with open(path, "rb") as f:
                self.assertEqual(f.read(), blob)
            imported = self.c.import_model(path, name="pyclient-imported")
            self.assertEqual(imported["status"], "succeeded")
            again = self.c.import_model(blob)
            self.assertNotEqual(again["id"], imported["id"])
        q = self.c.predict("pyclient-imported", {"t": [0.5]})
        self.assertEqual(q["y"], self.c.predict(m["id"], {"t": [0.5]})["y"])

        # a simulation with models needs cascade
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.delete_simulation(sim["id"])
        self.assertEqual(e.exception.status, 409)
        self.assertIn("cascade", str(e.exception))
        self.c.delete_simulation(sim["id"], cascade=True)
        with self.assertRaises(pc.PendulumdError):
            self.c.model(m["id"])

    def test_cancel_and_wait_raises(self):
        m = self.c.train(dict(LONG, simulation=SIM))
        self.c.cancel(m["id"])
        with self.assertRaises(pc.JobFailed) as e:
            self.c.wait(m["id"], interval=0.05, timeout=60)
        self.assertEqual(e.exception.model["status"], "cancelled")
        self.assertIn("cancelled", str(e.exception))
        self.assertIsInstance(e.exception, pc.PendulumdError)

    def test_wait_timeout_and_progress_line(self):
        m = self.c.train(dict(LONG, simulation=SIM))
        err = self.wait_timing_out(m["id"], 0.3)
        self.assertIn(m["id"], err)
        self.assertIn("epoch", err)
        self.c.delete_model(m["id"])
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.model(m["id"])
        self.assertEqual(e.exception.status, 404)

    def test_invalid_training_and_predict_errors(self):
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.train({"network": {"width": 16}})
        self.assertEqual(e.exception.status, 422)
        self.assertIn("simulation", e.exception.fields)
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.predict("no-such-model", {"t": [0.0]})
        self.assertEqual(e.exception.status, 404)
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.import_model(b"not a model file")
        self.assertIn(e.exception.status, (400, 422))


class Queue(DaemonCase):
    """A daemon without workers: every job stays queued, nothing trains."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="pyclient-")
        cls.daemon = Daemon(BUILD, cls.tmp.name, args=["--workers", "0"]).start()
        cls.c = pc.Client(cls.daemon.url)

    def test_jobs_iter_jobs_and_queue_place(self):
        m = self.c.train(dict(TINY, simulation=SIM, name="py-queued"))
        w = self.c.sweep({"base": {"y0": [0, 0.1, 0, 0], "t_span": [0, 1], "n_points": 11},
                          "vary": {"params.k1": [3, 5]}, "async": True})
        page = self.c.jobs()
        self.assertEqual([(i["kind"], i["id"], i["name"], i["queue_position"]) for i in page["items"]],
                         [("sweep", w["id"], None, 1), ("model", m["id"], "py-queued", 2)])
        self.assertIsNone(page["next_cursor"])
        self.assertTrue(all(i["estimated_start"] is None for i in page["items"]))  # no workers
        first = self.c.jobs(limit=1)
        self.assertEqual([i["id"] for i in first["items"]], [w["id"]])
        self.assertEqual([i["id"] for i in self.c.jobs(limit=1, cursor=first["next_cursor"])["items"]], [m["id"]])
        self.assertEqual([i["id"] for i in self.c.iter_jobs(limit=1)], [w["id"], m["id"]])
        self.assertEqual(self.c.model("py-queued")["queue_position"], 2)
        self.assertIn("queued    position 2", self.wait_timing_out(m["id"], 0.2))


class TokenAuth(DaemonCase):
    token = TOKEN

    def test_token(self):
        self.assertEqual(self.c.simulate(SIM, fields="summary")["status"], "success")
        anon = pc.Client(self.daemon.url)
        self.assertEqual(anon.health()["status"], "ok")          # /healthz is open
        with self.assertRaises(pc.PendulumdError) as e:
            anon.simulations()
        self.assertEqual(e.exception.status, 401)
        self.assertIn("Unauthorized", str(e.exception))
        self.assertIn("bearer token", str(e.exception))
        with self.assertRaises(pc.PendulumdError) as e:
            pc.Client(self.daemon.url, token="wrong-token-wrong-token").models()
        self.assertEqual(e.exception.status, 401)

    def test_token_from_environment(self):
        os.environ["PENDULUMD_TOKEN"] = TOKEN
        try:
            self.assertIn("items", pc.Client(self.daemon.url).models())
        finally:
            del os.environ["PENDULUMD_TOKEN"]


class Offline(unittest.TestCase):
    def test_error_text_without_fields(self):
        e = pc.PendulumdError(409, {"title": "Conflict", "status": 409, "detail": "model not trained"})
        self.assertEqual(str(e), "Conflict (409): model not trained")

    def test_oip_error_document(self):
        e = pc.PendulumdError(404, {"error": "no such model"})
        self.assertEqual(str(e), "HTTP 404 (404): no such model")

    def test_each_field_message_once(self):
        e = pc.PendulumdError(422, {"title": "Unprocessable Content", "status": 422,
                                    "detail": "1 invalid field: unknown field params.k",
                                    "errors": [{"field": "params.k", "message": "unknown field params.k"}]})
        self.assertEqual(str(e), "Unprocessable Content (422): 1 invalid field\n  - unknown field params.k")
        self.assertEqual(e.detail, "1 invalid field: unknown field params.k")   # the document as sent

    def test_short_field_name_still_prefixed(self):
        e = pc.PendulumdError(422, {"title": "Unprocessable Content", "detail": "1 invalid field",
                                    "errors": [{"field": "t", "message": "must be sorted"}]})
        self.assertIn("  - t: must be sorted", str(e))

    def test_field_prefix_added_when_missing(self):
        e = pc.PendulumdError(422, {"title": "Unprocessable Content", "detail": "1 invalid field",
                                    "errors": [{"field": "y0", "message": "must have 4 numbers"}]})
        self.assertIn("  - y0: must have 4 numbers", str(e))

    @unittest.skipUnless(have("venv") and have("ensurepip") and have("setuptools"), "no venv/setuptools")
    def test_pip_installable(self):
        """pip install from a copy of the folder (offline: no build isolation)."""
        import shutil
        import subprocess
        with tempfile.TemporaryDirectory() as tmp:
            src = os.path.join(tmp, "src")
            shutil.copytree(os.path.join(ROOT, "client", "python"), src,
                            ignore=shutil.ignore_patterns("__pycache__", "build", "*.egg-info"))
            env = os.path.join(tmp, "venv")
            subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", env], check=True)
            py = os.path.join(env, "bin", "python")
            r = subprocess.run([py, "-m", "pip", "install", "--quiet", "--no-build-isolation", "--no-deps",
                                "--no-index", src], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            r = subprocess.run([py, "-c", "import pendulumd_client as p; print(p.__file__, p.Client)"],
                               capture_output=True, text=True, cwd=tmp)
            self.assertIn("site-packages", r.stdout, r.stderr)

    @unittest.skipIf(have("numpy"), "numpy is installed")
    def test_numpy_missing_message(self):
        with self.assertRaises(ImportError) as e:
            pc.Result({"t": [0.0], "y": {k: [0.0] for k in pc.STATE}}).to_numpy()
        self.assertIn("needs numpy", str(e.exception))


SWEEP = {"base": {"y0": [0, 0.1, 0, 0], "t_span": [0, 1], "n_points": 11},
         "vary": {"y0.theta": [0.1, 0.2, 0.3], "params.k1": [3, 5]}}


class Experiments(DaemonCase):
    """Sweeps, versions, aliases, tags, comparisons and list filters."""

    def test_sweep_columns_csv_and_runs(self):
        sw = self.c.sweep(SWEEP)
        self.assertIsInstance(sw, pc.Result)
        self.assertEqual((sw["status"], sw["n_runs"]), ("succeeded", 6))
        cols = sw["columns"]
        self.assertEqual(cols["params.k1"], [3.0, 5.0] * 3)
        self.assertTrue(all(len(v) == 6 for v in cols.values()))
        self.assertEqual(pc._columns(sw), cols)                 # what to_numpy / to_pandas take
        if have("numpy"):
            a = sw.to_numpy()
            self.assertEqual(a["final.theta"].shape, (6,))
            self.assertEqual(a["status"].dtype.kind, "U")
        if have("pandas"):
            self.assertEqual(sw.to_pandas().shape[0], 6)
        csv = self.c.get_sweep(sw["id"], format="csv")
        self.assertTrue(csv.startswith("y0.theta,params.k1,status,"))
        self.assertEqual(len(csv.strip().splitlines()), 7)
        self.assertEqual(self.c.get_sweep(sw["id"])["columns"], cols)
        run = self.c.sweep_run(sw["id"], 3)
        self.assertEqual(run["values"], {"y0.theta": 0.2, "params.k1": 5.0})
        self.assertEqual(run["y"]["theta"][-1], cols["final.theta"][3])

    def test_sweep_job_wait_cancel_delete(self):
        done = self.c.sweep(dict(SWEEP, **{"async": True}), wait=True, interval=0.05, timeout=60)
        self.assertEqual(done["status"], "succeeded")
        self.assertEqual(len(done["columns"]["status"]), 6)
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.cancel_sweep(done["id"])
        self.assertEqual(e.exception.status, 409)
        self.c.delete_sweep(done["id"])
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.get_sweep(done["id"])
        self.assertEqual(e.exception.status, 404)

    def test_tags_notes_and_filters(self):
        a, b = self.c.sweep(SWEEP), self.c.sweep(SWEEP)
        doc = self.c.patch(a["id"], tags=["map", "k1"], notes="first")
        self.assertEqual((doc["tags"], doc["notes"]), (["map", "k1"], "first"))
        self.assertIn("columns", doc)                            # the GET document
        doc = self.c.tag(a["id"], add=["final"], remove="k1")
        self.assertEqual((doc["tags"], doc["notes"]), (["map", "final"], "first"))
        self.assertIsNone(self.c.patch(a["id"], notes=None)["notes"])
        self.c.tag(b["id"], add="map")
        both = [w["id"] for w in self.c.sweeps(tag="map")["items"]]
        self.assertEqual(both, [b["id"], a["id"]])
        self.assertEqual([w["id"] for w in self.c.sweeps(tag=["map", "final"], status="succeeded")["items"]], [a["id"]])
        self.assertEqual([w["id"] for w in self.c.iter_sweeps(limit=1, tag="map")], [b["id"], a["id"]])
        self.assertEqual(self.c.sweeps(tag="map", created_before="2000-01-01")["items"], [])
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.sweeps(name_prefix="x")
        self.assertIn("name_prefix", e.exception.fields)
        with self.assertRaises(TypeError):
            self.c.sweeps(colour="red")
        sim = self.c.simulate(SIM, fields="summary")
        self.assertEqual(self.c.tag(sim["id"], add="py-sim")["tags"], ["py-sim"])
        self.assertEqual([s["id"] for s in self.c.simulations(tag="py-sim")["items"]], [sim["id"]])
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.patch(sim["id"], tags=["not ok"])
        self.assertEqual(e.exception.status, 422)

    def test_versions_aliases_compare(self):
        sim = self.c.simulate(SIM, fields="summary")
        v1 = self.c.wait(self.c.train(dict(TINY, simulation_id=sim["id"], name="py-exp"))["id"],
                         interval=0.05, timeout=120)
        tiny = dict(TINY, simulation_id=sim["id"], training=dict(TINY["training"], pretrain_epochs=100))
        v2 = self.c.train_version("py-exp", tiny, init_from="py-exp@1")
        self.assertEqual((v2["name"], v2["version"]), ("py-exp", 2))
        v2 = self.c.wait(v2["id"], interval=0.05, timeout=120)
        self.assertEqual(v2["init_from"]["model_id"], v1["id"])
        vs = self.c.versions("py-exp")
        self.assertEqual([v["version"] for v in vs["items"]], [2, 1])
        self.assertIn("init_from", [ch["field"] for ch in vs["items"][0]["changes"]])
        al = self.c.set_alias("py-exp", "production", 1)
        self.assertEqual((al["version"], al["model_id"]), (1, v1["id"]))
        self.assertEqual([x["alias"] for x in self.c.aliases("py-exp")["items"]], ["production"])
        self.assertEqual(self.c.predict("py-exp@production", {"t": [0.5]})["y"],
                         self.c.predict("py-exp@1", {"t": [0.5]})["y"])
        self.c.delete_alias("py-exp", "production")
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.model("py-exp@production")
        self.assertEqual(e.exception.status, 404)
        self.c.tag("py-exp@2", add=["warm", "lr=1e-3"])
        self.assertEqual([(m["name"], m["version"]) for m in self.c.models(tag=["warm", "lr=1e-3"], status="succeeded")["items"]],
                         [("py-exp", 2)])
        self.assertEqual({m["name"] for m in self.c.models(name_prefix="py-ex")["items"]}, {"py-exp"})
        cmp = self.c.compare(["py-exp@1", "py-exp@2"], n_points=21)
        self.assertEqual([r["version"] for r in cmp["table"]], [1, 2])
        self.assertEqual(len(cmp["t"]), 21)
        csv = self.c.compare(["py-exp@1", "py-exp@2"], format="csv")
        self.assertTrue(csv.startswith("model_id,name,version,component,"))
        self.assertEqual(len(csv.strip().splitlines()), 9)
        against = self.c.compare("py-exp", against=sim["id"])
        self.assertEqual((against["against"], len(against["table"])), (sim["id"], 1))
        self.assertIn("abs_error", self.c.compare("py-exp@2", n_points=11))   # one model: GET .../compare
        # a deleted newest version's number is not handed out again
        self.c.delete_model("py-exp@2")
        v3 = self.c.train_version("py-exp", tiny)
        self.assertEqual(v3["version"], 3)
        self.c.wait(v3["id"], interval=0.05, timeout=120)


TRUTH = {"M": 1.3, "m": 0.4, "k1": 3.0, "k2": 5.1, "l": 1.0, "g": 9.81, "c_x": 0.05, "c_theta": 0.03}
Y0 = {"x": 0.1, "theta": 0.55, "v": 0.0, "omega": 0.0}
FREE = {"k1": 3.0, "l": 1.0, "c_x": 0.05, "c_theta": 0.03, "y0.x": 0.1, "y0.theta": 0.55}


class MeasuredData(DaemonCase):
    """Datasets, fits and the generic wait, on a noisy run made here: the
    daemon's own simulation is the truth, the standard library's random
    adds noise of known sigma (no NumPy needed)."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        import random
        rng = random.Random(5)
        t = [0.0] + sorted(rng.uniform(0.01, 8.0) for _ in range(199))
        sim = cls.c.simulate({"params": TRUTH, "y0": Y0, "t_span": [0, t[-1]], "t_eval": t,
                              "method": "dop853", "rtol": 1e-11, "atol": 1e-13})
        cls.t = t
        cls.x = [v + rng.gauss(0, 0.001) for v in sim["y"]["x"]]
        cls.theta = [v + rng.gauss(0, 0.002) for v in sim["y"]["theta"]]
        cls.x[7] = float("nan")  # a missing sample
        cls.x[8] = None  # and another

    def request(self, ds_id, **kw):
        body = {"dataset_id": ds_id, "params": {"M": 1.3, "m": 0.4, "k2": 5.1, "g": 9.81}, "y0": Y0,
                "free": list(FREE), "initial": {"k1": 2.9, "l": 1.05, "c_x": 0.04, "c_theta": 0.025},
                "bounds": {"l": [0.1, 5]}}
        body.update(kw)
        return body

    def upload(self, **kw):
        return self.c.upload_dataset(self.t, {"x": self.x, "theta": self.theta},
                                     sigma={"x": 0.001, "theta": 0.002}, **kw)

    def test_upload_from_lists_with_missing_samples(self):
        ds = self.upload(name="lists", notes="made by tests/pyclient")
        self.assertTrue(ds["id"].startswith("ds_"))
        self.assertEqual((ds["n_points"], ds["columns"], ds["name"]), (200, ["x", "theta"], "lists"))
        full = self.c.dataset(ds["id"])
        self.assertIsInstance(full, pc.Result)
        self.assertEqual(full["y"]["x"][7:9], [None, None])
        self.assertEqual(full["missing"]["x"], 2)
        self.assertEqual(full["y"]["theta"], self.theta)
        if have("numpy"):
            cols = full.to_numpy()
            self.assertEqual(sorted(cols), ["t", "theta", "x"])
            self.assertTrue(cols["x"][7] != cols["x"][7])  # NaN where missing

    @unittest.skipUnless(have("numpy"), "numpy is not installed")
    def test_upload_from_numpy_arrays(self):
        import numpy as np
        ds = self.c.upload_dataset(np.array(self.t), {"theta": np.array(self.theta)})
        self.assertEqual(self.c.dataset(ds["id"])["y"]["theta"], self.theta)

    def test_upload_from_dict_csv_and_json_files(self):
        ds = self.c.upload_dataset({"t": [0, 0.1, 0.2], "y": {"v": [1, None, 2]}}, name="dict")
        self.assertEqual((ds["name"], ds["columns"]), ("dict", ["v"]))
        csv = self.c.dataset(ds["id"], format="csv")
        self.assertEqual(csv.splitlines()[0], "t,v")
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "run.csv")
            with open(path, "w") as f:
                f.write("t,x,theta\n0,0.1,0.5\n0.1,,0.49\n0.2,0.08,0.47\n")
            ds = self.c.upload_dataset(path, sigma={"theta": 0.002}, name="csv")
            self.assertEqual((ds["n_points"], ds["sigma"], ds["name"]), (3, {"theta": 0.002}, "csv"))
            with self.assertRaises(ValueError):
                self.c.upload_dataset(path, notes="no")
            jpath = os.path.join(tmp, "run.json")
            with open(jpath, "w") as f:
                f.write('{"name": "file", "t": [0, 1], "y": {"omega": [0, 0.5]}}')
            ds = self.c.upload_dataset(jpath, name="renamed")
            self.assertEqual((ds["name"], ds["columns"]), ("renamed", ["omega"]))
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.upload_dataset([0, 0.2, 0.1], {"x": [1, 2, 3]})
        self.assertEqual(e.exception.status, 422)
        self.assertIn("t[2]", e.exception.fields)

    def test_fit_wait_recovers_the_truth(self):
        ds = self.upload()
        doc = self.c.fit(self.request(ds["id"]))
        self.assertTrue(doc["id"].startswith("fit_"))
        seen = []
        res = self.c.wait(doc["id"], progress=seen.append, interval=0.1, timeout=120)
        self.assertEqual(res["status"], "succeeded")
        self.assertTrue(seen and seen[-1]["status"] == "succeeded")
        for k, v in FREE.items():
            e = res["estimates"][k]
            self.assertLess(abs(e["value"] - v), 3 * e["stderr"], (k, e))
        got = self.c.get_fit(doc["id"], residuals=True)
        self.assertIn("residuals", got)
        self.assertTrue(self.c.get_simulation(got["simulation_id"], fields="summary")["id"].startswith("sim_"))
        again = self.c.fit(self.request(ds["id"]), wait=True, timeout=120)
        self.assertEqual(again["estimates"]["k1"]["value"], res["estimates"]["k1"]["value"])
        self.assertIn(doc["id"], [f["id"] for f in self.c.fits(limit=100)["items"]])

    def test_failed_fit_raises_job_failed(self):
        ds = self.upload()
        with self.assertRaises(pc.JobFailed) as e:
            self.c.fit(self.request(ds["id"], max_iter=1), wait=True, timeout=120)
        self.assertEqual(e.exception.job["status"], "failed")
        self.assertIn("fit fit_", str(e.exception))

    def test_bad_fit_names_the_field_and_delete_cascades(self):
        ds = self.upload()
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.fit(self.request(ds["id"], free=["k1", "k2"], initial={}))
        self.assertIn("free", e.exception.fields)
        self.c.fit(self.request(ds["id"]), wait=True, timeout=120)
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.delete_dataset(ds["id"])
        self.assertEqual(e.exception.status, 409)
        self.c.delete_dataset(ds["id"], cascade=True)
        with self.assertRaises(pc.PendulumdError) as e:
            self.c.dataset(ds["id"])
        self.assertEqual(e.exception.status, 404)
        self.assertNotIn(ds["id"], [d["id"] for d in self.c.iter_datasets(limit=2)])

    def test_simulate_passes_sensitivities_and_events_through(self):
        r = self.c.simulate(SIM, sensitivities=["k1", "y0.theta"])
        self.assertEqual(list(r["sensitivities"]), ["k1", "y0.theta"])
        self.assertEqual(r["sensitivities"]["y0.theta"]["theta"][0], 1.0)
        self.assertNotIn("sensitivities", SIM)  # the caller's spec is left alone
        events = [{"name": "theta_up", "variable": "theta", "value": 0, "direction": 1, "terminal": False}]
        r = self.c.simulate(SIM, events=events)
        self.assertIn("theta_up", r["events"])
        self.assertEqual(len(r["events"]["theta_up"]["t"]), len(r["events"]["theta_up"]["y"]["x"]))
        self.assertEqual(r["spec"]["events"][0]["name"], "theta_up")
        stop = [{"name": "theta_down", "variable": "theta", "direction": -1, "terminal": True}]
        r = self.c.simulate(SIM, events=stop, sensitivities=["l"])
        self.assertEqual((r["status"], r.get("stop_event")), ("event", "theta_down"))
        self.assertLess(r["n_points"], 101)
        self.assertEqual(len(r["sensitivities"]["l"]["x"]), r["n_points"])


def main():
    global BUILD
    BUILD = sys.argv[1] if len(sys.argv) > 1 else "build"
    suite = unittest.defaultTestLoader.loadTestsFromModule(sys.modules[__name__])
    result = unittest.TextTestRunner(verbosity=2, stream=sys.stdout).run(suite)
    failed = len(result.failures) + len(result.errors)
    passed = result.testsRun - failed - len(result.skipped)
    print("%d passed, %d failed" % (passed, failed))
    return 1 if failed or not result.wasSuccessful() else 0


if __name__ == "__main__":
    sys.exit(main())
