#!/usr/bin/env python3
"""A small, dependable driver of headless chromium for tests of live web pages.

Python 3 standard library only. Made for pages that never reach "network
idle" (an EventSource stream stays open forever and the DOM keeps changing),
so nothing here waits for the load to settle: a test says what it waits for
with a JS predicate (wait_for) and reads the page with evaluate.

    import sys; sys.path.insert(0, "tests/web"); import browser
    with browser.Browser("http://127.0.0.1:8080/") as b:
        b.wait_for("Number(document.body.dataset.count) > 3", timeout_s=15)
        print(b.evaluate("document.title"))
        b.screenshot("page.png")
        assert not b.console_errors(), b.console_errors()

API (all waits are bounded; every failure raises BrowserError or a subclass):
    Browser(url, width=1280, height=1600, *, start_timeout_s=30.0,
            chromium=None, extra_args=(), no_sandbox=None)  context manager
    .evaluate(js_expression, timeout_s=10.0) -> JSON value   (JSError if it throws)
    .wait_for(js_predicate, timeout_s=10.0, interval_s=0.1) -> the truthy value
                                          (WaitTimeout, with the last value/error)
    .screenshot(path, timeout_s=15.0) -> path                (PNG of the viewport)
    .console_errors() -> [str]  uncaught JS exceptions and console.error/assert
    .log_errors()     -> [str]  browser log errors (failed resource loads, CSP...)
    .navigate(url, timeout_s=None)   .send(method, params=None, *, session=True,
                                           timeout_s=10.0)  raw CDP
    .alive() -> bool   .chromium_log() -> str   .close()   .start_seconds
CLI (exit 0 on success, 1 on any failure, 2 on bad usage):
    browser.py URL [--wait JS] [--timeout S] [--hold S] [--eval JS]...
               [--screenshot out.png] [--width W] [--height H] [--assert-no-errors]
    Order: open, --wait, --hold, each --eval (printed as one JSON line each;
    NaN/Infinity print as Python's json does, bare NaN/Infinity),
    --screenshot. Console errors are printed on stderr; --assert-no-errors makes
    them fail the run.

Transport: --remote-debugging-pipe (CDP as NUL-terminated JSON on the child's
fds 3 and 4), not --remote-debugging-port + a WebSocket client. Why:
  * chromium quits by itself when the pipe closes, so a test runner killed
    with SIGKILL (or a CI timeout) leaves no chromium behind; a TCP endpoint
    would keep an orphaned browser alive and listening;
  * no port, no DevToolsActivePort file to poll, no race at start, nothing to
    collide when N browsers run at once (--hold load tests);
  * no HTTP upgrade, masking or frame (de)fragmentation code to get wrong:
    the framing is "split on NUL".
The child is started with os.posix_spawn (file actions dup2 the pipe ends to
fds 3/4; setsid=True puts chromium and all its children in a new process
group), not subprocess with preexec_fn, which is unsafe in a process that has
threads (the self-test runs its HTTP server in threads). close() SIGKILLs the
whole process group and removes the temporary user-data-dir.

Chromium 156 (Debian) notes, as found on this machine:
  * plain --headless is the new headless mode (the default since chromium
    132; --headless=new is accepted too and behaves the same here);
  * we run /usr/lib/chromium/chromium directly: the /usr/bin/chromium wrapper
    adds --enable-remote-extensions/--load-extension, and its /dev/shm check
    breaks ("[: ...: unexpected operator") where findmnt prints two lines;
  * as root, --no-sandbox is required (chromium refuses to start otherwise);
  * the browser has "browser_ui" targets (chrome://omnibox-popup...) besides
    the tab; we pick the target of type "page";
  * "Failed to connect to the bus" dbus errors on stderr are harmless noise.
  * chromium quits by itself when the DevTools pipe reaches EOF (checked: a
    python killed with SIGKILL leaves only zombies, reaped by init; only
    the /tmp/wtsim-browser-* profile stays behind then).
Start time measured here (2 cores, python 3.11, chromium 156; Browser.start_seconds:
spawn, attach to the tab, open a small page up to DOMContentLoaded): 0.49-0.61 s
(6 runs, load average ~5 from other jobs); 0.8-1.3 s with 3 more busy loops
saturating both cores. close() takes < 0.1 s.
"""

