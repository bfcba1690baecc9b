"""faults.py BUILD_DIR: faults and limits of `pendulumd serve`, end to end.

Each section starts its own daemon (tests/http/pdclient.py) on a free
loopback port with a real SQLite file in a temporary folder. One line per
check, "N passed, N failed" last; exit status 1 when anything failed.
"""
import json
import os
import shutil
import socket
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "http"))
from pdclient import Daemon, Tally, kill_all, raw_exchange  # noqa: E402

ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
BUILD = sys.argv[1] if len(sys.argv) > 1 else "build"
BIN = os.path.join(BUILD if os.path.isabs(BUILD) else os.path.join(ROOT, BUILD), "pendulumd")

ADMIN = "admin-token-0123456789abcdef"
WRITER = "write-token-0123456789abcdef"
READER = "read-token-0123456789abcdef"
SIM = {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 2], "n_points": 50}
TINY_TRAINING = {"preset": "accurate", "network": {"hidden_layers": 1, "width": 8},
                 "training": {"pretrain_epochs": 20, "physics_epochs": 20, "lbfgs_iterations": 5,
                              "n_collocation": 32, "windows": 1}}

TALLY = Tally(limit=1500)
check = TALLY.check
daemons = []
WORK = None


def start(name, **kw):
    d = Daemon(BIN, WORK, name=name, **kw).start()
    daemons.append(d)
    return d


def is_problem(h, doc, status):
    return (h.get("content-type", "").startswith("application/problem+json") and isinstance(doc, dict)
            and doc.get("status") == status and "detail" in doc and "title" in doc)


def write_private(path, text, mode=0o600):
    with open(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, mode), "w") as f:
        f.write(text)
    os.chmod(path, mode)
    return path


def serve_once(args, timeout=10):
    """Run `pendulumd serve ARGS` expecting it to refuse to start: (rc, stderr)."""
    p = subprocess.run([BIN, "serve", "--listen", "127.0.0.1:0", "--db", os.path.join(WORK, "never", "x.db")]
                       + args, capture_output=True, timeout=timeout)
    return p.returncode, p.stderr.decode("utf-8", "replace")


# ---- who may do what ----------------------------------------------------------

def test_token_file_checks():
    f = write_private(os.path.join(WORK, "open-tokens"), ADMIN + "\n", 0o644)
    rc, err = serve_once(["--api-token-file", f])
    check("a world-readable token file is refused at start (exit 1, says chmod 600)",
          rc == 1 and "chmod 600" in err and ADMIN not in err, (rc, err))
    os.chmod(f, 0o640)
    rc, err = serve_once(["--api-token-file", f])
    check("a group-readable token file too", rc == 1 and "chmod 600" in err, (rc, err))
    g = write_private(os.path.join(WORK, "bad-scope"), ADMIN + " root\n")
    rc, err = serve_once(["--api-token-file", g])
    check("an unknown scope is refused, naming the line, not the token",
          rc == 1 and "line 1" in err and "read, write or admin" in err and ADMIN not in err, (rc, err))
    g = write_private(os.path.join(WORK, "short"), "# comment\n\nshort read\n")
    rc, err = serve_once(["--api-token-file", g])
    check("a short token is refused with its line number", rc == 1 and "line 3" in err and "16" in err,
          (rc, err))
    g = write_private(os.path.join(WORK, "empty"), "# nothing\n")
    rc, err = serve_once(["--api-token-file", g])
    check("a file without a token is refused", rc == 1 and "no token" in err, (rc, err))


