#!/usr/bin/env python3
"""Checks what tests/e2e/identify_in_vm.sh left: the emulated plant is (k0, lambda0, J_s) =
(3, 0.7, 0.80) under a design of (4, 0.5, 0.72).

  scene 1: wtsim-controller --identify exited 0 and wrote identification.json (determined) and
           identified-bench.yaml (or, when the emulated drives missed cycles on a loaded
           machine, refused the window for it with exit 5, its estimate still right); wtsim
           identify on its telemetry agrees (or refuses it for the same reason when --identify
           did): the same k0, lambda0 within 0.05 of each other and of the plant's, J_s within
           3 % of the plant's.
  scene 2: compensation.design identified: one redesign, at the window's end (10 s, or up to
           18 s when late cycles left it short of rows), to k0 = 3; the run completed.
Prints the figures. Exit 1 on the first failure."""
import sys
from pathlib import Path

from checks import check, finish, load

PLANT = {"k0": 3, "lambda": 0.7, "inertia_kgm2": 0.80}



def main(out):
    out = Path(out)
    s1 = out / "identify"
    rc = (s1 / "controller.rc").read_text().strip() if (s1 / "controller.rc").exists() else "?"
    online = load(s1 / "identification.json")
    offline = load(s1 / "offline.json")
    emu = load(s1 / "emulator.json") or {}
    # On a loaded machine software emulation may miss a cycle: an RPDO that comes after the next
    # SYNC is actuated a cycle late (seen once under a CPU hog per core: the drives' reported
    # torque 0.77 N m RMS off the command 4 cycles before). The drives then did not apply what
    # was commanded, and refusing the 10 s window for it (not_determined by the applied-torque
    # check: exit 5) is the right answer; the estimate is still given and still held against
    # the plant below.
    # The same holds for wtsim identify on that run's telemetry (seen once: a loaded machine's
    # two overruns, the reported torque 0.73 N m RMS off the command 4 cycles before).
    late = emu.get("commands_late", 0)

    def not_applied(e):
        return (e is not None and e.get("refused") == "not_determined" and
                "not what the drives applied" in e.get("reason", ""))

    refused_for_late = rc == "5" and not_applied(online)
    if refused_for_late:
        print(f"     scene 1: --identify refused the window: the drives did not apply what was "
              f"commanded (emulator commands_late {late}): {online.get('reason')}")
    check(rc == "0" or refused_for_late,
          f"scene 1: wtsim-controller --identify exited 0 (got {rc}; late commands {late})")
    frag = s1 / "identified-bench.yaml"
    check(refused_for_late or (frag.exists() and "bench:" in frag.read_text()),
          "scene 1: identified-bench.yaml written")
    if online and offline:
        for name, e in (("--identify", online), ("wtsim identify", offline)):
            print(f"     {name}: k0 {e.get('k0')}, lambda {e.get('lambda')}, "
                  f"J_s {e.get('inertia_kgm2')}, lambda_ci {e.get('lambda_ci')}, "
                  f"cycles {e.get('cycles')}, determined {e.get('determined')}")
            check(e.get("determined") is True or (refused_for_late and not_applied(e)),
                  f"scene 1: {name} determined the plant")
            check(e.get("k0") == PLANT["k0"], f"scene 1: {name} k0 = {PLANT['k0']}")
            lam = e.get("lambda", float("nan"))
            check(abs(lam - PLANT["lambda"]) <= 0.05,
                  f"scene 1: {name} lambda {lam:.4f} within 0.05 of {PLANT['lambda']}")
            j = e.get("inertia_kgm2", float("nan"))
            check(abs(j / PLANT["inertia_kgm2"] - 1) <= 0.03,
                  f"scene 1: {name} J_s {j:.4f} within 3 % of {PLANT['inertia_kgm2']}")
        check(online.get("k0") == offline.get("k0"), "scene 1: the same k0 online and offline")
        d = abs(online.get("lambda", 0) - offline.get("lambda", 1))
        check(d <= 0.05, f"scene 1: lambda online and offline within 0.05 ({d:.4f})")
    s2 = out / "identified"
    rc = (s2 / "controller.rc").read_text().strip() if (s2 / "controller.rc").exists() else "?"
    check(rc == "0", f"scene 2: the identified run exited 0 (got {rc})")
    summary = load(s2 / "controller.json")
    emu2 = load(s2 / "emulator.json") or {}
    if summary:
        t = summary.get("tuning") or {}
        used = t.get("used") or {}
        est = t.get("estimate") or {}
        batch = t.get("identification") or {}
        print(f"     scene 2: mode {t.get('mode')}, redesigns {t.get('redesigns')} at "
              f"{t.get('redesigned_at_s')}, used {used}, estimate k0 {est.get('k0')} "
              f"lambda {est.get('lambda')} J_s {est.get('inertia_kgm2')} "
              f"(+- {est.get('inertia_half_width')}), rows {est.get('rows')}, left out "
              f"{est.get('rows_left_out')}; overruns {summary.get('overruns')}, feedback late "
              f"{summary.get('feedback_late')}, missing {summary.get('feedback_missing')}, "
              f"emulator commands late {emu2.get('commands_late')}")
        for name, e in (("the loop's estimate", est), ("the batch estimate", batch)):
            if e.get("refusal", "none") != "none":
                print(f"     scene 2: {name} refused ({e.get('refusal')}): {e.get('reason')}")
        check(t.get("mode") == "identified", "scene 2: the summary records the identified mode")
        check(t.get("redesigns") == 1, "scene 2: one redesign")
        at = (t.get("redesigned_at_s") or [None])[0]
        end = t.get("window_end_s")
        print(f"     scene 2: the window closed at {end} s (10 s, extended to 18 s at most)")
        check(end is not None and 10.0 <= end < 18.1,
              f"scene 2: the window closed between 10 and 18 s: {end}")
        check(at is not None and end is not None and abs(at - end) < 1e-6,
              f"scene 2: the redesign at the window's end ({end} s): {at}")
        check(used.get("k0") == PLANT["k0"], f"scene 2: the design used has k0 = {PLANT['k0']}")
        check(abs(used.get("lambda", 9) - PLANT["lambda"]) <= 0.05,
              "scene 2: the design used has lambda within 0.05 of the plant's")
    return finish("identification")


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
