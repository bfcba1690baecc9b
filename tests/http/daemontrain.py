"""daemontrain.py: the daemon's model is pendulumd train's model (a section of suite.py).

A job of the accurate preset with three windows trains side by side on two
threads in the daemon (--train-threads 2); `pendulumd train` trains the same
spec on one thread. The exported model must be the offline file byte for
byte, but for the training time and metrics in its info block. Then the same job is killed with -9 while windows are in training
(checkpoints every second), restarted, resumed from its checkpoint, and must
again give the same bytes. The job is long enough (60,000 pretrain epochs a
window, ~5 s on two cores) that a checkpoint always falls inside it. Loopback
only; about 20 s.
"""
import json
import os
import subprocess
import time

SPEC = {"simulation": {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 6], "n_points": 121},
        "preset": "accurate", "network": {"width": 16},
        "training": {"windows": 3, "pretrain_epochs": 60000, "physics_epochs": 30,
                     "lbfgs_iterations": 1500, "n_collocation": 64, "seed": 11}}


def networks(blob):
    """A model file without its info block and checksum (core/model_io.c):
    the networks, byte for byte. The info holds the training time and the
    metrics against each run's own reference grid, which differ between
    the daemon and `pendulumd train`; the preset, case and epochs must not."""
    info = blob[-256:-4]
    return blob[:-256], info[4:36], info[36:116]


def wait(d, mid, pred, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        st, _, doc = d.json("GET", "/v1/models/" + mid)
        if st == 200 and pred(doc):
            return doc
        time.sleep(0.1)
    return doc


def done(doc):
    return doc["status"] in ("succeeded", "failed", "cancelled")


def offline(binary, work):
    path = os.path.join(work, "daemontrain.json")
    out = os.path.join(work, "daemontrain.bin")
    with open(path, "w") as f:
        json.dump(SPEC, f)
    subprocess.run([binary, "train", path, "--out", out, "--threads", "1"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=300)
    with open(out, "rb") as f:
        return f.read()


def test_daemon_training(start, check, binary, work):
    want = offline(binary, work)
    d = start("windows", args=["--train-threads", "2", "--checkpoint-interval", "1"])
    st, _, doc = d.json("POST", "/v1/models", SPEC)
    mid = doc["id"]
    doc = wait(d, mid, done, 300)
    st, _, got = d.request("GET", "/v1/models/%s/export" % mid)
    check("daemon job == pendulumd train, byte for byte (3 windows, 2 threads vs 1)",
          doc["status"] == "succeeded" and networks(got) == networks(want), (doc["status"], len(got), len(want)))
    log = d.log_text()
    check("two windows trained side by side", "windows_in_training=2" in log, log[-400:])
    # kill -9 with windows in training, then resume from the checkpoint
    st, _, doc = d.json("POST", "/v1/models", dict(SPEC, name="again"))
    mid = doc["id"]
    doc = wait(d, mid, lambda m: (m["job"]["checkpoint_epoch"] or 0) > 20000 or done(m), 300)
    check("a checkpoint with windows in training", not done(doc) and doc["job"]["checkpoint_epoch"] > 0, doc)
    d.kill9()
    d.start()
    doc = wait(d, mid, done, 300)
    st, _, got = d.request("GET", "/v1/models/%s/export" % mid)
    resumed = "state=running attempt=2" in d.log_text()
    check("after kill -9 the resumed job still gives pendulumd train's bytes",
          resumed and doc["status"] == "succeeded" and networks(got) == networks(want), (resumed, doc["status"]))
