#!/usr/bin/env python3
"""A whole CANopen session, decoded by an independent reader.

  canopen_session_log_test.py SESSION_LOG_PROGRAM SOURCE_DIR

SESSION_LOG_PROGRAM (tests/support/canopen_session_log.cpp) runs the controller's
canopen::Master against the two emulated drives of config/drives/wtsim-emulated.yaml and
wtsim-emulated-generator.yaml in memory and writes every frame as a candump -L log. This test
decodes that log with tests/e2e/canopen_dbc.py (no wtsim code), config/can/wtsim.dbc and
config/can/wtsim-drive.eds, and holds it to CiA 301 and CiA 402:
  - every frame is explained (by the DBC; SDO by CiA 301 with the objects from the EDS);
  - the start-up: NMT reset communication, each drive's boot-up, the SDO configuration (device
    type 402, rated torque 100 N m, mode 10 CST, heartbeat 100 ms), NMT start, heartbeats
    operational;
  - per drive, the controlwords 0x0006, 0x0007, 0x000F in that order and the statusword through
    Switch on disabled, Ready to switch on, Switched on to Operation enabled (mask 0x6F = 0x27);
  - no nonzero target torque before that drive's TPDO said Operation enabled, then the asked
    target, actuated a SYNC later and reported by torque actual; the shaft's acceleration seen
    through the velocity actual (the DBC's 0.001 rpm scale) is what the net torque gives;
  - the clean stop: target 0, then 0x0007 and 0x0006 down to Ready to switch on (0x21), NMT
    enter pre-operational, heartbeats pre-operational, and no SYNC or PDO after it;
  - SYNC every 40 ms without counter (DLC 0).
Prints one line per check and "N passed, M failed"; exits 1 when a check fails.
"""
import math
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import canopen_dbc as co  # noqa: E402

results = []


def check(cond, what):
    print(("ok    " if cond else "FAIL  ") + what)
    results.append(bool(cond))
    return cond


def collapse(values):
    out = []
    for v in values:
        if not out or out[-1] != v:
            out.append(v)
    return out


def is_subsequence(needle, hay):
    it = iter(hay)
    return all(any(x == y for y in it) for x in needle)


def state(sw):
    """CiA 402's state of a statusword."""
    if sw & 0x4F == 0x00:
        return "not ready to switch on"
    if sw & 0x4F == 0x40:
        return "switch on disabled"
    if sw & 0x4F == 0x0F:
        return "fault reaction active"
    if sw & 0x4F == 0x08:
        return "fault"
    return {0x21: "ready to switch on", 0x23: "switched on", 0x27: "operation enabled",
            0x07: "quick stop active"}.get(sw & 0x6F, f"no state (0x{sw:04X})")


