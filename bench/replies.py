"""replies.py BUILD_DIR: large replies under concurrency (make bench section).

Starts `pendulumd serve` on a loopback port with a fresh database, stores
one 100,000-point simulation, then lets 60 connections fetch it at once
(twice each) while another polls /readyz every 50 ms. Prints the daemon's
RSS before, at its peak and 5 s after, and the /readyz latencies (median,
max) during the fetches. BENCH_REPLIES_CONNS overrides 60.
"""
import http.client
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "http"))
from pdclient import Daemon  # noqa: E402

CONNS = int(os.environ.get("BENCH_REPLIES_CONNS", "60"))


def rss_mib(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return -1


def fetch(port, path, out):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    try:
        for _ in range(2):
            c.request("GET", path)
            r = c.getresponse()
            out.append((r.status, len(r.read())))
    except (OSError, http.client.HTTPException) as e:
        out.append((type(e).__name__, 0))  # the daemon closed the connection
    finally:
        c.close()


def main():
    build = sys.argv[1] if len(sys.argv) > 1 else "build"
    binary = os.path.join(os.path.abspath(build), "pendulumd")
    print("replies: %s" % binary)
    work = tempfile.mkdtemp(prefix="pendulumd-replies-")
    d = Daemon(binary, work, name="replies", args=["--workers", "0"]).start()
    try:
        st, _, doc = d.json("POST", "/v1/simulations", {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 100],
                                                         "n_points": 100000})
        assert st == 201, (st, doc)
        path = "/v1/simulations/" + doc["id"]
        before = rss_mib(d.proc.pid)
        done, lat, peak = [], [], [before]
        threads = [threading.Thread(target=fetch, args=(d.port, path, done)) for _ in range(CONNS)]
        stop = threading.Event()

        def watch():
            while not stop.is_set():
                t0 = time.monotonic()
                d.request("GET", "/readyz", auth=False, timeout=60)
                lat.append(time.monotonic() - t0)
                peak.append(rss_mib(d.proc.pid))
                stop.wait(0.05)
        w = threading.Thread(target=watch)
        t0 = time.monotonic()
        w.start()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall = time.monotonic() - t0
        stop.set()
        w.join()
        time.sleep(5)
        after = rss_mib(d.proc.pid)
        ok = [n for s, n in done if s == 200]
        print("replies: %d connections x 2 GET of a 100000-point simulation (%.1f MB each): %d x 200, "
              "%d failed, in %.2f s" % (CONNS, max(ok or [0]) / 1e6, len(ok), 2 * CONNS - len(ok), wall))
        print("replies: RSS before %.0f MiB, peak %.0f MiB, 5 s after %.0f MiB" % (before, max(peak), after))
        print("replies: /readyz during the fetches: median %.0f ms, max %.0f ms (%d probes)"
              % (1e3 * statistics.median(lat), 1e3 * max(lat), len(lat)))
    finally:
        d.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
