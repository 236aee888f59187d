#!/usr/bin/env python3
"""faults.yaml offline and on the real pair: the protective behaviour table, side by side.

    compare_faults.py OFFLINE_DIR REALTIME_DIR

OFFLINE_DIR and REALTIME_DIR are the output directories of `wtsim campaign
config/campaigns/faults.yaml` and of the same with `--realtime --emulator`. Prints, per run, the
outcome, the latched fault and its time on each side, the aligned acceleration deviation and the
prediction error. Exit 1 when a run's outcome or fault differs between the two, or when a
real-time run does not meet its group's expectation (the report's "as expected"; fault_at_s is
the timing tolerance each expectation states)."""
import json
import sys
from pathlib import Path


def runs(d):
    return {r["id"]: r for r in json.loads((Path(d) / "summary.json").read_text())["runs"]}


def how(m):
    if m["outcome"] == "completed":
        return "completed"
    return "%s (%s) at %.2f s" % (m["outcome"], m["fault"], m["fault_at_s"])


def main(off_dir, rt_dir):
    off, rt = runs(off_dir), runs(rt_dir)
    bad = []
    report = (Path(rt_dir) / "report.md").read_text()
    print("| run | offline | real-time pair | acc. dev. RMS rel. offline / real | prediction RMS (rad/s) |")
    print("|---|---|---|---|---|")
    for k, a in off.items():
        if k not in rt:
            bad.append("%s: not run on the real pair" % k)
            continue
        ma, mb = a["metrics"], rt[k]["metrics"]

        def f(x):
            return "–" if x is None else "%.3f" % x
        p = (rt[k].get("realtime") or {}).get("prediction_rms_radps")
        print("| %s | %s | %s | %s / %s | %s |" % (k, how(ma), how(mb), f(ma.get("acc_dev_rms_rel")),
              f(mb.get("acc_dev_rms_rel")), "–" if p is None else "%.4f" % p))
        if (ma["outcome"], ma["fault"]) != (mb["outcome"], mb["fault"]):
            bad.append("%s: offline %s, real time %s" % (k, how(ma), how(mb)))
        row = [line for line in report.splitlines() if line.startswith("| %s |" % k)]
        if not row or "| yes |" not in row[0]:
            bad.append("%s: not as expected on the real pair" % k)
    for b in bad:
        print("FAIL " + b)
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(*sys.argv[1:]))
