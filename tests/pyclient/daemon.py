"""daemon.py: a real `pendulumd serve` for the client suites (stdlib only).

As a module: Daemon(build_dir, workdir, token=None).start() listens on a
free loopback port with its own SQLite file in workdir; .url, .stop().

As a command, for suites written in other languages:

    python3 tests/pyclient/daemon.py BUILD_DIR [--token] -- CMD ARG...

starts a daemon in a temporary folder, runs CMD with PENDULUMD_URL (and
PENDULUMD_TOKEN with --token) in its environment, stops the daemon and
exits with CMD's status. The daemon's log is printed when CMD fails.
"""
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Daemon:
    def __init__(self, build_dir, workdir, token=None, args=()):
        self.binary = os.path.abspath(os.path.join(build_dir, "pendulumd"))
        self.workdir = workdir
        self.token = token
        self.args = list(args)
        self.proc = None
        self.url = None
        self.log_path = os.path.join(workdir, "pendulumd.log")

    def start(self, timeout=20):
        port = free_port()
        cmd = [self.binary, "serve", "--listen", "127.0.0.1:%d" % port,
               "--db", os.path.join(self.workdir, "db", "pendulumd.db")] + self.args
        if self.token:
            path = os.path.join(self.workdir, "token")
            with open(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600), "w") as f:
                f.write(self.token + "\n")
            cmd += ["--api-token-file", path]
        self.log = open(self.log_path, "ab")
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=self.log)
        self.url = "http://127.0.0.1:%d" % port
        deadline = time.time() + timeout
        while time.time() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError("pendulumd exited with %s:\n%s" % (self.proc.returncode, self.log_text()))
            try:
                with urllib.request.urlopen(self.url + "/healthz", timeout=1) as r:
                    if r.status == 200:
                        return self
            except OSError:
                time.sleep(0.05)
        self.stop()
        raise RuntimeError("pendulumd did not answer /healthz:\n" + self.log_text())

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc:
            self.log.close()
        return self.proc.returncode if self.proc else None

    def log_text(self):
        try:
            with open(self.log_path, "rb") as f:
                return f.read().decode("utf-8", "replace")[-4000:]
        except OSError:
            return ""


def main(argv):
    if "--" not in argv or len(argv) < 3:
        sys.stderr.write("usage: daemon.py BUILD_DIR [--token] -- CMD ARG...\n")
        return 2
    sep = argv.index("--")
    opts, cmd = argv[1:sep], argv[sep + 1:]
    build = opts[0]
    token = "dashboard-test-token-0123456789" if "--token" in opts else None
    with tempfile.TemporaryDirectory(prefix="pendulumd-") as tmp:
        d = Daemon(build, tmp, token=token).start()
        env = dict(os.environ, PENDULUMD_URL=d.url)
        if token:
            env["PENDULUMD_TOKEN"] = token
        try:
            rc = subprocess.call(cmd, env=env)
        except KeyboardInterrupt:
            rc = 130
        finally:
            d.stop()
        if rc:
            sys.stderr.write("---- pendulumd log (tail)\n" + d.log_text() + "\n")
        return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv))
