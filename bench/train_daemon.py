"""train_daemon.py BUILD_DIR: the daemon's own training path against `pendulumd train`.

Measures, in alternating rounds so that load from other processes hits both
alike, the wall time of the same training spec (the accurate preset on the
README's case 4, shortened unless BENCH_TRAIN_FULL=1):

  offline  `pendulumd train SPEC` (process start to exit)
  daemon   POST /v1/models to status `succeeded` on a real daemon on loopback
           with a real SQLite file (polled every 50 ms)

for training.threads = 1 and 2, and checks that the daemon's exported model
file is byte for byte `pendulumd train`'s. A separate daemon run with
--checkpoint-interval 1 measures what checkpoints cost (the job_checkpoint
log lines carry the milliseconds spent encoding and storing each), and that
cost is scaled to the default interval of 30 s.

Targets (printed PASS/MISSED, never a failure):
  daemon / offline wall time            <= 1.10 (median of the rounds)
  threads 2 / threads 1 wall time       <= 0.60 (daemon path)
  checkpoint share at 30 s interval     < 1%
Exit status: non-zero only when a run fails or the files differ.
"""

import json
import os
import re
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request

FULL = os.environ.get("BENCH_TRAIN_FULL") == "1"
ROUNDS = int(os.environ.get("BENCH_TRAIN_ROUNDS", "3"))


def spec(threads):
    training = {"seed": 1, "threads": threads}
    if not FULL:
        training.update({"lbfgs_iterations": 400, "pretrain_epochs": 200, "physics_epochs": 200})
    return {
        "simulation": {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 10], "n_points": 1001},
        "preset": "accurate",
        "training": training,
    }


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def call(base, method, path, body=None):
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(base + path, data=data, method=method)
    if data is not None:
        req.add_header("Content-Type", "application/json")
    with urllib.request.urlopen(req, timeout=60) as r:
        return r.read()


class Daemon:
    def __init__(self, binary, workdir, extra=()):
        self.port = free_port()
        self.base = "http://127.0.0.1:%d" % self.port
        self.log = open(os.path.join(workdir, "daemon-%d.log" % self.port), "w+")
        self.proc = subprocess.Popen(
            [binary, "serve", "--listen", "127.0.0.1:%d" % self.port,
             "--db", os.path.join(workdir, "db-%d" % self.port, "pendulumd.db"), *extra],
            stderr=self.log)
        for _ in range(200):
            try:
                call(self.base, "GET", "/healthz")
                return
            except OSError:
                time.sleep(0.05)
        raise RuntimeError("daemon did not start")

    def train(self, body):
        t0 = time.monotonic()
        doc = json.loads(call(self.base, "POST", "/v1/models", body))
        mid = doc["id"]
        while True:
            doc = json.loads(call(self.base, "GET", "/v1/models/" + mid))
            if doc["status"] in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(0.05)
        wall = time.monotonic() - t0
        if doc["status"] != "succeeded":
            raise RuntimeError("daemon job %s: %s" % (doc["status"], doc.get("error")))
        return wall, call(self.base, "GET", "/v1/models/%s/export" % mid)

    def checkpoint_ms(self):
        self.log.flush()
        self.log.seek(0)
        return [float(m.group(1)) for m in re.finditer(r"event=job_checkpoint .*?ms=([0-9.]+)",
                                                        self.log.read())]

    def stop(self):
        self.proc.terminate()
        self.proc.wait(timeout=60)
        self.log.close()


def offline(binary, workdir, body):
    path = os.path.join(workdir, "spec.json")
    out = os.path.join(workdir, "offline.bin")
    with open(path, "w") as f:
        json.dump(body, f)
    t0 = time.monotonic()
    subprocess.run([binary, "train", path, "--out", out], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.monotonic() - t0
    with open(out, "rb") as f:
        return wall, f.read()


def verdict(ok):
    return "PASS" if ok else "MISSED"


def main():
    build = sys.argv[1]
    binary = os.path.join(build, "pendulumd")
    work = tempfile.mkdtemp(prefix="pendulumd-train-bench-")
    status = 0
    try:
        daemon = Daemon(binary, work, ["--workers", "1"])
        rows = {1: [], 2: []}
        same = True
        for r in range(ROUNDS):
            for threads in (1, 2):
                body = spec(threads)
                w_off, f_off = offline(binary, work, body)
                w_dae, f_dae = daemon.train(body)
                same &= f_off == f_dae
                rows[threads].append((w_off, w_dae))
                print("round %d threads %d: offline %.2f s  daemon %.2f s  daemon/offline %.3f  "
                      "same file %s" % (r + 1, threads, w_off, w_dae, w_dae / w_off,
                                        f_off == f_dae), flush=True)
        daemon.stop()
        ratio1 = statistics.median(d / o for o, d in rows[1])
        ratio2 = statistics.median(d / o for o, d in rows[2])
        scale = statistics.median(rows[2][i][1] / rows[1][i][1] for i in range(ROUNDS))
        med = {t: (statistics.median(o for o, _ in rows[t]), statistics.median(d for _, d in rows[t]))
               for t in rows}

        ck = Daemon(binary, work, ["--workers", "1", "--checkpoint-interval", "1"])
        w_ck, _ = ck.train(spec(1))
        ms = ck.checkpoint_ms()
        ck.stop()
        share1 = sum(ms) / 1000.0 / w_ck
        share30 = share1 / 30.0

        print()
        print("daemon training path (accurate preset, case 4%s; medians of %d rounds)" %
              ("" if FULL else ", shortened", ROUNDS))
        for t in (1, 2):
            print("  threads %d: offline %.2f s  daemon %.2f s" % (t, med[t][0], med[t][1]))
        print("  daemon / offline, threads 1    %.3f  (target <= 1.10)  %s" % (ratio1, verdict(ratio1 <= 1.10)))
        print("  daemon / offline, threads 2    %.3f  (target <= 1.10)  %s" % (ratio2, verdict(ratio2 <= 1.10)))
        print("  threads 2 / threads 1 (daemon) %.3f  (target <= 0.60)  %s" % (scale, verdict(scale <= 0.60)))
        print("  checkpoints: %d in %.1f s at a 1 s interval, %.1f ms each (median), %.3f%% of the "
              "time; at 30 s: %.4f%%  (target < 1%%)  %s" %
              (len(ms), w_ck, statistics.median(ms) if ms else 0.0, 100 * share1, 100 * share30,
               verdict(share30 < 0.01)))
        print("  daemon model file == pendulumd train's: %s" % ("yes" if same else "NO"))
        if not same:
            status = 1
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