def test_scopes():
    tf = write_private(os.path.join(WORK, "tokens"),
                       "# lab tokens\n%s\n%s write\n\n%s   read\n" % (ADMIN, WRITER, READER))
    d = start("scopes", args=["--api-token-file", tf, "--workers", "0"], token=ADMIN)

    def as_(tok):
        return {"Authorization": "Bearer " + tok}
    for tok, want in ((ADMIN, "admin"), (WRITER, "write"), (READER, "read")):
        st, _, doc = d.json("GET", "/v1/whoami", headers=as_(tok))
        check("GET /v1/whoami with the %s token -> {scope: %s}" % (want, want),
              st == 200 and doc == {"scope": want, "auth": True}, (st, doc))
    st, h, doc = d.json("GET", "/v1/whoami", auth=False)
    check("whoami without a token -> 401", st == 401 and is_problem(h, doc, 401), (st, doc))

    st, _, sim = d.json("POST", "/v1/simulations", SIM, headers=as_(WRITER))
    check("write token creates a simulation", st == 201, (st, sim))
    sid = sim["id"]
    st, h, doc = d.json("POST", "/v1/simulations", SIM, headers=as_(READER))
    check("read token may not create: 403 problem naming the scopes",
          st == 403 and is_problem(h, doc, 403) and "read" in doc["detail"] and "write" in doc["detail"],
          (st, doc))
    st, _, _ = d.json("GET", "/v1/simulations/" + sid, headers=as_(READER))
    check("read token reads", st == 200, st)
    st, _, doc = d.json("GET", "/v1/jobs", headers=as_(READER))
    check("read token lists the job queue (GET /v1/jobs)", st == 200 and "items" in doc, (st, doc))
    st, _, doc = d.json("GET", "/v1/simulations", headers={"Authorization": "Bearer " + READER[:-1] + "X"})
    check("an unknown token -> 401", st == 401, (st, doc))
    st, h, doc = d.json("DELETE", "/v1/simulations/" + sid, headers=as_(WRITER))
    check("write token may not delete: 403 (needs admin)",
          st == 403 and is_problem(h, doc, 403) and "admin" in doc["detail"], (st, doc))
    st, _, m = d.json("POST", "/v1/models", dict(TINY_TRAINING, simulation_id=sid), headers=as_(WRITER))
    check("write token queues a training job (202)", st == 202, (st, m))
    if st == 202:
        st, _, doc = d.json("POST", "/v1/models/%s/cancel" % m["id"], headers=as_(READER))
        check("read token may not cancel (403)", st == 403, (st, doc))
        st, _, doc = d.json("POST", "/v1/models/%s/cancel" % m["id"], headers=as_(WRITER))
        check("write token cancels (202)", st == 202, (st, doc))
        st, _, doc = d.json("POST", "/v1/models/%s/predict" % m["id"], {"t": [0.5]}, headers=as_(READER))
        check("read token may predict (not refused by scope)", st not in (401, 403), (st, doc))
        st, _, _ = d.json("DELETE", "/v1/models/" + m["id"], headers=as_(ADMIN))
        check("admin token deletes", st == 204, st)
    st, _, _ = d.json("DELETE", "/v1/simulations/" + sid, headers=as_(ADMIN))
    check("admin token deletes the simulation", st == 204, st)

    # 405 and 404 only after authentication
    st, h, doc = d.json("PUT", "/v1/simulations", auth=False)
    check("PUT without a token -> 401, not 405 (the routes are not told)",
          st == 401 and "allow" not in h, (st, h))
    st, h, doc = d.json("PUT", "/v1/simulations", headers=as_(READER))
    check("PUT with a token -> 405 with Allow", st == 405 and "GET" in h.get("allow", ""), (st, h))
    st, _, _ = d.json("GET", "/v1/nothing-here", auth=False)
    check("an unknown path without a token -> 401", st == 401, st)
    st, _, _ = d.json("GET", "/v1/nothing-here", headers=as_(READER))
    check("an unknown path with a token -> 404", st == 404, st)
    for p in ("/healthz", "/readyz", "/metrics"):
        st, _, _ = d.request("GET", p, auth=False)
        check("%s stays open" % p, st == 200, st)
    log = d.log_text()
    check("no token appears in the log", all(t not in log for t in (ADMIN, WRITER, READER)), log[-800:])
    d.stop()


def test_whoami_without_auth():
    d = start("noauth", args=["--workers", "0"])
    st, _, doc = d.json("GET", "/v1/whoami")
    check("without --api-token-file every client is admin: whoami says so",
          st == 200 and doc == {"scope": "admin", "auth": False}, (st, doc))
    d.stop()


# ---- HTTP details ---------------------------------------------------------------

