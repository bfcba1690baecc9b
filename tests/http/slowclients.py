"""slowclients.py: slow and idle clients cannot stall the daemon (a section of suite.py).

Behind a proxy every client has the proxy's address, so one address holding
thousands of connections is normal. The daemon gets 2000 connections that
send nothing and 50 that send a header one byte a second, all from
127.0.0.1, with its default limits; then, from the same address, /healthz
and a 1000-point POST /v1/simulations must each answer within 1 s (the
failure this guards against is a stall of the connection timeout, 30 s, or
a refusal; a healthy daemon answers in milliseconds), the daemon's RSS must
stay under 200 MiB, it must hold every connection with a handful of
threads, and the header deadline (--header-timeout, 10 s by default) must
close the trickling connections although each sends a byte a second.
Loopback only; every wait is bounded; about 15 s.
"""
import os
import resource
import socket
import threading
import time

IDLE = 2000
TRICKLE = 50
HEADER_TIMEOUT = 10  # the daemon's default --header-timeout
RSS_LIMIT_KIB = 200 * 1024
ANSWER_S = 1.0
TRICKLED = b"POST /v1/simulations HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n" \
           b"Content-Length: 60\r\nX-Slow: " + b"s" * 40 + b"\r\n\r\n"


def raise_nofile():
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    want = IDLE + TRICKLE + 256
    if soft < want:
        resource.setrlimit(resource.RLIMIT_NOFILE, (min(hard, max(want, soft)), hard))
    return resource.getrlimit(resource.RLIMIT_NOFILE)[0] >= want


def connect_all(port, n):
    socks = []
    for _ in range(n):
        s = socket.create_connection(("127.0.0.1", port), timeout=5)
        s.setblocking(False)
        socks.append(s)
    return socks


def is_open(s):
    """The peer has not closed s (nothing to read yet, no EOF, no reset)."""
    try:
        return s.recv(1, socket.MSG_PEEK) != b""
    except BlockingIOError:
        return True
    except OSError:
        return False


def proc_status(pid, key):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    return -1


def daemon_sockets(pid):
    n = 0
    for fd in os.listdir("/proc/%d/fd" % pid):
        try:
            n += os.readlink("/proc/%d/fd/%s" % (pid, fd)).startswith("socket:")
        except OSError:
            pass
    return n


def threads(pid):
    """(name, nice) of every thread of pid."""
    out = []
    for tid in os.listdir("/proc/%d/task" % pid):
        try:
            with open("/proc/%d/task/%s/comm" % (pid, tid)) as f:
                name = f.read().strip()
            with open("/proc/%d/task/%s/stat" % (pid, tid)) as f:
                nice = int(f.read().rsplit(")", 1)[1].split()[16])
            out.append((name, nice))
        except (OSError, ValueError, IndexError):
            pass
    return out


class Trickler(threading.Thread):
    """Sends TRICKLED one byte a second on each socket until stopped."""

    def __init__(self, socks):
        super().__init__(daemon=True)
        self.socks = socks
        self.stop = threading.Event()

    def run(self):
        for k in range(len(TRICKLED)):
            if self.stop.is_set():
                return
            for s in self.socks:
                try:
                    s.send(TRICKLED[k:k + 1])
                except OSError:
                    pass  # closed by the daemon: what the test waits for
            self.stop.wait(1.0)


def timed(d, method, path, body=None):
    t0 = time.monotonic()
    try:
        st, _, _ = d.request(method, path, body, timeout=10)
    except OSError as e:
        st = repr(e)
    return st, time.monotonic() - t0


def test_slow_clients(start, check):
    if not check("the test may open %d sockets (RLIMIT_NOFILE)" % (IDLE + TRICKLE), raise_nofile()):
        return
    d = start("slow")
    pid = d.proc.pid
    idle, trickle, tr = [], [], None
    try:
        t_open = time.monotonic()
        idle = connect_all(d.port, IDLE)
        trickle = connect_all(d.port, TRICKLE)
        tr = Trickler(trickle)
        tr.start()
        deadline = time.monotonic() + 5
        while daemon_sockets(pid) < IDLE + TRICKLE and time.monotonic() < deadline:
            time.sleep(0.1)
        held = daemon_sockets(pid)
        check("the daemon holds %d connections from one address" % (IDLE + TRICKLE),
              held >= IDLE + TRICKLE, held)
        sim = {"y0": [0.3, 1.0, 0, 0], "t_span": [0, 10], "n_points": 1000}
        got = [timed(d, "GET", "/healthz") for _ in range(3)]
        got += [timed(d, "POST", "/v1/simulations", sim) for _ in range(3)]
        print("     healthz %s s, simulate 1000 points %s s (with %d idle, %d trickling)"
              % (" ".join("%.3f" % t for _, t in got[:3]), " ".join("%.3f" % t for _, t in got[3:]),
                 IDLE, TRICKLE))
        check("/healthz answers 200 within %g s, three times" % ANSWER_S,
              all(st == 200 and t < ANSWER_S for st, t in got[:3]), got[:3])
        check("POST /v1/simulations (1000 points) answers 201 within %g s, three times" % ANSWER_S,
              all(st == 201 and t < ANSWER_S for st, t in got[3:]), got[3:])
        rss = proc_status(pid, "VmRSS")
        print("     daemon VmRSS %.1f MiB, %d threads" % (rss / 1024.0, proc_status(pid, "Threads")))
        check("daemon RSS under 200 MiB with %d connections" % (IDLE + TRICKLE), 0 < rss < RSS_LIMIT_KIB, rss)
        th = threads(pid)
        loops = [n for n, nice in th if n.startswith("MHD")]
        check("connections cost no thread each (%d threads)" % len(th), 0 < len(th) < 32, th)
        check("the loops run at nice 0, a training worker at nice 10",
              loops and all(nice == 0 for n, nice in th if n.startswith("MHD"))
              and any(nice == 10 for _, nice in th), th)
        still = sum(is_open(s) for s in idle + trickle)
        check("every connection is still open before the header deadline",
              time.monotonic() - t_open >= HEADER_TIMEOUT - 1 or still == IDLE + TRICKLE, still)
        # The deadline: trickling resets an inactivity timeout, not a deadline.
        limit, first = t_open + HEADER_TIMEOUT + 5, None
        while time.monotonic() < limit:
            closed = sum(not is_open(s) for s in trickle)
            if closed and first is None:
                first = time.monotonic() - t_open
            if closed == TRICKLE:
                break
            time.sleep(0.2)
        check("the header deadline closes all %d trickling connections (first after %s s, "
              "default %d s)" % (TRICKLE, "%.1f" % first if first else "-", HEADER_TIMEOUT),
              closed == TRICKLE and first >= HEADER_TIMEOUT - 0.5, (closed, first))
        check("and the idle ones", sum(is_open(s) for s in idle) == 0)
        check("header_timeout logged", "event=header_timeout" in d.log_text(), d.log_text()[-500:])
        st, _, _ = d.request("GET", "/healthz", timeout=10)
        check("the daemon answers afterwards", st == 200, st)
    finally:
        if tr:
            tr.stop.set()
            tr.join(5)
        for s in idle + trickle:
            s.close()
        d.stop()
