#!/usr/bin/env python3
"""Self-test of tests/web/browser.py against a local server-sent-events page.

Starts a stdlib ThreadingHTTPServer on 127.0.0.1 (port 0) serving
  /        an HTML page whose EventSource on /stream appends each count to a
           div and sets its data-count attribute,
  /stream  "data: N\\n\\n" every 100 ms, forever,
  /throws  a page that calls console.error and throws,
and checks, with browser.Browser, that: the count advances, evaluate and its
errors work, wait_for times out with a clear error, a screenshot is a PNG of
the viewport's size, console_errors() is empty on the good page and reports
the bad one, chromium and its profile are gone after the context exits (also
on an exception and on an unreachable url), and the CLI works, two at once
with --hold. Waits are predicates with generous deadlines, never fixed sleeps.
Exit 0 on pass, 1 with a message on failure. Takes about 7 s here, 12 s
with both cores saturated by other work; a watchdog fails it after 120 s.
"""

import http.server
import json
import os
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import browser  # noqa: E402

PAGE = b"""<!doctype html>
<html><head><meta charset="utf-8"><title>selftest stream</title>
<style>body { font: 16px sans-serif; background: #fff; color: #222 }
#log span { margin-right: 4px }</style></head>
<body><h1>count stream</h1>
<div id="log" data-count="0"></div>
<script>
const log = document.getElementById('log');
const es = new EventSource('/stream');
es.onmessage = (e) => {
  const s = document.createElement('span');
  s.textContent = e.data;
  log.appendChild(s);
  if (log.childElementCount > 200) log.firstElementChild.remove();
  log.dataset.count = e.data;
};
</script></body></html>
"""

THROWS = b"""<!doctype html>
<html><head><meta charset="utf-8"><title>throws</title></head>
<body><p>this page fails</p>
<script>
console.error('selftest-console-error', 7);
setTimeout(() => { throw new Error('selftest-boom'); }, 0);
</script></body></html>
"""

STOP = threading.Event()
STREAMS = {"now": 0, "max": 0}
STREAMS_LOCK = threading.Lock()


class Handler(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args):
        pass

    def _send(self, body, ctype="text/html; charset=utf-8", status=200):
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def do_GET(self):
        path = self.path.split("?")[0]
        if path == "/":
            self._send(PAGE)
        elif path == "/throws":
            self._send(THROWS)
        elif path == "/favicon.ico":
            self.send_response(204)
            self.end_headers()
        elif path == "/stream":
            self.stream()
        else:
            self._send(b"not found", "text/plain", 404)

    def stream(self):
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        with STREAMS_LOCK:
            STREAMS["now"] += 1
            STREAMS["max"] = max(STREAMS["max"], STREAMS["now"])
        try:
            n = 0
            while not STOP.is_set():
                n += 1
                self.wfile.write(f"data: {n}\n\n".encode())
                self.wfile.flush()
                STOP.wait(0.1)
        except (BrokenPipeError, ConnectionResetError, OSError):
            pass
        finally:
            with STREAMS_LOCK:
                STREAMS["now"] -= 1


class Failure(Exception):
    pass


def check(cond, msg):
    if not cond:
        raise Failure(msg)


def poll(fn, timeout_s, what):
    """Wait until fn() is truthy (every 50 ms) and return it."""
    deadline = time.monotonic() + timeout_s
    while True:
        v = fn()
        if v:
            return v
        if time.monotonic() > deadline:
            raise Failure(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.05)


def gone(pid, tmp):
    return not browser._group_running(pid) and not os.path.exists(tmp)


def _pgid(pid):
    try:
        return os.getpgid(pid)
    except OSError:
        return None


def _policy(pid):
    try:
        return os.sched_getscheduler(pid)
    except OSError:  # gone meanwhile
        return None


def count(b):
    return b.evaluate("Number(document.getElementById('log').dataset.count)")