def test_http_details():
    d = start("details", args=["--workers", "0"])
    st, _, sim = d.json("POST", "/v1/simulations", SIM)
    sid = sim["id"]
    for path in ("/healthz", "/readyz", "/v1/simulations", "/v1/simulations/" + sid, "/openapi.json", "/"):
        st, h, body = d.request("HEAD", path)
        st2, h2, body2 = d.request("GET", path)
        check("HEAD %s: status and Content-Length of GET, no body" % path,
              st == st2 == 200 and body == b"" and h.get("content-length") == str(len(body2))
              and h.get("content-type") == h2.get("content-type"), (st, st2, h, len(body2)))
    st, h, body = d.request("HEAD", "/v1/simulations/sim_00000000000000000000")
    check("HEAD of a missing simulation -> 404, no body", st == 404 and body == b"", (st, body))
    st, h, _ = d.request("PUT", "/v1/simulations/" + sid)
    check("405's Allow lists HEAD with GET", st == 405 and "HEAD" in h.get("allow", ""), h)
    raw = raw_exchange(d.port, b"GET /v2/models/x%00y/ready HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
    check("a path that decodes to NUL -> 400", raw.startswith(b"HTTP/1.1 400"), raw[:200])
    raw = raw_exchange(d.port, b"GET /v1/simulations/%00 HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
    check("also under /v1, as a problem document", raw.startswith(b"HTTP/1.1 400") and b"NUL" in raw, raw[:300])
    time.sleep(0.2)
    log = d.log_text()
    check("the log records the whole path, %00 included",
          'path="/v2/models/x%00y/ready" status=400' in log or "path=/v2/models/x%00y/ready status=400" in log,
          [l for l in log.splitlines() if "x%00" in l or "/v2/models/x" in l])
    for name in (".", "..", "..."):
        body = {"simulation": SIM, "name": name, "training": TINY_TRAINING["training"],
                "network": TINY_TRAINING["network"], "preset": "accurate"}
        st, h, doc = d.json("POST", "/v1/models", body)
        check("model name %r refused (422 naming name)" % name,
              st == 422 and [e["field"] for e in doc.get("errors", [])] == ["name"], (st, doc))
    body = {"simulation": SIM, "name": "v1.2", "training": TINY_TRAINING["training"],
            "network": TINY_TRAINING["network"]}
    st, _, doc = d.json("POST", "/v1/models", body)
    check("a name with dots and more is fine", st == 202, (st, doc))
    d.stop()


def test_refused_connections_aggregated():
    """Connections past --max-conns-per-ip are closed at once; each used
    to be one log line. They are counted in one line a second."""
    d = start("refused", args=["--workers", "0", "--max-conns-per-ip", "4"])
    n = 300
    socks = []
    t0 = time.monotonic()
    for _ in range(n):
        s = socket.create_connection(("127.0.0.1", d.port), timeout=2)
        s.setblocking(False)
        socks.append(s)
    elapsed = time.monotonic() - t0
    time.sleep(1.5)
    closed = 0
    for s in socks:
        try:
            closed += s.recv(1, socket.MSG_PEEK) == b""
        except BlockingIOError:
            pass
        except OSError:
            closed += 1
    log = d.log_text()
    lines = [l for l in log.splitlines() if "event=conn_refused" in l]
    counted = sum(int(l.split("refused=")[1].split()[0]) for l in lines)
    check("%d refused connections in %.1f s are counted, not logged one by one (%d lines, refused=%d)"
          % (closed, elapsed, len(lines), counted),
          closed >= n - 16 and counted == closed and 1 <= len(lines) <= elapsed + 3
          and "Server reached connection limit" not in log, (closed, lines[:5]))
    for s in socks:
        s.close()
    d.stop()


def loopback_sources(n):
    """127.0.0.2 .. : addresses every Linux loopback answers from."""
    return ["127.0.0.%d" % (2 + i) for i in range(n)]


def test_deadlines_many_addresses():
    """Trickling clients on 20 source addresses, 10 each, header and body,
    under a per-address limit: every one is closed by its deadline, and
    SIGTERM's drain is not held by them."""
    d = start("deadlines", args=["--workers", "0", "--header-timeout", "3", "--body-timeout", "4",
                                 "--max-conns-per-ip", "50"])
    header = b"POST /v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 500\r\n\r\n"
    socks = []
    try:
        for src in loopback_sources(20):
            for k in range(10):
                s = socket.socket()
                s.bind((src, 0))
                s.connect(("127.0.0.1", d.port))
                s.setblocking(False)
                socks.append((s, "header" if k < 5 else "body"))
        for s, kind in socks:
            if kind == "body":
                s.send(header)  # header complete at once, then the body trickles
        t0 = time.monotonic()
        closed_at = {}
        while time.monotonic() - t0 < 9 and len(closed_at) < len(socks):
            for i, (s, kind) in enumerate(socks):
                if i in closed_at:
                    continue
                try:
                    s.send(b"{" if kind == "body" else header[:1] if False else b"G")
                except OSError:
                    closed_at[i] = time.monotonic() - t0
                    continue
                try:
                    if s.recv(1, socket.MSG_PEEK) == b"":
                        closed_at[i] = time.monotonic() - t0
                except BlockingIOError:
                    pass
                except OSError:
                    closed_at[i] = time.monotonic() - t0
            time.sleep(0.5)
        hdr = [closed_at.get(i) for i, (_, k) in enumerate(socks) if k == "header"]
        body = [closed_at.get(i) for i, (_, k) in enumerate(socks) if k == "body"]
        check("100 header tricklers on 20 addresses all closed by the 3 s header deadline",
              all(t is not None and 2.5 <= t <= 5 for t in hdr), sorted(t or -1 for t in hdr)[:5])
        check("100 body tricklers (a byte every 0.5 s) on 20 addresses all closed by the 4 s body deadline",
              all(t is not None and 3.5 <= t <= 6.5 for t in body), sorted(t or -1 for t in body)[:5])
        log = d.log_text()
        check("body_timeout and header_timeout logged per tick",
              "event=body_timeout" in log and "event=header_timeout" in log, log[-600:])
        # drain: a trickler started now must not hold SIGTERM past the body deadline
        s = socket.create_connection(("127.0.0.1", d.port))
        s.send(header)
        def trickle():
            try:
                for _ in range(30):
                    time.sleep(0.3)
                    s.send(b" ")
            except OSError:
                pass  # closed by the deadline: what is tested
        stopper = threading.Thread(target=trickle, daemon=True)
        stopper.start()
        time.sleep(0.5)
        t1 = time.monotonic()
        rc = d.stop(timeout=30)
        check("SIGTERM with a body trickling: exit 0 within the body deadline (%.1f s)" % (time.monotonic() - t1),
              rc == 0 and time.monotonic() - t1 < 8, rc)
        s.close()
    finally:
        for s, _ in socks:
            s.close()
        d.stop()


# ---- bounds -------------------------------------------------------------------------

def test_queue_bound():
    d = start("queue", args=["--workers", "0", "--max-queued-jobs", "3"])
    got = [d.json("POST", "/v1/models", dict(TINY_TRAINING, simulation=SIM)) for _ in range(3)]
    check("three jobs queue under --max-queued-jobs 3", all(st == 202 for st, _, _ in got), [g[0] for g in got])
    st, h, doc = d.json("POST", "/v1/models", dict(TINY_TRAINING, simulation=SIM))
    check("the fourth: 429 problem with Retry-After, saying how many wait",
          st == 429 and is_problem(h, doc, 429) and h.get("retry-after", "").isdigit()
          and "3" in doc["detail"] and "--max-queued-jobs" in doc["detail"], (st, h, doc))
    st, _, doc = d.json("POST", "/v1/models/%s/cancel" % got[0][2]["id"])
    st, _, doc = d.json("POST", "/v1/models", dict(TINY_TRAINING, simulation=SIM))
    check("after a cancel there is room again (202)", st == 202, (st, doc))
    st, _, _ = d.json("POST", "/v1/simulations", SIM)
    check("simulations are not jobs: still 201", st == 201, st)
    d.stop()


def test_history_downsampled():
    d = start("history", args=["--workers", "0"])
    st, _, m = d.json("POST", "/v1/models", dict(TINY_TRAINING, simulation=SIM))
    n = 100000
    con = sqlite3.connect(d.db)
    con.executemany("INSERT INTO history (model_id, win, phase, epoch, loss, loss_data, loss_physics, loss_ic, lr)"
                    " VALUES (?, 0, 1, ?, ?, 0, 0, 0, 0.001)", ((m["id"], e, 1.0 / (e + 1)) for e in range(n)))
    con.commit()
    con.close()
    st, _, h = d.json("GET", "/v1/models/%s/history?max_points=500" % m["id"])
    ep = h["columns"]["epoch"] if st == 200 else []
    steps = {b - a for a, b in zip(ep, ep[1:-1])}
    check("history of %d rows, ?max_points=500: at most 500 rows, evenly spaced, first and last kept, n_total"
          % n, st == 200 and 2 <= len(ep) <= 500 and h["n"] == len(ep) and h["n_total"] == n and ep[0] == 0
          and ep[-1] == n - 1 and len(steps) == 1, (st, len(ep), ep[:3], ep[-3:], steps, {k: h.get(k) for k in ("n", "n_total")}))
    st, _, h = d.json("GET", "/v1/models/%s/history" % m["id"])
    check("without max_points: at most the default of 2000 rows", st == 200 and 1000 < h["n"] <= 2000
          and h["n_total"] == n, (st, h.get("n")))
    st, _, doc = d.json("GET", "/v1/models/%s/history?max_points=1" % m["id"])
    check("?max_points=1 -> 422 naming max_points", st == 422 and [e["field"] for e in doc["errors"]] == ["max_points"],
          (st, doc))
    d.stop()


def test_training_memory_by_id():
    d = start("memory", args=["--workers", "0"])
    big = {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 10], "n_points": 100000}
    huge = dict(TINY_TRAINING, network={"hidden_layers": 4, "width": 256})
    st, _, inline = d.json("POST", "/v1/models", dict(huge, simulation=big))
    st_sim, _, sim = d.json("POST", "/v1/simulations", big)
    st2, _, by_id = d.json("POST", "/v1/models", dict(huge, simulation_id=sim["id"]))
    check("the same too-large spec is 422 inline and by simulation_id, naming the same field",
          st == st2 == 422 and [e["field"] for e in inline["errors"]] == [e["field"] for e in by_id["errors"]]
          and "memory" in by_id["detail"], (st, st2, inline, by_id))
    st, _, ok = d.json("POST", "/v1/models", dict(TINY_TRAINING, simulation_id=sim["id"]))
    check("a small spec by the same id is accepted", st == 202, (st, ok))
    d.stop()


def test_model_while_simulation_deleted():
    """POST /v1/models by simulation_id racing DELETE of that simulation:
    each answer is 202, or 422/409 about the simulation; never a name clash."""
    d = start("race", args=["--workers", "0"])
    answers = []
    for _ in range(25):
        st, _, sim = d.json("POST", "/v1/simulations", SIM)
        out = {}
        t1 = threading.Thread(target=lambda: out.update(m=d.json("POST", "/v1/models",
                                                                  dict(TINY_TRAINING, simulation_id=sim["id"]))))
        t2 = threading.Thread(target=lambda: out.update(x=d.json("DELETE", "/v1/simulations/%s?cascade=true" % sim["id"])))
        t1.start(), t2.start(), t1.join(), t2.join()
        answers.append((out["m"][0], (out["m"][2] or {}).get("detail", "")))
    bad = [a for a in answers if not (a[0] == 202 or (a[0] in (409, 422) and "simulation" in a[1]))
           or "named" in a[1]]
    print("     answers: %s" % sorted({a[0] for a in answers}))
    check("25 races of create-by-id and delete: 202, or 422/409 about the simulation, never 'a model named'",
          not bad, bad[:3])
    d.stop()


def test_large_replies_shared():
    """Thirty clients fetch one 100,000-point simulation at once: every one
    gets the same document, the daemon renders and holds it once (RSS grows
    by far less than thirty copies), and a DELETE is never answered around."""
    d = start("shared", args=["--workers", "0"])
    st, _, sim = d.json("POST", "/v1/simulations", {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 100], "n_points": 100000})
    path = "/v1/simulations/" + sim["id"]
    st, _, first = d.request("GET", path)
    rss0 = int(open("/proc/%d/status" % d.proc.pid).read().split("VmRSS:")[1].split()[0])
    bodies = []
    threads = [threading.Thread(target=lambda: bodies.append(d.request("GET", path)[2])) for _ in range(30)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    rss1 = int(open("/proc/%d/status" % d.proc.pid).read().split("VmRSS:")[1].split()[0])
    check("30 concurrent GETs of a %.1f MB simulation: all identical to the first" % (len(first) / 1e6),
          len(bodies) == 30 and all(b == first for b in bodies), [len(b) for b in bodies][:5])
    check("the daemon's RSS grew %.0f MiB, less than 5 copies (30 would be %.0f MiB)"
          % ((rss1 - rss0) / 1024.0, 30 * len(first) / 1048576.0), rss1 - rss0 < 5 * len(first) / 1024, (rss0, rss1))
    st, _, csv = d.request("GET", path + "?format=csv")
    check("another view of the same path is its own reply", st == 200 and csv != first and b"," in csv[:200], st)
    st, _, _ = d.request("DELETE", path)
    st2, _, _ = d.request("GET", path)
    check("after DELETE the kept reply is forgotten: 404", st == 204 and st2 == 404, (st, st2))
    d.stop()


def test_compare_obeys_max_steps():
    """compare's reference run is a simulation like any other: --max-steps
    bounds it, for a trained model and for the same model imported."""
    d = start("compare", args=["--workers", "1"])
    long_sim = {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 400], "n_points": 101}
    st, _, m = d.json("POST", "/v1/models", dict(TINY_TRAINING, simulation=long_sim))
    doc = wait_ended(d, m["id"], 300)
    check("a tiny model over 400 s trains", doc.get("status") == "succeeded", doc.get("status"))
    st, _, blob = d.request("GET", "/v1/models/%s/export" % m["id"])
    d.stop()
    d2 = start("compare2", db=d.db, args=["--workers", "0", "--max-steps", "1000"])
    st, _, doc = d2.json("GET", "/v1/models/%s/compare" % m["id"])
    check("trained model, --max-steps 1000: the reference stops there (step_limit)",
          st == 200 and doc.get("reference_status") == "step_limit", (st, (doc or {}).get("reference_status")))
    st, _, imp = d2.json("POST", "/v1/models/import?name=imported", blob, ctype="application/octet-stream")
    st2, _, doc = d2.json("GET", "/v1/models/imported/compare")
    check("the same model imported: its reference obeys --max-steps too",
          st == 201 and st2 == 200 and doc.get("reference_status") == "step_limit",
          (st, st2, (doc or {}).get("reference_status")))
    d2.stop()


