#!/usr/bin/env python3
"""wtsim view in headless chromium: the operator page for a recorded run and for a campaign.

    view_test.py WTSIM_BIN SOURCE_DIR ARTEFACT_DIR

A 90 s offline run whose speed sensor freezes at 80 s (it trips) and a two-run offline campaign
are recorded with the real wtsim; `wtsim view` serves each, and chromium loads the page. Checked
in the DOM, against the recorded files themselves (not against what the page prints):
  - each chart has one point per telemetry line;
  - the fault shows, with the cause and time of the first faulted line of the CSV;
  - the time slider moves the 60 s window (the chart's x range), and play advances it;
  - the charts follow their data (charts.py): Table 1 as configured (M = 10, 300 s from rest),
    whose speed rises past its first minute's range (to 150 rad/s at 213 s), with the slider
    every 5 s through the run: each chart's x range is the window, its y range contains the
    data in it and they fill at least half of it, and their min and max points show (inside
    the plot area, nothing drawn over them: the legend sits outside the plot);
  - the campaign page lists every run of summary.json, a run's link opens its page with its
    points and fault, and unknown runs are 404;
  - no JavaScript error.
Screenshots are kept in ARTEFACT_DIR (view-run.png, view-follow.png, view-campaign.png).
"""
import csv
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import browser  # noqa: E402
import charts  # noqa: E402


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def start_view(wtsim, path):
    p = subprocess.Popen([wtsim, "view", path, "--http", "127.0.0.1:0"], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    line = p.stdout.readline()  # "wtsim view: PATH at http://127.0.0.1:PORT/"
    if " at http://" not in line:
        p.kill()
        fail("wtsim view did not say where it serves: " + line + p.stdout.read())
    return p, line.split(" at ")[-1].strip()


def stop_view(p):
    p.send_signal(signal.SIGTERM)
    try:
        rc = p.wait(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        fail("wtsim view did not stop on SIGTERM")
    if rc != 0:
        fail("wtsim view exited %d on SIGTERM, expected 0" % rc)


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def http_status(url):
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code


def check_run_page(b, rows, what):
    b.wait_for('document.body.dataset.ready === "1"', timeout_s=30)
    points = b.evaluate('[...document.querySelectorAll(".chart")].map(c => Number(c.dataset.points))')
    if len(points) != 4 or any(n != len(rows) for n in points):
        fail("%s: charts have %s points, the CSV %d lines" % (what, points, len(rows)))
    faulted = [r for r in rows if r["fault"] not in ("none", "stop_requested")]
    shown = b.evaluate('document.getElementById("fault").hidden ? "" : '
                       'document.getElementById("fault").dataset.cause')
    if not faulted:
        if shown:
            fail("%s: a fault (%s) shows, the CSV has none" % (what, shown))
        return None
    first = faulted[0]
    if shown != first["fault"]:
        fail("%s: the page shows fault '%s', the CSV's first is '%s'" % (what, shown, first["fault"]))
    text = b.evaluate('document.getElementById("fault").textContent')
    if ("%.2f" % float(first["time_s"])) not in text:
        fail("%s: fault text '%s' lacks the time %s" % (what, text, first["time_s"]))
    return first


def set_slider(b, value):
    """Moves the slider to value as a user would; its value then (on its 0.04 s steps)."""
    return b.evaluate('(() => { const s = document.getElementById("slider");'
                      ' s.value = "%s"; s.dispatchEvent(new Event("input"));'
                      ' return Number(s.value); })()' % value)


def check_follow(b, rows, what, shot):
    """The charts follow their data at every 5 s of the slider (see the doc); a screenshot at
    the window that ends just after the run's top speed."""
    b.wait_for('document.body.dataset.ready === "1"', timeout_s=30)
    t0, t1 = float(rows[0]["time_s"]), float(rows[-1]["time_s"])
    span = min(60.0, t1 - t0)
    top = max(rows, key=lambda r: float(r["speed_radps"]))
    ends, e = [], t0 + span
    while e < t1:
        ends.append(e)
        e += 5.0
    ends.append(t1)
    problems, first = [], None
    for end in ends:
        end = set_slider(b, "%.2f" % end)
        got = charts.ranges(b)
        if first is None:
            first = [c for c in got if c["id"] == "speed"][0]["y"]
        problems += charts.problems_of(got, "%s, slider at %.2f s" % (what, end),
                                       window=(max(t0, end - span), max(end, t0 + span)))
    if float(top["speed_radps"]) <= first[1]:
        fail("%s: the speed (at most %s rad/s) never leaves its first window's range %s: "
             "nothing to follow" % (what, top["speed_radps"], first))
    if problems:
        fail("%s: %d problems at %d positions of the slider; the first ones:\n  %s" %
             (what, len(problems), len(ends), "\n  ".join(problems[:8])))
    set_slider(b, "%.2f" % min(t1, float(top["time_s"]) + 2.0))
    b.screenshot(shot)
    return first, float(top["speed_radps"]), len(ends)


def main():
    if len(sys.argv) != 4:
        print(__doc__)
        return 2
    wtsim, src, artefacts = sys.argv[1:]
    os.makedirs(artefacts, exist_ok=True)
    table1 = os.path.abspath(os.path.join(src, "config/scenarios/table1.yaml"))
    with tempfile.TemporaryDirectory(prefix="wtsim-view-test.") as d:
        run = os.path.join(d, "run")
        subprocess.run([wtsim, "simulate", table1, "--set", "duration_s=90", "--set",
                        "emulator.faults.freeze_speed_at_s=80", "--out", run], check=True,
                       stdout=subprocess.DEVNULL)
        rows = read_csv(os.path.join(run, "telemetry.csv"))
        t_end = float(rows[-1]["time_s"])
        p, url = start_view(wtsim, run)
        try:
            with browser.Browser(url) as b:
                first = check_run_page(b, rows, "run")
                if first is None or first["fault"] != "sensor_frozen":
                    fail("the run was meant to trip on its frozen sensor: %s" % first)
                # The slider: the 60 s window ending at its value.
                x = b.evaluate('(() => { const s = document.getElementById("slider");'
                               ' s.value = "70"; s.dispatchEvent(new Event("input"));'
                               ' return charts[0].g.xAxisRange(); })()')
                if abs(x[0] - 10.0) > 1e-6 or abs(x[1] - 70.0) > 1e-6:
                    fail("slider at 70 s: the window is %s, expected [10, 70]" % x)
                b.evaluate('(() => { const s = document.getElementById("slider");'
                           ' s.value = "60"; s.dispatchEvent(new Event("input")); })()')
                b.evaluate('document.getElementById("play").click()')
                b.wait_for('Number(document.getElementById("slider").value) >= 61', timeout_s=30)
                b.evaluate('document.getElementById("play").click()')  # pause
                b.evaluate('(() => { const s = document.getElementById("slider");'
                           ' s.value = s.max; s.dispatchEvent(new Event("input")); })()')
                x = b.evaluate("charts[0].g.xAxisRange()")
                if abs(x[1] - t_end) > 1e-6:
                    fail("slider at its end: the window ends at %s, the run at %s" % (x[1], t_end))
                b.screenshot(os.path.join(artefacts, "view-run.png"))
                errors = b.console_errors()
                if errors:
                    fail("JavaScript errors on the run page: %s" % errors)
            if http_status(url + "api/series?run=x") != 404:
                fail("a run page serves ?run= of a run it does not have")
        finally:
            stop_view(p)

        # Issue 22: Table 1 as configured, its speed up to 150 rad/s past its first minute's.
        run = os.path.join(d, "table1")
        subprocess.run([wtsim, "simulate", table1, "--out", run], check=True,
                       stdout=subprocess.DEVNULL)
        rows = read_csv(os.path.join(run, "telemetry.csv"))
        p, url = start_view(wtsim, run)
        try:
            with browser.Browser(url) as b:
                first, top, n = check_follow(b, rows, "Table 1 run",
                                             os.path.join(artefacts, "view-follow.png"))
                print("view_test: the charts follow the Table 1 run at %d slider positions; its "
                      "speed rises to %.1f rad/s past the first window's y range [%.1f, %.1f]" %
                      (n, top, first[0], first[1]), flush=True)
                errors = b.console_errors()
                if errors:
                    fail("JavaScript errors on the Table 1 run's page: %s" % errors)
        finally:
            stop_view(p)

        camp = os.path.join(d, "campaign.yaml")
        with open(camp, "w") as f:
            f.write("name: view-test\nbase: %s\nruns:\n"
                    "  - name: calm\n    set: {duration_s: 15}\n    expect: {outcome: completed}\n"
                    "  - name: frozen\n    set: {duration_s: 15, emulator.faults.freeze_speed_at_s: 6}\n"
                    "    expect: {outcome: tripped, fault: sensor_frozen, fault_at_s: [6, 9]}\n"
                    % table1)
        out = os.path.join(d, "c")
        subprocess.run([wtsim, "campaign", camp, "--no-plots", "--out", out], check=True,
                       stdout=subprocess.DEVNULL)
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        ids = [r["id"] for r in summary["runs"]]
        p, url = start_view(wtsim, out)
        try:
            with browser.Browser(url) as b:
                b.wait_for('document.body.dataset.ready === "1"', timeout_s=30)
                shown = b.evaluate('[...document.querySelectorAll("#runs tbody tr")]'
                                   '.map(r => r.dataset.run)')
                if sorted(shown) != sorted(ids):
                    fail("the campaign page lists %s, summary.json %s" % (shown, ids))
                b.screenshot(os.path.join(artefacts, "view-campaign.png"))
                b.evaluate('document.querySelector("#runs tr[data-run=frozen] a").click()')
                b.wait_for('location.search === "?run=frozen"', timeout_s=20)
                rel = [r for r in summary["runs"] if r["id"] == "frozen"][0]["telemetry"]
                first = check_run_page(b, read_csv(os.path.join(out, rel)), "campaign run")
                if first is None or first["fault"] != "sensor_frozen":
                    fail("the campaign's frozen run shows no sensor_frozen fault")
                errors = b.console_errors()
                if errors:
                    fail("JavaScript errors on the campaign pages: %s" % errors)
            if http_status(url + "api/series?run=../../etc") != 404:
                fail("?run= outside the summary's runs is not 404")
            if http_status(url + "files/summary.json") != 200:
                fail("/files/summary.json of the campaign is not served")
        finally:
            stop_view(p)
    print("view_test: the run and campaign pages as recorded; screenshots in " + artefacts)
    return 0


if __name__ == "__main__":
    t0 = time.monotonic()
    rc = main()
    print("%.1f s" % (time.monotonic() - t0))
    sys.exit(rc)