import argparse
import base64
import fcntl
import json
import math
import os
import select
import shutil
import signal
import sys
import tempfile
import threading
import time

__all__ = ["Browser", "BrowserError", "JSError", "WaitTimeout", "find_chromium"]


class BrowserError(Exception):
    """Chromium could not be started, died, or did not answer in time."""


class JSError(BrowserError):
    """The evaluated JavaScript threw (or a promise it returned rejected)."""


class WaitTimeout(BrowserError):
    """wait_for's predicate did not become truthy in time."""


def find_chromium():
    """The chromium binary: $CHROMIUM, Debian's real binary, or one on PATH."""
    env = os.environ.get("CHROMIUM")
    if env:
        return env
    # Debian's /usr/bin/chromium is a shell wrapper; the binary behind it is
    # what we want (see the header).
    for path in ("/usr/lib/chromium/chromium",):
        if os.access(path, os.X_OK):
            return path
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    raise BrowserError("no chromium found (set $CHROMIUM to its path)")


def _high_fd(fd):
    """Move fd to a number >= 10 (close-on-exec), away from 0-4 that the child
    gets, so that the dup2 file actions cannot clobber one another."""
    new = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return new


def _group_running(pgid):
    """True while a process of group pgid runs (is not a zombie)."""
    try:
        os.killpg(pgid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    try:
        names = os.listdir("/proc")
    except OSError:
        return True
    for name in names:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as f:
                fields = f.read().rsplit(b")", 1)[1].split()
        except (OSError, IndexError):
            continue
        # fields after "(comm)": state ppid pgrp ...
        if len(fields) > 2 and int(fields[2]) == pgid and fields[0] not in (b"Z", b"X"):
            return True
    return False


def _remote_value(obj):
    """A CDP RemoteObject (returned by value) as a Python value."""
    if "unserializableValue" in obj:
        u = obj["unserializableValue"]
        if u.endswith("n"):  # BigInt
            try:
                return int(u[:-1])
            except ValueError:
                return u
        return {"NaN": math.nan, "Infinity": math.inf,
                "-Infinity": -math.inf, "-0": -0.0}.get(u, u)
    return obj.get("value")  # absent for undefined -> None


def _remote_text(obj):
    """A console.* argument as text."""
    if "value" in obj:
        v = obj["value"]
        return v if isinstance(v, str) else json.dumps(v)
    return obj.get("description") or obj.get("unserializableValue") or obj.get("type", "?")


def _exception_text(d):
    exc = d.get("exception") or {}
    desc = exc.get("description") or _remote_text(exc) if exc else ""
    text = d.get("text", "exception")
    msg = f"{text} {desc}".strip() if desc and desc not in text else text
    where = d.get("url") or "?"
    if "lineNumber" in d:
        msg += f" ({where}:{d.get('lineNumber', 0) + 1}:{d.get('columnNumber', 0) + 1})"
    return msg


class Browser:
    """Headless chromium with one tab on `url`, driven over the DevTools
    protocol. Use as a context manager; close() is idempotent and always kills
    chromium's whole process group."""

    def __init__(self, url, width=1280, height=1600, *, start_timeout_s=30.0,
                 chromium=None, extra_args=(), no_sandbox=None, idle=False):
        self.url = url
        # idle: chromium and its children under SCHED_IDLE (util-linux chrt, which execs: same
        # pid), so they get only the CPU nothing else wants. Not nice 19: chromium running as
        # root sets its own UI and compositor threads to nice -8.
        self.idle = bool(idle)
        self.width = int(width)
        self.height = int(height)
        self.start_timeout_s = float(start_timeout_s)
        self.chromium = chromium or find_chromium()
        self.extra_args = list(extra_args)
        self.no_sandbox = (os.geteuid() == 0) if no_sandbox is None else no_sandbox
        self.start_seconds = None  # how long start() took
        self.pid = None
        self._tmp = None
        self._wfd = self._rfd = None
        self._reader = None
        self._cond = threading.Condition()
        self._wlock = threading.Lock()
        self._next_id = 0
        self._replies = {}
        self._eof = False
        self._session = None
        self._crashed = None
        self._dcl_count = 0  # Page.domContentEventFired seen
        self._console_errors = []
        self._log_errors = []
        self._closed = False

    # ---- life cycle -------------------------------------------------------

    def __enter__(self):
        try:
            self.start()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):  # last resort; close() is the real cleanup
        try:
            self.close()
        except Exception:
            pass

    def start(self):
        t0 = time.monotonic()
        self._spawn()
        deadline = t0 + self.start_timeout_s
        left = lambda: max(0.5, deadline - time.monotonic())  # noqa: E731
        target = None
        while target is None:
            infos = self.send("Target.getTargets", session=False,
                              timeout_s=left())["targetInfos"]
            pages = [t for t in infos if t.get("type") == "page"]
            if pages:
                target = pages[0]["targetId"]
            elif time.monotonic() > deadline:
                target = self.send("Target.createTarget", {"url": "about:blank"},
                                   session=False, timeout_s=left())["targetId"]
            else:
                time.sleep(0.05)
        self._session = self.send("Target.attachToTarget",
                                  {"targetId": target, "flatten": True},
                                  session=False, timeout_s=left())["sessionId"]
        for method in ("Runtime.enable", "Page.enable", "Log.enable", "Inspector.enable"):
            self.send(method, timeout_s=left())
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": self.width, "height": self.height,
                   "deviceScaleFactor": 1, "mobile": False}, timeout_s=left())
        self.navigate(self.url, timeout_s=left())
        self.start_seconds = time.monotonic() - t0
        return self

    def _spawn(self):
        self._tmp = tempfile.mkdtemp(prefix="wtsim-browser-")
        profile = os.path.join(self._tmp, "profile")
        os.mkdir(profile)
        self._log = os.path.join(self._tmp, "chromium.log")
        args = [
            self.chromium,
            "--headless",  # the new headless mode on chromium >= 132
            "--remote-debugging-pipe",
            f"--user-data-dir={profile}",
            "--disable-gpu",
            f"--window-size={self.width},{self.height}",
            "--hide-scrollbars",
            "--mute-audio",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-extensions",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-default-apps",
            "--metrics-recording-only",
            "--password-store=basic",
            "--use-mock-keychain",
            # /dev/shm is often tiny in containers; chromium then crashes.
            "--disable-dev-shm-usage",
            # Keep a page that just watches a stream at full speed, even when
            # N browsers share the machine.
            "--disable-background-timer-throttling",
            "--disable-backgrounding-occluded-windows",
            "--disable-renderer-backgrounding",
            "--disable-features=Translate,MediaRouter,OptimizationHints,AutofillServerCommunication",
        ]
        if self.no_sandbox:
            args.append("--no-sandbox")
        args += self.extra_args
        args.append("about:blank")  # the test's url is opened after Runtime.enable
        if self.idle:
            args = [shutil.which("chrt") or "/usr/bin/chrt", "--idle", "0"] + args
        to_r, to_w = os.pipe()      # we write, chromium reads on fd 3
        from_r, from_w = os.pipe()  # chromium writes on fd 4, we read
        to_r, to_w, from_r, from_w = map(_high_fd, (to_r, to_w, from_r, from_w))
        actions = [
            (os.POSIX_SPAWN_OPEN, 0, os.devnull, os.O_RDONLY, 0),
            (os.POSIX_SPAWN_OPEN, 1, self._log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644),
            (os.POSIX_SPAWN_DUP2, 1, 2),
            (os.POSIX_SPAWN_DUP2, to_r, 3),
            (os.POSIX_SPAWN_DUP2, from_w, 4),
        ]
        try:
            # TMPDIR: chromium's singleton directory (org.chromium.Chromium.*) goes into our
            # temporary directory, which close() removes; a killed chromium leaves it behind.
            env = dict(os.environ, TMPDIR=self._tmp)
            self.pid = os.posix_spawn(args[0], args, env,
                                      file_actions=actions, setsid=True)
        except OSError as e:
            for fd in (to_r, to_w, from_r, from_w):
                os.close(fd)
            raise BrowserError(f"cannot start {args[0]}: {e}") from e
        os.close(to_r)
        os.close(from_w)
        self._wfd, self._rfd = to_w, from_r
        os.set_blocking(self._wfd, False)  # writes are bounded by select()
        self._reader = threading.Thread(target=self._read_loop, name="cdp-reader",
                                        daemon=True)
        self._reader.start()

    def close(self):
        """Kill chromium and its children, remove the profile. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if self._wfd is not None:
            try:
                os.close(self._wfd)  # chromium quits on its own when it sees EOF
            except OSError:
                pass
            self._wfd = None
        if self.pid is not None:
            # The group id is ours for as long as its leader is not reaped:
            # kill the group first, reap after.
            try:
                os.killpg(self.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                try:
                    pid, _ = os.waitpid(self.pid, os.WNOHANG)
                except ChildProcessError:
                    break
                if pid:
                    break
                time.sleep(0.02)
            # Members of the group reparented to init die from the same
            # SIGKILL; give them a moment so rmtree does not race their files.
            # (Zombies do not count: init reaps them when it gets to it.)
            deadline = time.monotonic() + 3
            while time.monotonic() < deadline and _group_running(self.pid):
                time.sleep(0.02)
        if self._reader is not None:
            self._reader.join(timeout=2)
        if self._rfd is not None:
            try:
                os.close(self._rfd)
            except OSError:
                pass
            self._rfd = None
        if self._tmp:
            for _ in range(5):
                shutil.rmtree(self._tmp, ignore_errors=True)
                if not os.path.exists(self._tmp):
                    break
                time.sleep(0.1)
            self._tmp = None
        with self._cond:
            self._eof = True
            self._cond.notify_all()

    def alive(self):
        """True while chromium runs and the tab has not crashed."""
        if self._closed or self._eof or self._crashed or self.pid is None:
            return False
        try:
            return os.waitid(os.P_PID, self.pid,
                             os.WEXITED | os.WNOHANG | os.WNOWAIT) is None
        except ChildProcessError:
            return False

    def chromium_log(self, tail_bytes=4000):
        """The end of chromium's stdout/stderr (for diagnostics)."""
        try:
            with open(self._log, "rb") as f:
                f.seek(0, os.SEEK_END)
                f.seek(max(0, f.tell() - tail_bytes))
                return f.read().decode("utf-8", "replace")
        except (OSError, AttributeError, TypeError):
            return ""

    # ---- protocol ---------------------------------------------------------

    def _read_loop(self):
        parts = []  # pieces of the message being received (can be MBs)
        try:
            while True:
                chunk = os.read(self._rfd, 1 << 20)
                if not chunk:
                    break
                *done, rest = chunk.split(b"\0")
                for piece in done:
                    raw = b"".join(parts) + piece
                    parts = []
                    try:
                        msg = json.loads(raw)
                    except ValueError:
                        continue
                    self._dispatch(msg)
                if rest:
                    parts.append(rest)
        except OSError:
            pass
        finally:
            with self._cond:
                self._eof = True
                self._cond.notify_all()

    def _dispatch(self, msg):
        if "id" in msg:
            with self._cond:
                self._replies[msg["id"]] = msg
                self._cond.notify_all()
            return
        method = msg.get("method", "")
        p = msg.get("params", {})
        if method == "Runtime.exceptionThrown":
            self._console_errors.append(_exception_text(p.get("exceptionDetails", {})))
        elif method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            text = " ".join(_remote_text(a) for a in p.get("args", []))
            if p.get("type") == "assert":
                text = "Assertion failed: " + text
            frames = (p.get("stackTrace") or {}).get("callFrames") or []
            if frames:
                f = frames[0]
                text += f" ({f.get('url', '')}:{f.get('lineNumber', 0) + 1}:{f.get('columnNumber', 0) + 1})"
            self._console_errors.append("console.error: " + text)
        elif method == "Log.entryAdded":
            e = p.get("entry", {})
            if e.get("level") == "error":
                self._log_errors.append(f"{e.get('source', '')}: {e.get('text', '')}"
                                        + (f" ({e['url']})" if e.get("url") else ""))
        elif method == "Page.domContentEventFired":
            with self._cond:
                self._dcl_count += 1
                self._cond.notify_all()
        elif method == "Inspector.targetCrashed":
            with self._cond:
                self._crashed = "the page's renderer crashed"
                self._cond.notify_all()
        elif method == "Target.detachedFromTarget" and p.get("sessionId") == self._session:
            with self._cond:
                self._crashed = "the tab was closed (detached)"
                self._cond.notify_all()

    def _write(self, data, deadline):
        view = memoryview(data)
        while view:
            left = deadline - time.monotonic()
            if left <= 0:
                raise BrowserError("timed out writing to chromium")
            _, w, _ = select.select([], [self._wfd], [], left)
            if not w:
                continue
            try:
                n = os.write(self._wfd, view)
            except BlockingIOError:
                continue
            except OSError as e:
                raise BrowserError(f"chromium's pipe is closed ({e})"
                                   + self._log_hint()) from e
            view = view[n:]

    def _log_hint(self):
        log = self.chromium_log(1500).strip()
        return f"\n--- chromium log (tail) ---\n{log}" if log else ""

    def send(self, method, params=None, *, session=True, timeout_s=10.0):
        """Send one CDP command (to the tab unless session=False) and return
        its result; raises BrowserError on a protocol error or timeout."""
        if self._closed or self._wfd is None:
            raise BrowserError("browser is closed")
        with self._cond:
            self._next_id += 1
            mid = self._next_id
        msg = {"id": mid, "method": method, "params": params or {}}
        if session and self._session:
            msg["sessionId"] = self._session
        deadline = time.monotonic() + timeout_s
        with self._wlock:
            self._write(json.dumps(msg).encode() + b"\0", deadline)
        with self._cond:
            while mid not in self._replies:
                if self._eof:
                    raise BrowserError(f"chromium exited during {method}" + self._log_hint())
                if self._crashed and session:
                    raise BrowserError(f"{method}: {self._crashed}")
                left = deadline - time.monotonic()
                if left <= 0:
                    raise BrowserError(f"no answer to {method} in {timeout_s:.1f} s")
                self._cond.wait(min(left, 0.5))
            reply = self._replies.pop(mid)
        if "error" in reply:
            err = reply["error"]
            raise BrowserError(f"{method}: {err.get('message')} {err.get('data', '')}".strip())
        return reply.get("result", {})

    # ---- the API ----------------------------------------------------------

    def navigate(self, url, timeout_s=None):
        """Open url in the tab and wait for its DOMContentLoaded (not for the
        load to be idle, which a page with a stream never is)."""
        timeout_s = self.start_timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + timeout_s
        with self._cond:
            before = self._dcl_count
        r = self.send("Page.navigate", {"url": url}, timeout_s=timeout_s)
        if r.get("errorText"):
            raise BrowserError(f"cannot open {url}: {r['errorText']}")
        if "loaderId" not in r:  # same-document navigation (#fragment)
            return
        with self._cond:
            while self._dcl_count == before:
                if self._eof or self._crashed:
                    raise BrowserError(f"chromium died opening {url}: "
                                       f"{self._crashed or 'exited'}" + self._log_hint())
                left = deadline - time.monotonic()
                if left <= 0:
                    raise BrowserError(f"{url}: no DOMContentLoaded in {timeout_s:.1f} s")
                self._cond.wait(min(left, 0.5))

    def evaluate(self, js_expression, timeout_s=10.0):
        """The value of a JS expression in the page, as JSON (None for
        undefined). A promise is awaited. Raises JSError if it throws."""
        r = self.send("Runtime.evaluate", {
            "expression": js_expression,
            "returnByValue": True,
            "awaitPromise": True,
            "userGesture": True,
            "replMode": False,
        }, timeout_s=timeout_s)
        if "exceptionDetails" in r:
            raise JSError(_exception_text(r["exceptionDetails"]))
        return _remote_value(r.get("result", {}))

    def wait_for(self, js_predicate, timeout_s=10.0, interval_s=0.1):
        """Poll js_predicate until it is truthy (in the JS sense) and return
        its value. A predicate that throws (its element is not there yet...)
        counts as not yet true. Raises WaitTimeout with the last value or
        error after timeout_s."""
        pred = js_predicate.strip().rstrip(";")
        # JS truthiness ([] and {} are true); a non-plain object (a DOM node)
        # comes back as its String() instead of as {}.
        expr = ("(async () => { const v = await (" + pred + "\n);"
                " const plain = v === null || typeof v !== 'object' || Array.isArray(v)"
                " || Object.getPrototypeOf(v) === Object.prototype;"
                " return [!!v, plain ? v : String(v)]; })()")
        deadline = time.monotonic() + timeout_s
        last = "(never evaluated)"
        polls = 0
        while True:
            t = time.monotonic()
            try:
                ok, value = self.evaluate(expr, timeout_s=max(1.0, min(5.0, deadline - t)))
                polls += 1
                if ok:
                    return value
                last = f"last value {json.dumps(value)}"
            except JSError as e:
                polls += 1
                last = f"last error {e}"
            except BrowserError as e:
                if not self.alive():
                    raise
                last = f"last error {e}"  # e.g. a busy renderer: keep trying
            if time.monotonic() >= deadline:
                raise WaitTimeout(f"timed out after {timeout_s:.1f} s ({polls} polls) "
                                  f"waiting for {js_predicate!r}; {last}")
            time.sleep(max(0.0, min(interval_s - (time.monotonic() - t),
                                    deadline - time.monotonic())))

    def screenshot(self, path, timeout_s=15.0):
        """Write a PNG of the viewport (width x height) to path."""
        r = self.send("Page.captureScreenshot", {"format": "png"}, timeout_s=timeout_s)
        data = base64.b64decode(r["data"])
        with open(path, "wb") as f:
            f.write(data)
        return path

    def console_errors(self):
        """Uncaught JS exceptions and console.error/console.assert messages
        seen so far, oldest first, as text."""
        return list(self._console_errors)

    def log_errors(self):
        """Errors of the browser's log (failed resource loads, CSP, ...)."""
        return list(self._log_errors)