# ---- a full disk ------------------------------------------------------------------------

class Tmpfs:
    """A real small file system for the database: tmpfs of size bytes."""

    def __init__(self, path, size):
        self.path, self.size, self.mounted = path, size, False

    def __enter__(self):
        os.makedirs(self.path, exist_ok=True)
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=%d" % self.size, "tmpfs", self.path],
                           capture_output=True)
        self.mounted = r.returncode == 0
        self.why = r.stderr.decode("utf-8", "replace").strip()
        return self

    def __exit__(self, *exc):
        if self.mounted:
            subprocess.run(["umount", "-l", self.path], capture_output=True)

    def fill(self, leave=0):
        """Write a filler file until the file system is full (less leave bytes)."""
        path = os.path.join(self.path, "filler")
        chunk = b"\0" * 65536
        with open(path, "ab") as f:
            try:
                while True:
                    st = os.statvfs(self.path)
                    room = st.f_bavail * st.f_frsize - leave
                    if room <= 0:
                        break
                    f.write(chunk[:min(len(chunk), room)])
                    f.flush()
            except OSError:
                pass
        return path

    def free(self):
        try:
            os.unlink(os.path.join(self.path, "filler"))
        except OSError:
            pass


def skip_unless_mounted(fs, what):
    if fs.mounted:
        return True
    print("SKIP %s: mount -t tmpfs was refused (%s); run as root" % (what, fs.why))
    return False


