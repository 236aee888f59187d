#!/usr/bin/env python3
"""Checks what tests/e2e/campaign_in_vm.sh left: its real-time campaign (three runs of 20 s with
--emulator).

  - stopped by SIGTERM in its second run: exit 130, exactly one run complete;
  - started again: exit 0, the finished run skipped (said, and its result.json unchanged),
    all three complete;
  - the report has the real-time table (wake-up latency, SYNC-to-command, prediction error) for
    each run, the same columns in summary.csv, and the frozen-sensor run tripped as expected;
  - config/campaigns/bench-acceptance.yaml against one wtsim-emulator up throughout (a real
    drive's bench): exit 0, its five runs as the file expects, each spun up in CSV from where the
    last one left the shaft (the first from rest) and ramped to rest below the start-up's
    tolerance, then disabled.
Prints the summary table. Exit 1 on the first failure."""
import csv
import json
import sys
from pathlib import Path

from checks import check, finish



def main(out):
    out = Path(out)
    c = out / "c"
    rc1 = (out / "first.rc").read_text().strip()
    check(rc1 == "130", f"stopped in the second run: exit 130 (got {rc1})")
    after = [l for l in (out / "after_stop.txt").read_text().split() if l]
    check(len(after) == 1, f"one run complete after the stop (got {len(after)})")
    rc2 = (out / "second.rc").read_text().strip()
    second = (out / "second.log").read_text()
    check(rc2 == "0", f"resumed campaign exit 0 (got {rc2}); its log:\n{second}")
    check("1 of 3 runs already complete, skipped" in second,
          "the resumed campaign skips the finished run")
    first = json.loads((out / "first_result.json").read_text())
    now = json.loads((c / "runs" / first["id"] / "result.json").read_text())
    check(now == first, f"the finished run {first['id']} was not redone (result.json unchanged)")
    runs = sorted(p.parent.name for p in c.glob("runs/*/result.json"))
    check(len(runs) == 3, f"three runs complete: {runs}")
    report = (c / "report.md").read_text()
    check("## On the real-time pair" in report, "report.md has the real-time table")
    rows = list(csv.DictReader(open(c / "summary.csv")))
    for col in ("wakeup_p50_us", "wakeup_p99_us", "wakeup_max_us", "sync_to_command_p99_us",
                "overruns", "feedback_missing", "bus_errors", "prediction_rms_radps",
                "prediction_peak_radps"):
        check(col in rows[0], f"summary.csv has {col}")
    print(f"{'run':34} {'outcome':22} {'wall/dur s':>11} {'wake p50/p99/max us':>22} "
          f"{'s2c p99':>8} {'pred RMS/peak':>15}")
    for r in rows:
        res = json.loads((c / "runs" / r["id"] / "result.json").read_text())
        rt = res["realtime"]
        outcome = r["outcome"] + (f" ({r['fault']})" if r["fault"] else "")
        print(f"{r['id']:34} {outcome:22} {res['wall_s']:5.1f}/{res['duration_s']:4.0f} "
              f"{rt['wakeup_p50_us']:6.0f}/{rt['wakeup_p99_us']:6.0f}/{rt['wakeup_max_us']:6.0f} "
              f"{rt['sync_to_command_p99_us']:8.0f} "
              + (f"{rt['prediction_rms_radps']:7.3f}/{rt['prediction_peak_radps']:6.3f}"
                 if rt["prediction_rms_radps"] is not None
                 else f"missing ({rt.get('prediction_missing')})"))
        check(rt["prediction_cycles"] > 0 and rt["prediction_rms_radps"] is not None,
              f"{r['id']}: a prediction error over the window")
        if r["id"] == "frozen-sensor":
            check(r["outcome"] == "tripped" and r["fault"] == "sensor_frozen",
                  "frozen-sensor tripped on sensor_frozen")
        else:
            check(r["outcome"] == "completed", f"{r['id']} completed")
    check("does not behave" not in second, "every run behaves as the campaign expects")
    acceptance(out)
    for g in ("suppressor", "frozen-sensor"):
        check((c / "figures" / f"{g}_prediction.png").exists(),
              f"figures/{g}_prediction.png: the runs beside their prediction")
    return finish("real-time campaign")


def acceptance(out):
    acc = out / "acc"
    rc = (out / "acc.rc").read_text().strip()
    log = (out / "acc.log").read_text()
    check(rc == "0", f"bench-acceptance.yaml on the pair: exit 0 (got {rc}); its log:\n{log}")
    check("does not behave" not in log, "bench-acceptance: every run as the file expects")
    check((out / "acc-emulator.rc").read_text().strip() == "0",
          "the one wtsim-emulator stayed up through the campaign and stopped cleanly")
    order = ["identification", "strategies__multiple=2.5", "strategies__multiple=10",
             "wind-step", "fault-ramp"]
    tolerance = 0.2  # startup.speed_tolerance_radps, config/scenarios/table1.yaml
    last = None
    for rid in order:
        path = acc / "runs" / rid / "controller.json"
        if not path.exists():
            check(False, f"bench-acceptance: {rid} ran")
            continue
        sp = json.loads(path.read_text()).get("speed_phases") or {}
        print(f"  {rid:26} from {sp.get('from_speed_radps', float('nan')):7.3f} rad/s, "
              f"spin-up {sp.get('spin_up_s', float('nan')):.2f} s to "
              f"{sp.get('speed_at_t0_radps', float('nan')):.3f}, torque step "
              f"{sp.get('torque_step_nm', float('nan')):.3f} N m, disabled at "
              f"{sp.get('disable_speed_radps', float('nan')):.3f} rad/s")
        check(sp.get("spun_up") is True and sp.get("mode") == "CSV", f"{rid}: spun up in CSV")
        frm = sp.get("from_speed_radps", float("nan"))
        if last is None:
            check(frm == 0.0, f"{rid}: from rest, as the emulator powered up ({frm})")
        else:  # where the last run left it, a second of settling later
            check(abs(frm - last) < tolerance, f"{rid}: from where the last run left the shaft "
                  f"({frm:.3f} rad/s; the last run disabled it at {last:.3f})")
        check(sp.get("ramped_to_rest") is True and sp.get("disabled") is True
              and abs(sp.get("disable_speed_radps", 1e9)) < tolerance,
              f"{rid}: ramped to rest (below {tolerance} rad/s) and disabled")
        last = sp.get("disable_speed_radps", float("nan"))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