# ---- command line ---------------------------------------------------------

def main(argv=None):
    ap = argparse.ArgumentParser(
        description="Open URL in headless chromium, wait for a JS predicate, "
                    "print JS values as JSON lines. Exit 0 on success, 1 on failure.")
    ap.add_argument("url")
    ap.add_argument("--wait", metavar="JS", help="JS predicate to wait for (truthy)")
    ap.add_argument("--timeout", type=float, default=20.0, metavar="S",
                    help="seconds for --wait, and for the start (default 20)")
    ap.add_argument("--eval", action="append", default=[], metavar="JS",
                    help="JS expression to print as a JSON line (repeatable)")
    ap.add_argument("--screenshot", metavar="PNG", help="write a screenshot")
    ap.add_argument("--hold", type=float, default=0.0, metavar="S",
                    help="keep the page open S seconds (after --wait)")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=1600)
    ap.add_argument("--assert-no-errors", action="store_true",
                    help="fail if the page had JS exceptions or console errors")
    a = ap.parse_args(argv)

    def on_term(signum, frame):
        raise SystemExit(1)  # so that Browser.close() runs
    signal.signal(signal.SIGTERM, on_term)

    name = os.path.basename(sys.argv[0] or "browser.py")
    try:
        with Browser(a.url, a.width, a.height,
                     start_timeout_s=max(a.timeout, 10.0)) as b:
            if a.wait:
                b.wait_for(a.wait, timeout_s=a.timeout)
            end = time.monotonic() + a.hold
            while time.monotonic() < end:
                if not b.alive():
                    raise BrowserError("chromium died during --hold" + b._log_hint())
                time.sleep(min(0.5, max(0.0, end - time.monotonic())))
            for expr in a.eval:
                print(json.dumps(b.evaluate(expr, timeout_s=max(a.timeout, 5.0))),
                      flush=True)
            if a.screenshot:
                b.screenshot(a.screenshot)
            errors = b.console_errors()
            for e in errors:
                print(f"{name}: console: {e}", file=sys.stderr)
            if errors and a.assert_no_errors:
                print(f"{name}: {len(errors)} console error(s)", file=sys.stderr)
                return 1
    except (BrowserError, OSError) as e:
        print(f"{name}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