def wait_ended(d, mid, timeout, still=("queued", "running")):
    """The model's document once its status leaves still (or at timeout)."""
    deadline = time.time() + timeout
    while True:
        st, _, doc = d.json("GET", "/v1/models/" + mid)
        if (doc or {}).get("status") not in still or time.time() > deadline:
            return doc or {}
        time.sleep(0.3)


def metric(d, name, labels=""):
    st, _, raw = d.request("GET", "/metrics", auth=False)
    for line in raw.decode().splitlines():
        if line.startswith(name + ("{" + labels + "}" if labels else " ")):
            return float(line.rsplit(" ", 1)[1])
    return None


def test_disk_floor():
    with Tmpfs(os.path.join(WORK, "floor-fs"), 48 << 20) as fs:
        if not skip_unless_mounted(fs, "the --min-free-disk floor"):
            return
        d = start("floor", db=os.path.join(fs.path, "pendulumd.db"),
                  args=["--workers", "0", "--min-free-disk", "16M"])
        st, _, _ = d.json("POST", "/v1/simulations", SIM)
        check("above the floor: 201", st == 201, st)
        fs.fill(leave=8 << 20)
        for path, body in (("/v1/simulations", SIM), ("/v1/models", dict(TINY_TRAINING, simulation=SIM)),
                           ("/v1/datasets", {"t": [0, 1], "y": {"x": [0, 1]}})):
            st, h, doc = d.json("POST", path, body)
            check("below the floor: POST %s -> 507 problem naming --min-free-disk" % path,
                  st == 507 and is_problem(h, doc, 507) and "--min-free-disk" in doc["detail"], (st, doc))
        st, _, doc = d.json("GET", "/readyz", auth=False)
        check("below the floor /readyz is 503, saying why", st == 503 and "floor" in doc["detail"], (st, doc))
        st, _, _ = d.json("GET", "/v1/simulations")
        check("reads still work", st == 200, st)
        fs.free()
        st, _, _ = d.json("POST", "/v1/simulations", SIM)
        st2, _, _ = d.json("GET", "/readyz", auth=False)
        check("space freed: 201 and ready again", st == 201 and st2 == 200, (st, st2))
        d.stop()


