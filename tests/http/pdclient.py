"""pdclient.py: helpers for the daemon suite (standard library only).

Daemon starts `pendulumd serve` on a free loopback port with its own
database and log file, waits until /healthz answers, and stops it with
SIGTERM (or SIGKILL to test crash recovery). request() sends one HTTP
request on a fresh connection and returns (status, headers, body bytes).
"""
import http.client
import json
import os
import signal
import socket
import subprocess
import time


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Daemon:
    def __init__(self, binary, workdir, name="d", db=None, args=(), env=None, token=None):
        self.binary = binary
        self.workdir = workdir
        self.db = db or os.path.join(workdir, name, "pendulumd.db")
        self.log_path = os.path.join(workdir, name + ".log")
        self.args = list(args)
        self.env = dict(os.environ, **(env or {}))
        self.token = token
        self.proc = None
        self.port = None

    def start(self, wait=True):
        self.port = free_port()
        self.log = open(self.log_path, "ab")
        cmd = [self.binary, "serve", "--listen", "127.0.0.1:%d" % self.port, "--db", self.db]
        self.proc = subprocess.Popen(cmd + self.args, stderr=self.log, stdout=self.log, env=self.env)
        if wait:
            self.wait_healthy()
        return self

    def wait_healthy(self, timeout=20):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError("daemon exited with %s: %s" % (self.proc.returncode, self.log_text()[-2000:]))
            try:
                st, _, _ = self.request("GET", "/healthz", auth=False, timeout=1)
                if st == 200:
                    return
            except OSError:
                pass
            time.sleep(0.05)
        raise RuntimeError("daemon did not become healthy: " + self.log_text()[-2000:])

    def wait_done(self, path, timeout=120):
        """GET path until its status leaves queued/running; the last document."""
        deadline = time.time() + timeout
        doc = None
        while time.time() < deadline:
            st, _, doc = self.json("GET", path)
            if st == 200 and doc.get("status") not in ("queued", "running"):
                return doc
            time.sleep(0.2)
        return doc

    def stop(self, sig=signal.SIGTERM, timeout=60):
        if not self.proc or self.proc.poll() is not None:
            return self.proc.returncode if self.proc else None
        self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        self.log.close()
        return rc

    def kill9(self):
        return self.stop(signal.SIGKILL)

    def log_text(self):
        try:
            with open(self.log_path, "rb") as f:
                return f.read().decode("utf-8", "replace")
        except OSError:
            return ""

    def request(self, method, path, body=None, headers=None, auth=True, timeout=120, ctype=None):
        h = dict(headers or {})
        if auth and self.token and "Authorization" not in h:
            h["Authorization"] = "Bearer " + self.token
        if isinstance(body, (dict, list)):
            body = json.dumps(body).encode()
            h.setdefault("Content-Type", "application/json")
        elif isinstance(body, str):
            body = body.encode()
        if ctype:
            h["Content-Type"] = ctype
        c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
        try:
            c.request(method, path, body=body, headers=h)
            r = c.getresponse()
            data = r.read()
            return r.status, {k.lower(): v for k, v in r.getheaders()}, data
        finally:
            c.close()

    def json(self, method, path, body=None, **kw):
        st, h, data = self.request(method, path, body, **kw)
        try:
            doc = json.loads(data) if data else None
        except ValueError:
            doc = None
        return st, h, doc


def raw_exchange(port, payload, read_timeout=10):
    """Send raw bytes (a hand-made request), return the raw response."""
    s = socket.create_connection(("127.0.0.1", port), timeout=read_timeout)
    try:
        s.sendall(payload)
        out = b""
        while True:
            try:
                chunk = s.recv(65536)
            except (ConnectionResetError, socket.timeout):
                break
            if not chunk:
                break
            out += chunk
        return out
    finally:
        s.close()


def kill_all(daemons):
    """Kill what a suite left running (after a failure)."""
    for d in daemons:
        if d.proc and d.proc.poll() is None:
            d.proc.kill()
            d.proc.wait()


class Tally:
    """One line per check ("ok   NAME" or "FAIL NAME: DETAIL") and the counts."""

    def __init__(self, limit=None):
        self.passed = self.failed = 0
        self.limit = limit  # characters of a failure's detail printed, None: all

    def check(self, name, cond, detail=""):
        if cond:
            self.passed += 1
            print("ok   " + name)
        else:
            self.failed += 1
            print("FAIL %s: %s" % (name, str(detail)[:self.limit] if self.limit else detail))
        return cond