def run(base):
    t0 = time.monotonic()
    step = lambda s: print(f"  {time.monotonic() - t0:5.1f}s {s}", flush=True)  # noqa: E731

    # 1. The stream page: the count advances, evaluate, screenshot, no errors.
    with browser.Browser(base + "/") as b:
        step(f"browser started in {b.start_seconds:.2f} s (pid {b.pid})")
        pid, tmp = b.pid, b._tmp
        check(b.alive(), "chromium is not alive after start")
        # Its singleton directory is in our temporary directory (TMPDIR), so that close()
        # removes it: with the system's TMPDIR every killed chromium left one in /tmp.
        check(any(n.startswith("org.chromium.") for n in os.listdir(tmp)),
              f"no org.chromium.* singleton directory in {tmp}: {os.listdir(tmp)}")
        first = b.wait_for("Number(document.getElementById('log').dataset.count) >= 1"
                           " && Number(document.getElementById('log').dataset.count)",
                           timeout_s=20)
        later = b.wait_for(f"Number(document.getElementById('log').dataset.count) > {first}"
                           " && Number(document.getElementById('log').dataset.count)",
                           timeout_s=20)
        check(isinstance(first, int) and isinstance(later, int) and later > first,
              f"count did not advance: {first!r} then {later!r}")
        step(f"count advanced {first} -> {later}")
        check(b.evaluate("1 + 2") == 3, "evaluate('1 + 2') != 3")
        check(b.evaluate("document.title") == "selftest stream", "wrong document.title")
        check(b.evaluate("({a: [1, 'x', null], b: true})") == {"a": [1, "x", None], "b": True},
              "evaluate did not return an object by value")
        check(b.evaluate("undefined") is None, "undefined is not None")
        check(b.evaluate("new Promise(r => setTimeout(() => r('late'), 50))") == "late",
              "evaluate did not await a promise")
        check(b.evaluate("[innerWidth, innerHeight]") == [1280, 1600],
              f"viewport is {b.evaluate('[innerWidth, innerHeight]')}, not 1280x1600")
        spans = b.evaluate("document.querySelectorAll('#log span').length")
        check(spans >= 2, f"only {spans} spans appended")
        try:
            b.evaluate("no_such_function()")
            raise Failure("evaluate of a throwing expression did not raise")
        except browser.JSError as e:
            check("no_such_function" in str(e), f"JSError without the cause: {e}")
        node = b.wait_for("document.getElementById('log')", timeout_s=10)
        check(node == "[object HTMLDivElement]", f"wait_for on a node returned {node!r}")
        t = time.monotonic()
        try:
            b.wait_for("document.getElementById('nothing').dataset.x", timeout_s=0.5)
            raise Failure("wait_for on a false predicate did not time out")
        except browser.WaitTimeout as e:
            check("TypeError" in str(e) and "nothing" in str(e),
                  f"WaitTimeout does not tell the last error: {e}")
        check(time.monotonic() - t < 8, "wait_for(timeout_s=0.5) took far too long")
        step("evaluate / wait_for checked")
        fd, png = tempfile.mkstemp(suffix=".png", prefix="browser-selftest-")
        os.close(fd)
        try:
            b.screenshot(png)
            with open(png, "rb") as f:
                data = f.read()
        finally:
            if os.path.exists(png):
                os.unlink(png)
        check(data[:8] == b"\x89PNG\r\n\x1a\n", f"screenshot is not a PNG: {data[:8]!r}")
        check(data[12:16] == b"IHDR", "PNG without IHDR")
        w, h = struct.unpack(">II", data[16:24])
        check((w, h) == (1280, 1600), f"screenshot is {w}x{h}, not 1280x1600")
        check(3000 < len(data) < 20_000_000, f"implausible PNG size {len(data)}")
        step(f"screenshot {w}x{h}, {len(data)} bytes")
        # The stream still runs after all this.
        c = count(b)
        b.wait_for(f"Number(document.getElementById('log').dataset.count) > {c}", timeout_s=20)
        check(b.console_errors() == [], f"console errors on the good page: {b.console_errors()}")
        if b.log_errors():
            print(f"  (log errors, not checked: {b.log_errors()})")
    check(poll(lambda: gone(pid, tmp), 10, "chromium and its profile to go"),
          "chromium left behind")
    step("closed: chromium group and profile gone")

    # 2. A page that throws is reported.
    with browser.Browser(base + "/throws") as b:
        errs = poll(lambda: len(b.console_errors()) >= 2 and b.console_errors(), 20,
                    "the throwing page's two errors")
        text = "\n".join(errs)
        check("selftest-boom" in text and "Uncaught" in text,
              f"uncaught exception not reported: {errs}")
        check("selftest-console-error 7" in text, f"console.error not reported: {errs}")
    step(f"throwing page reported: {[e.splitlines()[0] for e in errs]}")

    # 3. An exception inside the with-block still kills chromium; and idle=True runs chromium
    # and every process it starts under SCHED_IDLE (the pid is chromium's: chrt execs it).
    try:
        with browser.Browser(base + "/", idle=True) as b:
            pid, tmp = b.pid, b._tmp
            with open(f"/proc/{pid}/comm") as f:
                comm = f.read().strip()
            check(comm != "chrt", "the pid is chrt's, not chromium's")
            group = [int(d) for d in os.listdir("/proc") if d.isdigit() and _pgid(int(d)) == pid]
            pols = {q: _policy(q) for q in group}
            check(len(group) >= 2 and all(v in (os.SCHED_IDLE, None) for v in pols.values())
                  and pols[pid] == os.SCHED_IDLE,
                  f"Browser(idle=True): not every process under SCHED_IDLE ({pols})")
            raise KeyError("deliberate")
    except KeyError:
        pass
    check(poll(lambda: gone(pid, tmp), 10, "chromium to go after an exception"), "left behind")

    # 4. An unreachable url raises BrowserError, and nothing is left behind.
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    dead = s.getsockname()[1]
    s.close()
    b = browser.Browser(f"http://127.0.0.1:{dead}/")
    try:
        with b:
            raise Failure("opening a closed port did not raise")
    except browser.BrowserError as e:
        check("ERR_CONNECTION_REFUSED" in str(e), f"unexpected error: {e}")
    check(b.pid is not None and poll(lambda: not browser._group_running(b.pid), 10,
                                     "chromium to go after a failed start"), "left behind")
    step("exception / unreachable url: chromium killed")

    # 5. The CLI: two at once, holding the page open; values as JSON lines.
    cli = [sys.executable, os.path.join(HERE, "browser.py"), base + "/",
           "--wait", "Number(document.getElementById('log').dataset.count) > 2",
           "--timeout", "20", "--hold", "1",
           "--eval", "Number(document.getElementById('log').dataset.count)",
           "--eval", "document.title", "--assert-no-errors"]
    with STREAMS_LOCK:
        STREAMS["max"] = STREAMS["now"]
    procs = [subprocess.Popen(cli, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              stdin=subprocess.DEVNULL, text=True) for _ in range(2)]
    for p in procs:
        try:
            out, err = p.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            for q in procs:
                q.kill()
            raise Failure("the CLI hung")
        check(p.returncode == 0, f"CLI exit {p.returncode}: {err.strip()}")
        lines = [json.loads(x) for x in out.splitlines()]
        check(len(lines) == 2 and lines[0] > 2 and lines[1] == "selftest stream",
              f"CLI printed {out!r}")
    check(STREAMS["max"] >= 2, f"the two CLI browsers were not streaming at once "
                               f"(max {STREAMS['max']} streams)")
    bad = subprocess.run([sys.executable, os.path.join(HERE, "browser.py"), base + "/throws",
                          "--wait", "document.readyState === 'complete'", "--timeout", "20",
                          "--hold", "0.5", "--assert-no-errors"],
                         capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    check(bad.returncode == 1 and "selftest-boom" in bad.stderr,
          f"CLI --assert-no-errors on the throwing page: exit {bad.returncode}, {bad.stderr!r}")
    step("CLI: 2 concurrent --hold runs ok, --assert-no-errors fails the bad page")


def main():
    def on_alarm(signum, frame):
        raise Failure("self-test watchdog: took more than 120 s")
    import signal
    signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(120)

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{server.server_address[1]}"
    t0 = time.monotonic()
    print(f"browser_selftest: serving {base}", flush=True)
    try:
        run(base)
    except (Failure, browser.BrowserError) as e:
        print(f"browser_selftest: FAIL: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    finally:
        STOP.set()
        server.shutdown()
        server.server_close()
    print(f"browser_selftest: PASS in {time.monotonic() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