def test_full_disk():
    with Tmpfs(os.path.join(WORK, "full-fs"), 24 << 20) as fs:
        if not skip_unless_mounted(fs, "a full disk"):
            return
        d = start("full", db=os.path.join(fs.path, "pendulumd.db"), args=["--workers", "0", "--min-free-disk", "0"])
        st, _, _ = d.json("POST", "/v1/simulations", SIM)
        check("tmpfs database: 201", st == 201, st)
        fs.fill()
        big = {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 50], "n_points": 100000}
        st, h, doc = d.json("POST", "/v1/simulations", big)
        check("disk full: POST /v1/simulations -> 507 problem saying the disk is full",
              st == 507 and is_problem(h, doc, 507) and "full" in doc["detail"], (st, doc))
        st, h, doc = d.json("GET", "/readyz", auth=False)
        check("/readyz 503 while writes fail", st == 503 and "written" in doc.get("detail", ""), (st, doc))
        n = metric(d, "pendulumd_storage_errors_total", 'kind="full"')
        check("/metrics counts the storage error", n is not None and n >= 1, n)
        check("logged as db_error", "event=db_error" in d.log_text())
        fs.free()
        st, _, doc = d.json("GET", "/readyz", auth=False)
        check("space freed: /readyz ready again", st == 200, (st, doc))
        st, _, _ = d.json("POST", "/v1/simulations", big)
        check("and the write works (201)", st == 201, st)
        d.stop()