def main(argv):
    if len(argv) != 3:
        print(__doc__)
        return 2
    program, source = argv[1], argv[2]
    dbc = co.read_dbc(os.path.join(source, "config/can/wtsim.dbc"))
    eds = co.read_eds(os.path.join(source, "config/can/wtsim-drive.eds"))
    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "session.log")
        run = subprocess.run(
            [program, log, os.path.join(source, "config/drives/wtsim-emulated.yaml"),
             os.path.join(source, "config/drives/wtsim-emulated-generator.yaml")],
            capture_output=True, text=True, timeout=120)
        sys.stderr.write(run.stderr)
        if not check(run.returncode == 0,
                     f"the session ran to its clean stop (exit {run.returncode})"):
            return 1
        facts = {}
        for line in run.stdout.splitlines():
            key, *values = line.split()
            facts[key] = [float(v) for v in values]
        frames = co.read_candump(log)
    targets = {1: int(facts["targets_permille"][0]), 2: int(facts["targets_permille"][1])}
    inertia, period = facts["inertia_kgm2"][0], facts["period_s"][0]

    session = co.decode_session(frames, dbc, eds)
    ev = session.events
    for i, t, cid, data, reason in session.unexplained[:20]:
        print(f"      frame {i} ({t:.6f}) {cid:03X}#{data.hex().upper()}: {reason}")
    check(not session.unexplained and len(ev) > 300,
          f"all {len(ev)} frames explained by the DBC, CiA 301 and the EDS "
          f"({len(session.unexplained)} not)")
    check(all(f.time_us >= p.time_us for p, f in zip(frames, frames[1:])),
          "the timestamps never go back")

    # NMT and the boot-up.
    nmt = [(e.i, e.data[0], e.data[1]) for e in ev if e.kind == "NMT"]
    check([(c, n) for _, c, n in nmt] == [(0x82, 0), (0x01, 1), (0x01, 2), (0x80, 1), (0x80, 2)],
          "NMT: reset communication (all), start 1 and 2, enter pre-operational 1 and 2: "
          + " ".join(f"{c:02X}:{n}" for _, c, n in nmt))
    reset_at = nmt[0][0] if nmt else 0
    start_at = {n: i for i, c, n in nmt if c == 0x01}
    stop_at = {n: i for i, c, n in nmt if c == 0x80}
    for node in (1, 2):
        hb = [(e.i, e.data[0]) for e in ev if e.kind == "heartbeat" and e.node == node]
        boot = [i for i, s in hb if s == 0 and i > reset_at]
        check(len(boot) == 1, f"node {node}: one boot-up after the NMT reset communication")
        sdo = [t for t in session.sdo if t.node == node]
        check(boot and sdo and all(boot[0] < t.frames[0] and t.frames[-1] < start_at.get(node, 0)
                                   for t in sdo),
              f"node {node}: its SDO configuration between its boot-up and its NMT start")
        check(any(s == 5 for i, s in hb if start_at.get(node, 1 << 30) < i < stop_at.get(node, 0))
              and all(s == 5 for i, s in hb if start_at.get(node, 1 << 30) < i
                      < stop_at.get(node, 0)),
              f"node {node}: heartbeats operational between NMT start and stop")
        after = [s for i, s in hb if i > stop_at.get(node, 1 << 30)]
        check(after and all(s == 0x7F for s in after),
              f"node {node}: heartbeats pre-operational after the stop ({len(after)})")

        # The SDO transfers: each named from the EDS, none aborted, the expected ones.
        check(sdo and all(t.name and t.result == "ok" for t in sdo),
              f"node {node}: {len(sdo)} SDO transfers, each names an EDS object and succeeded: "
              + "; ".join(f"{t.kind} {t.index:04X}:{t.subindex:02X} {t.name}" for t in sdo))
        done = {(t.kind, t.index, t.subindex): t.value for t in sdo}
        named = {(t.index, t.subindex): t.name for t in sdo}
        standard = {(0x1000, 0): "Device type", (0x6076, 0): "Motor rated torque",
                    (0x6060, 0): "Modes of operation", (0x1017, 0): "Producer heartbeat time"}
        check(all(named.get(k) == n for k, n in standard.items()),
              f"node {node}: the EDS names them as CiA 301/402 do")
        dev_type = done.get(("upload", 0x1000, 0))
        check(dev_type is not None and dev_type & 0xFFFF == 402,
              f"node {node}: 1000:00 Device type read, profile 402 ({dev_type!r})")
        check(done.get(("upload", 0x6076, 0)) == 100_000,
              f"node {node}: 6076:00 Motor rated torque read, 100000 mN m")
        check(done.get(("download", 0x6060, 0)) == 10,
              f"node {node}: 6060:00 Modes of operation written, 10 (CST)")
        check(done.get(("download", 0x1017, 0)) == 100,
              f"node {node}: 1017:00 Producer heartbeat time written, 100 ms")

    # SYNC: no counter, every period.
    syncs = [e for e in ev if e.kind == "SYNC"]
    check(syncs and all(len(e.data) == 0 for e in syncs), f"{len(syncs)} SYNC, all DLC 0")
    gaps = {round((b.time - a.time) * 1e6) for a, b in zip(syncs, syncs[1:])}
    check(gaps == {round(period * 1e6)}, f"SYNC every {period * 1e3:g} ms ({sorted(gaps)} us)")
    last_nmt = nmt[-1][0] if nmt else 0
    check(syncs and syncs[-1].i < last_nmt and not any(
        e.kind in ("SYNC", "TPDO1", "RPDO1") for e in ev if e.i > last_nmt),
        "no SYNC or PDO after NMT enter pre-operational")

    for node, name in ((1, "drive"), (2, "generator")):
        # (A frame the DBC could not decode has no signals: it is counted above.)
        rpdo = [e for e in ev if e.kind == "RPDO1" and e.node == node and e.signals]
        tpdo = [e for e in ev if e.kind == "TPDO1" and e.node == node and e.signals]
        cws = [e.signals[f"{name}_controlword"] for e in rpdo]
        sws = [e.signals[f"{name}_statusword"] for e in tpdo]
        check(is_subsequence([0x0006, 0x0007, 0x000F], collapse(cws)),
              f"{name}: controlwords 0x0006, 0x0007, 0x000F in that order "
              f"({' '.join(f'{c:04X}' for c in collapse(cws))})")
        check(collapse(cws) == [0x0006, 0x0007, 0x000F, 0x0007, 0x0006]
              or collapse(cws) == [0x0000, 0x0006, 0x0007, 0x000F, 0x0007, 0x0006],
              f"{name}: and nothing else but the stop's 0x0007, 0x0006 (0x0000 before a first "
              "statusword)")
        states = collapse(state(s) for s in sws)
        check(states == ["switch on disabled", "ready to switch on", "switched on",
                         "operation enabled", "switched on", "ready to switch on"],
              f"{name}: statusword states {' -> '.join(states)}")
        enabled = [e.i for e in tpdo if e.signals[f"{name}_statusword"] & 0x6F == 0x27]
        check(enabled, f"{name}: statusword reaches Operation enabled (& 0x6F = 0x27)")
        if not enabled:
            continue
        check(all(e.signals[f"{name}_sw_remote"] == 1 for e in tpdo), f"{name}: remote (bit 9) set")

        # The target torque: never nonzero before Operation enabled, then the asked one.
        torque = [(e.i, e.signals[f"{name}_target_torque"]) for e in rpdo]
        nonzero = [(i, t) for i, t in torque if t != 0]
        check(nonzero and nonzero[0][0] > enabled[0],
              f"{name}: no nonzero target torque before its TPDO said Operation enabled")
        check(nonzero and all(t == targets[node] for _, t in nonzero) and len(nonzero) >= 50,
              f"{name}: {len(nonzero)} RPDOs with the asked target {targets[node]} per thousand "
              f"({targets[node] / 10:g} N m with the shipped 100 N m rating)")
        if not nonzero:
            continue
        first, last = nonzero[0][0], nonzero[-1][0]
        check(all(t != 0 for i, t in torque if first <= i <= last)
              and all(t == 0 for i, t in torque if i > last),
              f"{name}: one run of targets, then 0 to the end (the stop)")
        # Torque actual: 0 until the target is actuated (at the SYNC after the RPDO) and
        # reported (sampled at a SYNC, over the period before it), then the target.
        sync_after = [e.i for e in syncs if e.i > first]
        actual = [(e.i, e.signals[f"{name}_torque_actual"]) for e in tpdo]
        reported = [i for i, a in actual if a == targets[node]]
        check(all(a == 0 for i, a in actual if i < first) and reported
              and len(sync_after) >= 2 and sync_after[0] < reported[0] < sync_after[2],
              f"{name}: torque actual 0 before, the target from the second SYNC after the "
              "first nonzero RPDO on")

    # The shaft: both torques act on it; the velocity actual (in rpm by the DBC's scale) grows
    # by (T1 + T2) / J * T per cycle, in rad/s, while both are reported.
    net_nm = (targets[1] + targets[2]) / 1000 * 100.0
    per_cycle_rpm = net_nm / inertia * period * 60 / (2 * math.pi)
    v = [(e.signals["drive_velocity_actual"], e.signals["drive_torque_actual"]) for e in ev
         if e.kind == "TPDO1" and e.node == 1 and e.signals]
    g = [e.signals["generator_velocity_actual"] for e in ev
         if e.kind == "TPDO1" and e.node == 2 and e.signals]
    check([x for x, _ in v] == g, "drive and generator report the same shaft speed")
    steps = [b[0] - a[0] for a, b in zip(v, v[1:]) if a[1] and b[1]]
    check(len(steps) >= 45 and all(abs(s - per_cycle_rpm) <= 0.0015 for s in steps),
          f"velocity actual grows {per_cycle_rpm:.4f} rpm a cycle under {net_nm:g} N m net "
          f"(J = {inertia} kg m^2), within the 0.001 rpm unit: "
          f"{min(steps, default=0):.4f}..{max(steps, default=0):.4f}")
    torqued = sum(1 for _, t in v if t)
    check(v and v[0][0] == 0 and abs(v[-1][0] - per_cycle_rpm * torqued) <= 0.001,
          f"from 0 to {v[-1][0] if v else 0:.3f} rpm after {torqued} periods of torque "
          f"({per_cycle_rpm * torqued:.3f} expected)")

    passed = sum(results)
    print(f"{passed} passed, {len(results) - passed} failed")
    return 0 if passed == len(results) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
