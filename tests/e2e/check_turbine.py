#!/usr/bin/env python3
"""Checks what tests/e2e/turbine_in_vm.sh left: NREL's 5-MW at 18 m/s (Kaimal class B) with the
DISCON test library on the real pair, 40 s.

  - both programs exited 0, the run stopped by its duration, without a fault;
  - region 3: the blades pitched (mean pitch above 5 deg after 10 s) and the speed held below the
    overspeed trip;
  - the DISCON call timed in the summary (turbine_controller_call_us, one per cycle, within the
    cycle's time) and on the operator page's status (latency.controller_call_us).
Prints the figures. Exit 1 on the first failure."""
import csv
import sys
from pathlib import Path

from checks import check, finish, load




def main(out):
    out = Path(out)
    for prog in ("controller", "emulator"):
        rc = (out / f"{prog}.rc").read_text().strip() if (out / f"{prog}.rc").exists() else "?"
        check(rc == "0", f"wtsim-{prog} exited 0 (got {rc})")
    s = load(out / "controller.json") or {}
    check(s.get("stopped_by") == "duration", f"stopped by its duration ({s.get('stopped_by')})")
    check(s.get("fault") is None, f"no fault ({s.get('fault')})")
    call = s.get("turbine_controller_call_us") or {}
    cyc = s.get("cycle_time_us") or {}
    print(f"     DISCON call (us): p50 {call.get('p50')}, p99 {call.get('p99')}, max "
          f"{call.get('max')}, count {call.get('count')}; the cycle's p50 {cyc.get('p50')}, "
          f"p99 {cyc.get('p99')}")
    cycles = s.get("cycles", 0)
    check(call.get("count", 0) >= cycles - 1 > 900,
          f"the DISCON call timed every cycle ({call.get('count')} of {cycles})")
    check(0 < call.get("p50", 0) <= cyc.get("p50", 0),
          "the call's median within the cycle's median time")
    check(call.get("max", 1e9) < 40000, "every call shorter than the 40 ms period")
    with open(out / "telemetry.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    late = [r for r in rows if float(r["time_s"]) >= 10.0]
    check(len(late) > 700, f"telemetry after 10 s ({len(late)} cycles)")
    if late:
        pitch = sum(float(r["pitch_deg"]) for r in late) / len(late)
        top = max(float(r["speed_radps"]) for r in late)
        print(f"     mean pitch after 10 s {pitch:.2f} deg, top speed {top:.1f} rad/s")
        check(pitch > 5.0, f"region 3: the blades pitched (mean {pitch:.2f} deg > 5)")
        check(top < 200.0, f"the speed held ({top:.1f} rad/s, the trip at 220)")
        check(all(r["fault"] == "none" for r in rows), "no fault in the telemetry")
    st = load(out / "status.json") or {}
    lat = (st.get("latency") or {}).get("controller_call_us")
    print(f"     operator page at t = {st.get('time_s')} s: controller_call_us {lat}")
    check(isinstance(lat, dict) and lat.get("count", 0) > 0,
          "the operator page's status gives the DISCON call's time")
    return finish("turbine")


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
