#!/usr/bin/env python3
"""The live operator page of wtsim-controller --http, on the real pair in the VM, from the host.

    run_live_page_vm.py BUILD_DIR [--kernel stock|rt] [--out DIR] [--clients N]

tests/e2e/live_page_in_vm.sh runs the pair inside vcan-setup/vm-run --forward PORT:8080; this
script, on the host, follows the controller's clock (its /api/status time_s) through four phases:
  A  [5, 25) s        no page open (this script polls /api/status twice a second);
  S  from 25 s, 15 s  N clients reading /api/stream (the server's own cost in the VM);
  B  then, 15 s       N headless chromium clients (default 5) on the live page (the server's
                      cost and the browsers' rendering on the host's CPUs, beside the VM's);
  C  then             hostile clients: a stream that is never read, 40 idle connections, a 20 kB
                      header, an unknown path, a POST; and one watching browser that checks the
                      cycle count advances, every chart has points and the fault shows;
  the sensor freezes at FREEZE_S (240 s): the controller trips, and the page must show it. (At
  150 s, 5 chromium starts under software emulation once took until after the freeze.)
Asserted (the functional part): the clients were counted, each refusal is the right status, the
server answered throughout, the controller tripped on the frozen sensor at the time offline says
and stopped cleanly, its memory stayed bounded. Reported, not asserted (latency is a figure, not a
test): wake-up latency and SYNC-to-command in phase A (and its two halves, the run-to-run noise)
against phase B, from the controller's own telemetry. Screenshots: live-running.png (phase B),
live-fault.png (the trip), in DIR.
"""
import argparse
import csv
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))
sys.path.insert(0, os.path.join(root, "tests", "web"))
import browser  # noqa: E402

failures = []


def check(ok, msg):
    print(("ok:   " if ok else "FAIL: ") + msg)
    if not ok:
        failures.append(msg)


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def get(url, timeout=10):
    try:
        with urllib.request.urlopen(url, timeout=timeout) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()
    except Exception:  # noqa: BLE001 (refused, reset, a truncated answer: no answer)
        return None, b""


def raw(port, data, timeout=20.0):
    """Sends data, returns the status code of the answer (None: no answer)."""
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
            s.sendall(data)
            buf = b""
            while b"\r\n" not in buf:
                chunk = s.recv(4096)
                if not chunk:
                    break
                buf += chunk
            parts = buf.split(b" ", 2)
            return int(parts[1]) if len(parts) > 1 and parts[0].startswith(b"HTTP/") else None
    except (OSError, ValueError):
        return None


# The speed sensor's freeze (s of the run): after phases S, B and C, however slowly the browsers
# start (phase B began at 83 s in CI, once after 140 s).
FREEZE_S = 240


class Status:
    """The controller's /api/status, polled in the background."""

    def __init__(self, url):
        self.url = url
        self.last = None
        self.max_clients = 0
        self.errors_after_up = 0
        self._stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self._stop:
            try:
                self._poll()
            except Exception as e:  # noqa: BLE001 (keep polling; say what happened)
                print("status poll: %r" % e)
            time.sleep(0.5)

    def _poll(self):
        code, body = get(self.url + "api/status", timeout=5)
        if code == 200:
            self.last = json.loads(body)
            self.max_clients = max(self.max_clients, self.last.get("clients", 0))
        elif self.last is not None and not self.last.get("closed"):
            self.errors_after_up += 1

    def time(self):
        return self.last["time_s"] if self.last else -1.0

    def wait(self, pred, timeout, what):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.last is not None and pred(self.last):
                return self.last
            time.sleep(0.2)
        raise RuntimeError("timed out waiting for %s (last status: %s)" % (what, self.last))

    def stop(self):
        self._stop = True


class StreamReader:
    """A client of /api/stream that reads everything (what a browser's EventSource does, without
    the browser's rendering on the host's CPUs)."""

    def __init__(self, url):
        self.bytes = 0
        self.resp = None
        self.thread = threading.Thread(target=self._run, args=(url,), daemon=True)
        self.thread.start()

    def _run(self, url):
        try:
            self.resp = urllib.request.urlopen(url + "api/stream", timeout=30)
            while True:
                chunk = self.resp.read1(65536)
                if not chunk:
                    return
                self.bytes += len(chunk)
        except Exception:  # noqa: BLE001 (closed by close(), or the server went away)
            return

    def close(self):
        if self.resp is not None:
            try:
                self.resp.close()
            except Exception:  # noqa: BLE001
                pass
        self.thread.join(timeout=10)


