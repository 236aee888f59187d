#!/usr/bin/env python3
"""The live operator page's charts in headless chromium, fed a run as a stream.

    live_page_test.py WTSIM_BIN SOURCE_DIR ARTEFACT_DIR

A page-level test of the live mode (the live end to end test, on the real pair in the VM, is
tests/e2e/run_live_page_vm.py): Table 1 as configured (M = 10, 300 s from rest, whose speed
rises to 150 rad/s at 213 s, past its first minute's range) is recorded with the real wtsim, and
`wtsim view` of it gives the page as built into the program, dygraphs and the run's points
(/api/series). A small local server then plays the live side: /api/status says "live" with the
history of wtsim-controller --http (60 s), and /api/stream sends the points in 10 s "points"
events, the next one only once chromium has drawn the last, then "end". After every event,
checked from the page (charts.py): each chart's x range spans exactly its data, the last 60 s at
most, ending at the newest point; its y range contains the data in it, which fill at least half
of it; their min and max points show, nothing drawn over them. And no JavaScript error.
Screenshot: ARTEFACT_DIR/live-follow.png, just after the run's top speed.
"""
import http.server
import json
import os
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import browser  # noqa: E402
import charts  # noqa: E402

HISTORY_S = 60.0  # wtsim-controller --http's
CHUNK_S = 10.0


def fail(msg):
    print("FAIL: " + msg, flush=True)
    sys.exit(1)


def get(url):
    with urllib.request.urlopen(url, timeout=20) as r:
        return r.read()


def from_view(wtsim, run):
    """The page, dygraphs and the run's series, as `wtsim view` serves them."""
    p = subprocess.Popen([wtsim, "view", run, "--http", "127.0.0.1:0"], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    try:
        line = p.stdout.readline()
        if " at http://" not in line:
            fail("wtsim view did not say where it serves: " + line)
        url = line.split(" at ")[-1].strip()
        files = {path: get(url + path.lstrip("/")) for path in
                 ("/", "/dygraph.min.js", "/dygraph.min.css")}
        series = json.loads(get(url + "api/series"))
    finally:
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=20)
    return files, series


class Live:
    """The live side of the page: its files, a live status, and a stream fed by push()."""

    def __init__(self, files):
        self.files = files
        self.events = queue.Queue()
        self.streams = 0
        live = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def reply(self, body, ctype):
                self.send_response(200)
                self.send_header("Content-Type", ctype)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def do_GET(self):
                path = self.path.split("?")[0]
                types = {"/": "text/html; charset=utf-8", "/dygraph.min.js":
                         "application/javascript", "/dygraph.min.css": "text/css"}
                if path in types:
                    return self.reply(live.files[path], types[path])
                if path == "/api/status":
                    return self.reply(json.dumps({
                        "mode": "live", "state": "running", "title": "live page test",
                        "history_s": HISTORY_S}).encode(), "application/json")
                if path == "/api/stream":
                    live.streams += 1
                    self.send_response(200)
                    self.send_header("Content-Type", "text/event-stream")
                    self.send_header("Cache-Control", "no-store")
                    self.end_headers()
                    while True:
                        e = live.events.get()
                        if e is None:
                            self.wfile.write(b"event: end\ndata: {}\n\n")
                            self.wfile.flush()
                            return
                        self.wfile.write(b"event: points\ndata: " + e + b"\n\n")
                        self.wfile.flush()
                self.send_response(404)
                self.end_headers()

        self.http = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.http.daemon_threads = True
        self.thread = threading.Thread(target=self.http.serve_forever, daemon=True)
        self.thread.start()
        self.url = "http://127.0.0.1:%d/" % self.http.server_address[1]

    def push(self, points):
        self.events.put(json.dumps(points).encode())

    def end(self):
        self.events.put(None)

    def close(self):
        self.http.shutdown()
        self.http.server_close()


def main():
    if len(sys.argv) != 4:
        print(__doc__)
        return 2
    wtsim, src, artefacts = sys.argv[1:]
    os.makedirs(artefacts, exist_ok=True)
    table1 = os.path.abspath(os.path.join(src, "config/scenarios/table1.yaml"))
    with tempfile.TemporaryDirectory(prefix="wtsim-live-page-test.") as d:
        run = os.path.join(d, "table1")
        subprocess.run([wtsim, "simulate", table1, "--out", run], check=True,
                       stdout=subprocess.DEVNULL)
        files, series = from_view(wtsim, run)
    t = series["t"]
    speeds = [v for v in series["speed"] if v is not None]
    top = max(range(len(t)), key=lambda i: series["speed"][i]
              if series["speed"][i] is not None else float("-inf"))
    live = Live(files)
    try:
        with browser.Browser(live.url) as b:
            b.wait_for('document.body.dataset.mode === "live" && charts.length === 4',
                       timeout_s=30)
            problems, first, shot, n, i = [], None, False, 0, 0
            while i < len(t):
                j = i
                while j < len(t) and t[j] < t[i] + CHUNK_S:
                    j += 1
                live.push({k: v[i:j] for k, v in series.items()})
                newest = t[j - 1]
                b.wait_for('charts.every(c => c.g.numRows() > 1 && '
                           'Math.abs(c.g.xAxisRange()[1] - %r) < 1e-9)' % newest, timeout_s=30)
                got = charts.ranges(b)
                if first is None:
                    first = [c for c in got if c["id"] == "speed"][0]["y"]
                problems += charts.problems_of(got, "live, newest point at %.2f s" % newest,
                                               history_s=HISTORY_S, last_t=newest)
                n += 1
                if not shot and j > top:
                    b.screenshot(os.path.join(artefacts, "live-follow.png"))
                    shot = True
                i = j
            live.end()
            b.wait_for("ended", timeout_s=30)
            if max(speeds) <= first[1]:
                fail("the speed (at most %.1f rad/s) never leaves the first event's y range %s: "
                     "nothing to follow" % (max(speeds), first))
            if problems:
                fail("%d problems after %d events; the first ones:\n  %s" %
                     (len(problems), n, "\n  ".join(problems[:8])))
            if live.streams != 1:
                fail("the page opened %d streams, expected 1" % live.streams)
            errors = b.console_errors()
            if errors:
                fail("JavaScript errors on the live page: %s" % errors)
    finally:
        live.close()
    print("live_page_test: the charts follow the streamed Table 1 run after each of %d events; "
          "its speed rises to %.1f rad/s past the first event's y range [%.1f, %.1f]; "
          "screenshot in %s" % (n, max(speeds), first[0], first[1], artefacts), flush=True)
    return 0


if __name__ == "__main__":
    t0 = time.monotonic()
    rc = main()
    print("%.1f s" % (time.monotonic() - t0))
    sys.exit(rc)
