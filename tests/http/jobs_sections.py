"""jobs_sections.py: the daemon suite's sections for the job queue
(GET /v1/jobs, the place and estimated start of a queued job, one
--max-queued-jobs over trainings, fits and sweeps, the queue depth
metrics), a model's updated_at during training and the history's global
epoch; run by suite.py with its start() and check().
"""
import time

SIM = {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 2], "n_points": 50}
TINY = {"preset": "accurate", "network": {"hidden_layers": 1, "width": 8},
        "training": {"pretrain_epochs": 20, "physics_epochs": 20, "lbfgs_iterations": 5,
                     "n_collocation": 32, "windows": 1}}
Y0 = {"x": 0.3, "theta": 1.0, "v": 0, "omega": 0}
SWEEP = {"base": {"y0": Y0, "t_span": [0, 2], "n_points": 20}, "vary": {"params.k1": [1, 2, 3]}}


def is_problem(h, doc, status):
    return (h.get("content-type", "").startswith("application/problem+json") and isinstance(doc, dict)
            and doc.get("status") == status and "detail" in doc)


def test_queue_of_every_kind(start, check):
    d = start("jobs-queue", args=["--workers", "0", "--max-queued-jobs", "3"])
    st, _, m = d.json("POST", "/v1/models", dict(TINY, simulation=SIM))
    st2, _, ds = d.json("POST", "/v1/datasets", {"t": [0, 0.5, 1, 1.5], "y": {"x": [0.3, 0.2, 0.1, 0.0]}})
    st3, _, w = d.json("POST", "/v1/sweeps", dict(SWEEP, **{"async": True}))
    st4, _, f = d.json("POST", "/v1/fits", {"dataset_id": ds["id"], "free": ["k1"], "y0": Y0})
    check("a training, a queued sweep and a fit: 202 each", (st, st2, st3, st4) == (202, 201, 202, 202),
          (st, st2, st3, st4))
    st, _, doc = d.json("GET", "/v1/jobs")
    items = doc.get("items", [])
    check("GET /v1/jobs lists them in the order workers take them: fit, sweep, training",
          st == 200 and [(i["kind"], i["id"], i["queue_position"]) for i in items]
          == [("fit", f["id"], 1), ("sweep", w["id"], 2), ("model", m["id"], 3)], (st, doc))
    check("each entry: state queued, href, planned work, no start yet; no estimate without workers",
          all(i["state"] == "queued" and i["href"].endswith(i["id"]) and i["started_at"] is None
              and i["estimated_start"] is None and i["estimated_start_in_s"] is None for i in items)
          and [i["work"] for i in items] == [1, 3, 45], items)
    text = d.request("GET", "/metrics", auth=False)[2].decode()
    check("metrics: pendulumd_queue_depth counts every queued kind as --max-queued-jobs does, and by kind",
          "\npendulumd_queue_depth 3\n" in text and 'pendulumd_queue_depth_by_kind{kind="model"} 1' in text
          and 'pendulumd_queue_depth_by_kind{kind="fit"} 1' in text
          and 'pendulumd_queue_depth_by_kind{kind="sweep"} 1' in text,
          [ln for ln in text.splitlines() if "queue_depth" in ln])
    # each was next when it was created: a fit goes before a queued sweep,
    # a sweep before a queued training, so places move back too
    check("the queued documents carry their place: when created, and now",
          (m["queue_position"], w["queue_position"], f["queue_position"]) == (1, 1, 1)
          and d.json("GET", "/v1/models/" + m["id"])[2]["queue_position"] == 3
          and d.json("GET", "/v1/sweeps/" + w["id"])[2]["queue_position"] == 2, (m, w, f))
    st, _, p1 = d.json("GET", "/v1/jobs?limit=2")
    st2, _, p2 = d.json("GET", "/v1/jobs?limit=2&cursor=" + str(p1.get("next_cursor")))
    check("paginated like other lists (limit, next_cursor)",
          st == 200 and st2 == 200 and len(p1["items"]) == 2 and p1["next_cursor"]
          and [i["id"] for i in p1["items"] + p2["items"]] == [i["id"] for i in items] and p2["next_cursor"] is None,
          (p1, p2))
    st, _, doc = d.json("GET", "/v1/jobs?limit=0")
    check("a bad limit: 422 naming limit", st == 422 and doc["errors"][0]["field"] == "limit", (st, doc))
    for what, path, body in (("training", "/v1/models", dict(TINY, simulation=SIM)),
                             ("fit", "/v1/fits", {"dataset_id": ds["id"], "free": ["k1"], "y0": Y0}),
                             ("queued sweep", "/v1/sweeps", dict(SWEEP, **{"async": True}))):
        st, h, doc = d.json("POST", path, body)
        check("--max-queued-jobs 3 reached: a %s is refused, 429 with Retry-After" % what,
              st == 429 and is_problem(h, doc, 429) and h.get("retry-after", "").isdigit()
              and "--max-queued-jobs" in doc["detail"], (st, h, doc))
    st, _, doc = d.json("POST", "/v1/sweeps", SWEEP)
    check("a sweep answered at once is no job: 201 all the same", st == 201, (st, doc))
    st, _, _ = d.json("POST", "/v1/fits/%s/cancel" % f["id"])
    st2, _, doc = d.json("POST", "/v1/sweeps", dict(SWEEP, **{"async": True}))
    check("cancelling the fit makes room (202)", st == 202 and st2 == 202, (st, st2, doc))
    st, _, doc = d.json("GET", "/v1/jobs")
    check("the cancelled fit left the queue; the others moved up",
          [(i["kind"], i["queue_position"]) for i in doc["items"]] == [("sweep", 1), ("sweep", 2), ("model", 3)],
          doc)
    d.stop()