def pct(xs, p):
    if not xs:
        return float("nan")
    s = sorted(xs)
    return s[min(len(s) - 1, max(0, int(p * len(s) + 0.999999) - 1))]


def figures(rows, t0, t1):
    w = [float(r["wakeup_latency_us"]) for r in rows if t0 <= float(r["time_s"]) < t1]
    c = [float(r["sync_to_command_us"]) for r in rows if t0 <= float(r["time_s"]) < t1]
    return {"cycles": len(w), "wake_p50": pct(w, 0.5), "wake_p99": pct(w, 0.99),
            "wake_max": max(w) if w else float("nan"), "s2c_p50": pct(c, 0.5),
            "s2c_p99": pct(c, 0.99), "s2c_max": max(c) if c else float("nan")}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--kernel", default="stock", choices=["stock", "rt"])
    ap.add_argument("--out")
    ap.add_argument("--clients", type=int, default=5)
    a = ap.parse_args()
    out = a.out or tempfile.mkdtemp(prefix="wtsim-live-vm.")
    os.makedirs(out, exist_ok=True)
    port = free_port()
    url = "http://127.0.0.1:%d/" % port
    with open(os.path.join(here, "live_page_in_vm.sh")) as f:
        scene = f.read()
    vm = subprocess.Popen(
        [os.path.join(root, "vcan-setup", "vm-run"), "--kernel", a.kernel, "--build",
         os.path.join(a.build, "src"), "--timeout", "900", "--forward", "%d:8080" % port,
         "--out", out, "--", "uname -v > $WTSIM_OUT/uname; freeze=%d; " % FREEZE_S + scene],
        stdout=open(os.path.join(out, "vm-run.log"), "w"), stderr=subprocess.STDOUT,
        start_new_session=True)
    st = Status(url)
    clients = []
    phase = {}
    try:
        st.wait(lambda s: s.get("state") == "running" and s["time_s"] >= 5, 600,
                "the controller running")
        phase["A"] = (5.0, 25.0)
        st.wait(lambda s: s["time_s"] >= 25, 120, "t = 25 s")
        # Phase S: N stream readers without browsers: the server's own cost in the VM.
        readers = [StreamReader(url) for _ in range(a.clients)]
        st.wait(lambda s: s.get("clients", 0) >= a.clients, 120, "%d stream readers" % a.clients)
        s_on = st.time()
        print("phase S: %d stream readers from t = %.1f s" % (a.clients, s_on))
        st.wait(lambda s: s["time_s"] >= s_on + 15, 120, "15 s with the readers")
        s_off = st.time()
        for r in readers:
            r.close()
        phase["S"] = (s_on, s_off)
        check(all(r.bytes > 0 for r in readers), "every stream reader got data (%s bytes)"
              % [r.bytes for r in readers])
        st.wait(lambda s: s.get("clients", 0) == 0, 60, "the readers gone")
        # Phase B: N browsers on the live page, started one after the other (N chromium starts
        # at once on a loaded 2-core host starved the VM for seconds); the phase begins when
        # all N are streaming. The browsers stand for operators' machines elsewhere on the
        # network: here they share the host's cores with the VM's software emulation of the
        # loop's CPU, so they run under SCHED_IDLE and take what CPU the VM leaves.
        for i in range(a.clients):
            b = browser.Browser(url, width=1280, height=1400, start_timeout_s=120, idle=True)
            clients.append(b)
            b.start()
            b.wait_for('document.body.dataset.ready === "1"', timeout_s=120)
        st.wait(lambda s: s.get("clients", 0) >= a.clients, 120, "%d streams" % a.clients)
        t_on = st.time()
        print("phase B: %d clients from t = %.1f s" % (a.clients, t_on))
        st.wait(lambda s: s["time_s"] >= t_on + 15, 120, "15 s with the clients")
        clients[0].screenshot(os.path.join(out, "live-running.png"))
        t_off = st.time()
        for b in clients:
            b.close()
        clients = []
        phase["B"] = (t_on, t_off)
        st.wait(lambda s: s.get("clients", 0) == 0, 60, "the clients gone")
        check(st.max_clients >= a.clients, "the page counted %d clients at once (%d browsers)"
              % (st.max_clients, a.clients))
        # Phase C: one watching browser, then hostile clients beside it.
        watcher = browser.Browser(url, width=1280, height=1400, start_timeout_s=120, idle=True)
        clients.append(watcher)
        watcher.start()
        watcher.wait_for('document.body.dataset.ready === "1"', timeout_s=120)
        print("phase C: the watcher from t = %.1f s" % st.time())
        c1 = watcher.evaluate('Number(document.getElementById("cycles").textContent)')
        watcher.wait_for('Number(document.getElementById("cycles").textContent) > %d' % c1,
                         timeout_s=30)
        c2 = watcher.evaluate('Number(document.getElementById("cycles").textContent)')
        check(c2 > c1, "the live page's cycle count advances (%d, then %d)" % (c1, c2))
        pts = watcher.evaluate('[...document.querySelectorAll(".chart")].map(c => '
                               'Number(c.dataset.points))')
        check(len(pts) == 4 and all(n > 0 for n in pts), "every live chart has points (%s)" % pts)
        t_c0 = st.time()
        stalled = socket.socket()
        stalled.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        stalled.connect(("127.0.0.1", port))
        stalled.sendall(b"GET /api/stream HTTP/1.1\r\nHost: x\r\n\r\n")  # and never read
        idle = []
        for _ in range(40):
            s = socket.socket()
            s.connect(("127.0.0.1", port))
            idle.append(s)
        # Through qemu's user networking each connection is connected again inside the VM,
        # where cpp-httplib's listen backlog is 5: a loaded host's VM takes its SYN retries
        # (1, 3, 7, ... s) and one request can time out. The server must answer (200, or 503
        # from a full queue) within two minutes, while the 40 stay open.
        t_idle, code, tries = time.monotonic(), None, 0
        while code is None and time.monotonic() - t_idle < 120:
            code, _ = get(url + "api/status", timeout=30)
            tries += 1
        check(code in (200, 503), "with 40 idle connections open, /api/status answers (%s, "
              "after %.1f s, %d request(s))" % (code, time.monotonic() - t_idle, tries))
        for s in idle:
            s.close()
        code = raw(port, b"GET /api/status HTTP/1.1\r\nHost: x\r\nX-Big: " + b"a" * 20000
                   + b"\r\n\r\n")
        check(code is not None and 400 <= code < 500, "a 20 kB header is refused (%s)" % code)
        code, _ = get(url + "no/such/page")
        check(code == 404, "an unknown path is 404 (%s)" % code)
        code = raw(port, b"POST /api/status HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\n\r\n{}")
        check(code == 405, "POST is refused: the page is read-only (%s)" % code)
        phase["C"] = (t_c0, st.time())
        watcher.wait_for('Number(document.getElementById("cycles").textContent) > %d' % c2,
                         timeout_s=60)
        check(True, "the cycle count still advances beside the hostile clients")
        watcher.wait_for('!document.getElementById("fault").hidden', timeout_s=300)
        cause = watcher.evaluate('document.getElementById("fault").dataset.cause')
        check(cause == "sensor_frozen", "the page shows the trip: %s" %
              watcher.evaluate('document.getElementById("fault").textContent'))
        watcher.wait_for('document.getElementById("state").textContent === "stopped"',
                         timeout_s=120)
        watcher.screenshot(os.path.join(out, "live-fault.png"))
        # Stopped, the status is final: the page's latency figures are /api/status's, and a
        # percentile beyond the histogram's range shows as "> range" (it is only bounded by the
        # max), not as a number.
        code, body = get(url + "api/status")
        lat = json.loads(body)["latency"] if code == 200 else {}

        def js0(v):  # Number.toFixed(0): a tie goes up
            return "%d" % math.floor(v + 0.5)

        def shown(h, v):
            return "> " + js0(h["range_us"]) if v > h["range_us"] else js0(v)

        if lat:
            w, s2c = lat["wakeup_us"], lat["sync_to_command_us"]
            want = ["p50 %s · p99 %s · max %s" % (shown(w, w["p50"]), shown(w, w["p99"]),
                                                  js0(w["max"])),
                    "p99 %s µs" % shown(s2c, s2c["p99"])]
            shown_js = ('[document.getElementById("latency-figures").textContent, '
                        'document.getElementById("s2c-figures").textContent]')
            try:  # the stream's last status may still be on its way
                watcher.wait_for("JSON.stringify(%s) === %s" % (shown_js, json.dumps(
                    json.dumps(want, ensure_ascii=False, separators=(",", ":")))), timeout_s=30)
            except browser.WaitTimeout:
                pass
            got = watcher.evaluate(shown_js)
            check(got == want, "the page's latency figures are the status's: %s (status: %s)"
                  % (got, want))
        else:
            check(False, "/api/status after the stop (%s)" % code)
        errors = watcher.console_errors()
        check(not errors, "no JavaScript error on the live page (%s)" % errors)
        code, _ = get(url + "api/status")
        check(code == 200, "the server answers after all that (%s)" % code)
        stalled.close()
    except (RuntimeError, browser.BrowserError) as e:
        check(False, str(e))
    finally:
        for b in clients:
            b.close()
        st.stop()
    try:
        rc = vm.wait(timeout=900)
    except subprocess.TimeoutExpired:
        os.killpg(vm.pid, signal.SIGKILL)
        rc = -1
    check(rc == 0, "vm-run exited %s" % rc)
    try:
        ctl = json.load(open(os.path.join(out, "controller.json")))
        crc = open(os.path.join(out, "controller.rc")).read().strip()
        rows = list(csv.DictReader(open(os.path.join(out, "telemetry.csv"))))
    except (OSError, ValueError) as e:
        check(False, "the VM left no controller summary or telemetry: %s" % e)
        return 1
    fault = ctl.get("fault") or {}
    check(crc == "3" and fault.get("cause") == "sensor_frozen",
          "the controller tripped on the frozen sensor (exit %s, %s)" % (crc, fault))
    # Offline, a freeze at F trips at F + 25 T or somewhat later (faults.yaml: [20.99, 22] for a
    # freeze at 20 s).
    lo, hi = FREEZE_S + 0.99, FREEZE_S + 2.0
    check(lo <= fault.get("at_s", 0) <= hi, "the trip at %.2f s, in [%.2f, %.2f] as offline"
          % (fault.get("at_s", 0), lo, hi))
    check(ctl.get("stopped_clean") is True, "the clean stop after the trip")
    http = ctl.get("http") or {}
    check(http.get("streams_opened", 0) >= a.clients + 2,
          "the server opened %s streams" % http.get("streams_opened"))
    rss = [int(line.split()[1]) for line in open(os.path.join(out, "rss.txt"))
           if len(line.split()) == 2]
    if rss:
        check(max(rss) - rss[min(5, len(rss) - 1)] < 32 * 1024,
              "the controller's memory bounded: VmRSS %d kB after start-up, at most %d kB"
              % (rss[min(5, len(rss) - 1)], max(rss)))
    # The figures.
    a0, a1 = phase.get("A", (5, 25))
    b0, b1 = phase.get("B", (0, 0))
    table = [("A: no page", figures(rows, a0, a1)),
             ("A, first half", figures(rows, a0, (a0 + a1) / 2)),
             ("A, second half", figures(rows, (a0 + a1) / 2, a1)),
             ("S: %d stream readers" % a.clients, figures(rows, *phase.get("S", (0, 0)))),
             ("B: %d browsers" % a.clients, figures(rows, b0, b1)),
             ("C: 1 browser, hostile clients", figures(rows, *phase.get("C", (0, 0))))]
    print("kernel: %s" % open(os.path.join(out, "uname")).read().strip())
    print("| phase | cycles | wake-up p50 | p99 | max | SYNC-to-command p50 | p99 | max (µs) |")
    print("|---|---|---|---|---|---|---|---|")
    for name, f in table:
        print("| %s | %d | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f |" % (
            name, f["cycles"], f["wake_p50"], f["wake_p99"], f["wake_max"], f["s2c_p50"],
            f["s2c_p99"], f["s2c_max"]))
    print("overruns %s, feedback missing %s, streams opened %s, dropped %s, bytes streamed %s"
          % (ctl.get("overruns"), ctl.get("feedback_missing"), http.get("streams_opened"),
             http.get("streams_dropped"), http.get("bytes_streamed")))
    with open(os.path.join(out, "latency.json"), "w") as f:
        json.dump(dict(table), f, indent=1)
    if not a.out:
        shutil.rmtree(out, ignore_errors=True)
    if failures:
        print("%d check(s) failed" % len(failures))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