def test_job_result_kept_on_full_disk():
    """Training ends while the disk is full: the result is kept and retried,
    the model stays with its worker, and it is stored once there is room."""
    with Tmpfs(os.path.join(WORK, "job-fs"), 24 << 20) as fs:
        if not skip_unless_mounted(fs, "a job result on a full disk"):
            return
        d = start("jobfull", db=os.path.join(fs.path, "pendulumd.db"), args=["--workers", "1", "--min-free-disk", "0"])
        spec = dict(TINY_TRAINING, simulation=SIM, network={"hidden_layers": 2, "width": 64},
                    training=dict(TINY_TRAINING["training"], pretrain_epochs=1500, physics_epochs=1500))
        st, _, m = d.json("POST", "/v1/models", spec)
        check("job queued", st == 202, (st, m))
        # Filled once the worker holds the job (claiming it is a write too).
        deadline = time.time() + 60
        while time.time() < deadline and d.json("GET", "/v1/models/" + m["id"])[2]["status"] == "queued":
            time.sleep(0.02)
        fs.fill()
        deadline = time.time() + 120
        while time.time() < deadline and "event=job_store_retry" not in d.log_text():
            time.sleep(0.2)
        log = d.log_text()
        check("the result that cannot be stored is retried (job_store_retry logged)", "event=job_store_retry" in log,
              [l for l in log.splitlines() if "job_" in l][-5:])
        st, _, doc = d.json("GET", "/v1/models/" + m["id"])
        check("meanwhile the model is running, with its worker (workers_busy 1)",
              doc.get("status") == "running" and metric(d, "pendulumd_workers_busy") == 1, (doc.get("status"),))
        fs.free()
        doc = wait_ended(d, m["id"], 60, still=("running",))
        check("space freed: the kept result is stored, succeeded", doc.get("status") == "succeeded", doc.get("status"))
        check("logged stored=1", "state=succeeded" in d.log_text() and "stored=1" in d.log_text())
        # cancel while the result cannot be stored
        st, _, m2 = d.json("POST", "/v1/models", spec)
        fs.fill()
        deadline = time.time() + 120
        while time.time() < deadline and d.log_text().count("event=job_store_retry") <= log.count("event=job_store_retry") + 0 \
                and "model=%s state=succeeded" % m2["id"] not in d.log_text():
            time.sleep(0.2)
        st, _, doc = d.json("POST", "/v1/models/%s/cancel" % m2["id"])
        check("cancel on a full disk while the result is retried: 202", st == 202, (st, doc))
        fs.free()
        doc = wait_ended(d, m2["id"], 60)
        check("and the job ends cancelled, not running without a worker", doc.get("status") == "cancelled",
              doc.get("status"))
        d.stop()


def test_cancel_queued_on_full_disk():
    """A cancel of a queued training or fit on a full disk: 202, kept in
    memory (the row cannot take the flag), applied once writes work."""
    with Tmpfs(os.path.join(WORK, "cancel-fs"), 24 << 20) as fs:
        if not skip_unless_mounted(fs, "a cancel on a full disk"):
            return
        d = start("cancelfull", db=os.path.join(fs.path, "pendulumd.db"),
                  args=["--workers", "0", "--min-free-disk", "0"])
        st, _, m = d.json("POST", "/v1/models", dict(TINY_TRAINING, simulation=SIM))
        st2, _, ds = d.json("POST", "/v1/datasets", {"t": [0, 0.5, 1, 1.5], "y": {"x": [0.3, 0.2, 0.1, 0.0]}})
        st3, _, f = d.json("POST", "/v1/fits", {"dataset_id": ds.get("id"), "free": ["k1"],
                                                "y0": {"x": 0.3, "theta": 1.0, "v": 0, "omega": 0}})
        check("a training and a fit queued (workers 0)", (st, st2, st3) == (202, 201, 202), (st, st2, st3, f))
        fs.fill()
        st, h, doc = d.json("POST", "/v1/simulations", {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 50], "n_points": 100000})
        check("the disk is full (507 for a new simulation)", st == 507, st)
        st, _, doc = d.json("POST", "/v1/models/%s/cancel" % m["id"])
        check("cancel of the queued training on the full disk: 202, cancel_requested (not 507)",
              st == 202 and doc.get("status") == "queued" and doc["job"]["cancel_requested"] is True, (st, doc))
        st, _, doc = d.json("POST", "/v1/fits/%s/cancel" % f["id"])
        check("cancel of the queued fit on the full disk: 202, cancel_requested",
              st == 202 and doc["job"]["cancel_requested"] is True, (st, doc))
        check("logged job_cancel_kept (the database could not take it)",
              d.log_text().count("event=job_cancel_kept") >= 2, d.log_text()[-600:])
        st, _, doc = d.json("GET", "/v1/jobs")
        check("GET /v1/jobs shows both with cancel_requested", st == 200 and
              all(i["cancel_requested"] for i in doc["items"]) and len(doc["items"]) == 2, doc)
        time.sleep(1.5)
        st, _, doc = d.json("GET", "/v1/models/" + m["id"])
        check("while the disk is full the cancel waits in memory (still queued, cancel_requested)",
              doc.get("status") == "queued" and doc["job"]["cancel_requested"] is True, doc.get("status"))
        fs.free()
        doc = wait_ended(d, m["id"], 10, still=("queued",))
        check("space freed: the kept cancel is stored, the model is cancelled", doc.get("status") == "cancelled",
              doc.get("status"))
        deadline = time.time() + 10
        while time.time() < deadline:
            st, _, fd = d.json("GET", "/v1/fits/" + f["id"])
            if fd.get("status") != "queued":
                break
            time.sleep(0.2)
        check("and the fit is cancelled", fd.get("status") == "cancelled", fd.get("status"))
        check("logged deferred=1", "state=cancelled deferred=1" in d.log_text())
        d.stop()