def test_queue_estimates_while_training(start, check):
    d = start("jobs-eta", args=["--workers", "1"])
    long_spec = dict(TINY, simulation=SIM, network={"hidden_layers": 2, "width": 32},
                     training=dict(TINY["training"], pretrain_epochs=200000))
    st, _, a = d.json("POST", "/v1/models", long_spec)
    st2, _, b = d.json("POST", "/v1/models", dict(TINY, simulation=SIM, training=dict(TINY["training"], windows=2)))
    check("a long training and a small one queued", (st, st2) == (202, 202), (st, st2))
    first = d.json("GET", "/v1/models/" + a["id"])[2]
    deadline, items = time.time() + 20, []
    while time.time() < deadline:
        st, _, doc = d.json("GET", "/v1/jobs")
        items = doc.get("items", [])
        if len(items) == 2 and items[0]["state"] == "running" and items[1]["estimated_start_in_s"] is not None:
            break
        time.sleep(0.2)
    run, queued = (items + [{}, {}])[:2]
    check("running first: no place, its progress and started_at",
          run.get("id") == a["id"] and run.get("queue_position") is None and run.get("started_at")
          and (run.get("progress") or {}).get("epoch", 0) > 0, run)
    check("the queued one: place 1, an estimated start (seconds and RFC 3339) from the running job's rate",
          queued.get("id") == b["id"] and queued.get("queue_position") == 1
          and queued.get("estimated_start_in_s", -1) >= 0 and str(queued.get("estimated_start")).endswith("Z"), queued)
    doc = d.json("GET", "/v1/models/" + b["id"])[2]
    check("the queued model's document says the same", doc["queue_position"] == 1
          and doc["estimated_start"] is not None, doc)
    time.sleep(1.2)  # progress is written at most once a second
    now = d.json("GET", "/v1/models/" + a["id"])[2]
    listed = [m for m in d.json("GET", "/v1/models")[2]["items"] if m["id"] == a["id"]]
    check("updated_at moves while the model trains (progress writes)",
          now["status"] == "running" and now["updated_at"] > first["updated_at"] > "", (first["updated_at"], now))
    check("and the list shows it", listed and listed[0]["updated_at"] >= now["updated_at"], listed)
    st, _, _ = d.json("POST", "/v1/models/%s/cancel" % a["id"])
    doc = d.wait_done("/v1/models/" + b["id"], 60)
    check("after the cancel the queued one runs and succeeds", doc["status"] == "succeeded", doc["status"])
    st, _, h = d.json("GET", "/v1/models/%s/history?max_points=100000" % b["id"])
    c = h.get("columns", {})
    tr = doc["spec"]["training"]
    per = tr["pretrain_epochs"] + tr["physics_epochs"] + tr["lbfgs_iterations"]
    start_of = {"pretrain": 0, "physics": tr["pretrain_epochs"], "lbfgs": tr["pretrain_epochs"] + tr["physics_epochs"]}
    want = [w * per + start_of[p] + e for w, p, e in zip(c.get("window", []), c.get("phase", []), c.get("epoch", []))]
    g = c.get("global_epoch", [])
    check("history: global_epoch is one counter over phases and windows (2 windows, 3 phases)",
          st == 200 and g == want and len(set(c["window"])) == 2 and len(set(c["phase"])) == 3
          and all(y > x for x, y in zip(g, g[1:])) and 0 < g[-1] <= 2 * per, (g[:5], g[-5:], want[-5:]))
    d.stop()


SECTIONS = [test_queue_of_every_kind, test_queue_estimates_while_training]