def test_store_retry_gives_up():
    """--store-retry-for: a trained result that cannot be stored is kept
    that long, then the job is stored failed, saying so, and its last
    checkpoint stays in the database (docs/OPERATIONS.md, Full disk)."""
    with Tmpfs(os.path.join(WORK, "giveup-fs"), 24 << 20) as fs:
        if not skip_unless_mounted(fs, "--store-retry-for"):
            return
        d = start("giveup", db=os.path.join(fs.path, "pendulumd.db"),
                  args=["--workers", "1", "--min-free-disk", "0", "--store-retry-for", "1",
                        "--checkpoint-interval", "0.5"])
        spec = dict(TINY_TRAINING, simulation=SIM, network={"hidden_layers": 2, "width": 64},
                    training=dict(TINY_TRAINING["training"], pretrain_epochs=16000, physics_epochs=200))
        st, _, m = d.json("POST", "/v1/models", spec)
        check("job queued", st == 202, (st, m))
        deadline = time.time() + 60
        while time.time() < deadline and "ok=1" not in "".join(
                l for l in d.log_text().splitlines() if "event=job_checkpoint" in l):
            time.sleep(0.05)
        fs.fill()
        deadline = time.time() + 60
        while time.time() < deadline and not any("event=job_store_retry" in l and "state=failed" in l
                                                 for l in d.log_text().splitlines()):
            time.sleep(0.2)
        retries = [l for l in d.log_text().splitlines() if "event=job_store_retry" in l]
        check("the result was retried, then given up after --store-retry-for (state=failed retried)",
              any("state=succeeded" in l for l in retries) and any("state=failed" in l for l in retries),
              retries[-4:])
        fs.free()
        doc = wait_ended(d, m["id"], 30, still=("running",))
        err = doc.get("error") or ""
        check("the job ends failed with a message naming --store-retry-for and the kept checkpoint",
              doc.get("status") == "failed" and "--store-retry-for" in err and "checkpoint" in err
              and "kept" in err, (doc.get("status"), err))
        check("the job is not left running without its worker", metric(d, "pendulumd_workers_busy") == 0)
        d.stop()
        con = sqlite3.connect(d.db)
        try:
            row = con.execute("SELECT count(*), max(length(c.state)) FROM checkpoints c JOIN jobs j ON j.id = c.job_id"
                              " WHERE j.model_id = ?", (m["id"],)).fetchone()
        finally:
            con.close()
        check("its last checkpoint is kept in the database (checkpoints row)", row[0] == 1 and row[1] > 0, row)


def test_db_replaced():
    d = start("replaced", args=["--workers", "0"])
    st, _, _ = d.json("POST", "/v1/simulations", SIM)
    os.rename(d.db, d.db + ".moved")
    shutil.copy(d.db + ".moved", d.db)
    st, _, doc = d.json("GET", "/readyz", auth=False)
    check("database file replaced under the daemon: /readyz 503 saying so",
          st == 503 and "replaced" in doc.get("detail", ""), (st, doc))
    st, h, doc = d.json("POST", "/v1/simulations", SIM)
    check("and writes fail loudly (503 problem with Retry-After), not into the old file",
          st == 503 and is_problem(h, doc, 503) and "replaced" in doc["detail"] and "retry-after" in h, (st, doc))
    os.unlink(d.db)
    st, _, doc = d.json("GET", "/readyz", auth=False)
    check("database file removed: /readyz 503", st == 503, (st, doc))
    d.stop()


SECTIONS = [test_token_file_checks, test_scopes, test_whoami_without_auth, test_http_details,
            test_refused_connections_aggregated, test_deadlines_many_addresses, test_queue_bound, test_large_replies_shared,
            test_compare_obeys_max_steps,
            test_history_downsampled, test_training_memory_by_id, test_model_while_simulation_deleted,
            test_disk_floor, test_full_disk, test_job_result_kept_on_full_disk, test_cancel_queued_on_full_disk,
            test_store_retry_gives_up, test_db_replaced]


def main():
    global WORK
    if not os.path.exists(BIN):
        print("no binary at " + BIN)
        print("faults: 0 passed, 1 failed")
        return 1
    WORK = tempfile.mkdtemp(prefix="pendulumd-faults-")
    only = os.environ.get("FAULTS_ONLY")
    try:
        for fn in SECTIONS:
            if only and only not in fn.__name__:
                continue
            try:
                fn()
            except Exception:
                check(fn.__name__, False, traceback.format_exc())
    finally:
        kill_all(daemons)
        sanitized = [d.log_path for d in daemons if "Sanitizer" in d.log_text() or "runtime error:" in d.log_text()]
        check("no sanitizer report in any daemon's log (a SAN=1 build)", not sanitized, sanitized)
        if TALLY.failed == 0:
            shutil.rmtree(WORK, ignore_errors=True)
        else:
            print("logs kept in " + WORK)
    print("faults: %d passed, %d failed" % (TALLY.passed, TALLY.failed))
    return 1 if TALLY.failed else 0


if __name__ == "__main__":
    sys.exit(main())
