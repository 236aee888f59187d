#!/usr/bin/python3
"""Checks what tests/e2e/pair_in_vm.sh left in OUT against the behaviour wtsim documents.

  check_pair.py OUT OFFLINE_TELEMETRY_CSV DBC EDS

Reads the DBC and the EDS on their own (tests/e2e/canopen_dbc.py, no wtsim code) to decode the
candump log of the CANopen session. Prints the figures it measured and exits non-zero when an
expectation is violated.
"""
import csv
import json
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import canopen_dbc  # noqa: E402  (the independent DBC / EDS / candump reader)

DBC = None
RPM = 2 * math.pi / 60

failures = []


def expect(cond, what):
    print(("ok    " if cond else "FAIL  ") + what)
    if not cond:
        failures.append(what)


def load(path):
    with open(path) as f:
        return json.load(f)


def rc(path):
    with open(path) as f:
        return int(f.read().strip())


def decoded(f, d):
    """The frame's signals by the DBC ({} when it does not decode: that is a failed expectation)."""
    v = canopen_dbc.decode(DBC, f, d)
    expect_quiet(v is not None, f"frame {f:03X}#{d.hex()} decodes with the DBC")
    return v or {}


def frames_of(frames, fid):
    """The decoded signals of every frame with identifier fid, in order (by the DBC)."""
    return [decoded(f, d) for _, f, d in frames if f == fid]


def expect_quiet(cond, what):
    if not cond:
        expect(False, what)


def frame_bits(dlc, stuffing):
    """Bits of a classical CAN data frame with an 11-bit identifier: 47 + 8 DLC without stuffing;
    with the worst case of bit stuffing over the 34 + 8 DLC bits it applies to."""
    bits = 47 + 8 * dlc
    return bits + ((34 + 8 * dlc - 1) // 4 if stuffing else 0)


def candump(path):
    frames = []
    for line in open(path):
        m = re.match(r"^\((\d+\.\d+)\) (\S+) ([0-9A-Fa-f]+)#([0-9A-Fa-f]*)$", line.strip())
        if m:
            frames.append((float(m.group(1)), int(m.group(3), 16), bytes.fromhex(m.group(4))))
    return frames


def cyclictest_latencies(path):
    """The histogram (-h) of cyclictest, in microseconds, with overflows counted at the max."""
    counts = {}
    overflow = 0
    maximum = None
    for line in open(path):
        if line.startswith("# Histogram Overflows"):
            overflow = int(line.split(":")[1].split()[0])
        elif line.startswith("# Max Latencies"):
            maximum = int(line.split(":")[1].split()[0])
        elif line[0].isdigit():
            parts = line.split()
            if int(parts[1]):
                counts[int(parts[0])] = int(parts[1])
    values = []
    for us, n in sorted(counts.items()):
        values += [us] * n
    values += [maximum] * overflow
    return values


def pct(values, p):
    s = sorted(values)
    return s[min(len(s) - 1, max(0, int(round(p * len(s) + 0.4999)) - 1))]


def main():
    global DBC
    out, offline_csv, dbc_path, eds_path = sys.argv[1:5]
    DBC = canopen_dbc.read_dbc(dbc_path)
    eds = canopen_dbc.read_eds(eds_path)
    rated = 100.0  # N m: the shipped drive files (wtsim-emulated*.yaml), 0x6076 = 100000 mN m
    per_mille = rated / 1000.0

    # ---- scene 1: normal run ----
    n = os.path.join(out, "normal")
    ctl = load(os.path.join(n, "controller.json"))
    emu = load(os.path.join(n, "emulator.json"))
    expect(rc(os.path.join(n, "controller.rc")) == 0, "normal: controller exits 0")
    expect(rc(os.path.join(n, "emulator.rc")) == 0, "normal: emulator exits 0 on SIGTERM")
    expect(ctl["cycles"] >= 500 and ctl["cycles"] == ctl["cycles_requested"],
           f"normal: every cycle completed ({ctl['cycles']} of {ctl['cycles_requested']})")
    print(f"      start-up: NMT reset communication to both drives in Operation enabled "
          f"{ctl['startup_s']:.3f} s ({ctl['startup_cycles']} cycles after NMT start); "
          f"clean stop {ctl['stop_s']:.3f} s")
    expect(ctl["stopped_clean"] and all(x["drive_state"] == "ready to switch on" for x in ctl["nodes"]),
           "normal: the clean stop leaves both drives switched on but disabled (Ready to switch on)")
    # Not zero: under software emulation on a busy host a VM stall longer than the 30 ms
    # feedback timeout happens. Such a cycle is left out of the comparisons with the bus below.
    expect(ctl["feedback_missing"] <= 0.01 * ctl["cycles"],
           f"normal: feedback missing in at most 1 % of cycles ({ctl['feedback_missing']})")
    expect(ctl["realtime"]["sched_fifo"] and ctl["realtime"]["memory_locked"],
           "normal: controller ran SCHED_FIFO with memory locked")
    for who, s in (("controller", ctl), ("emulator", emu)):
        kib = s["locked_memory_kib"]
        expect(0 < kib < 32 * 1024, f"normal: {who} locked memory {kib / 1024:.1f} MiB < 32 MiB")
    err = emu["applied_delay_error_p99_of_period"]
    expect(err <= 0.01, f"normal: applied delay p99 within 1 % of T ({err * 100:.2g} %)")

    rows = list(csv.DictReader(open(os.path.join(n, "telemetry.csv"))))
    off = list(csv.DictReader(open(offline_csv)))
    period = ctl["period_s"]
    # Matched by time: a missed slot (an overrun) skips a cycle in the real-time run.
    pairs = [(r, off[round(float(r["time_s"]) / period)]) for r in rows
             if round(float(r["time_s"]) / period) < len(off)]
    speed_err = max(abs(float(a["speed_radps"]) - float(b["speed_radps"])) for a, b in pairs)
    speeds = [float(b["speed_radps"]) for _, b in pairs]
    span = max(speeds) - min(speeds)
    print(f"      speed: real-time vs offline, max |diff| {speed_err:.4g} rad/s over {len(pairs)} "
          f"cycles (offline speed range {span:.4g} rad/s); {ctl['overruns']} overruns")
    expect(speed_err < 0.03 * span + 0.1,
           "normal: speed trajectory agrees with the offline bench (max diff < 3 % of range + 0.1)")

    # The bus as candump recorded it: every frame explained by the DBC and the EDS (SDO by
    # CiA 301 with the EDS's objects), and the PDOs against the telemetry.
    frames = candump(os.path.join(n, "candump.log"))
    session = canopen_dbc.decode_session(canopen_dbc.read_candump(os.path.join(n, "candump.log")),
                                         DBC, eds)
    expect(not session.unexplained, f"normal: every frame of the session decodes with the DBC and "
           f"the EDS ({len(frames)} frames, {len(session.unexplained)} unexplained: "
           f"{session.unexplained[:3]})")
    failed = [str(t) for t in session.sdo if t.result != "ok"]
    # Per drive: upload 1000:00, 6076:00 and 60A9:00, download 6060:00 and 1017:00 (the shipped
    # files); the drive motor also 6502:00 and RPDO2's six (CSV), then the spin-up's 6060 = 9,
    # 6061, 6060 = 10, 6061, and the ramp stop's 6060 = 9, 6061.
    expect(not failed and len(session.sdo) == 10 + 1 + 6 + 4 + 2,
           f"normal: the start-up's SDO transfers ({len(session.sdo)}) all succeed {failed[:3]}")
    k0 = ctl["startup_cycles"]
    for node, prefix in ((1, "drive"), (2, "generator")):
        cmds = frames_of(frames, 0x200 + node)
        col = "drive_torque_nm" if node == 1 else "generator_torque_nm"
        expect(len(cmds) >= k0 + len(rows), f"normal: candump saw {len(cmds)} RPDO1 of node {node}")
        bad = sum(1 for i, r in enumerate(rows)
                  if abs(cmds[k0 + i][prefix + "_target_torque"] * per_mille - float(r[col])) > 0.05 + 1e-9
                  or cmds[k0 + i][prefix + "_controlword"] != 0x000F)
        expect(bad == 0, f"normal: node {node}'s RPDO1 (0x000F, target in per thousand) equals the "
               f"telemetry's {col} within the quantisation ({bad} differ)")
        before = [c[prefix + "_target_torque"] for c in cmds[:k0]]
        expect(all(v == 0 for v in before),
               f"normal: node {node} got no torque before Operation enabled ({len(before)} cycles)")
    # The speed of each cycle against the bus, in the bus's order. windows[j] (aligned with cmds
    # above): the speeds of node 1's TPDO1s after the last SYNC before node 1's j-th RPDO1, what
    # the master had for that cycle. A cycle whose feedback came too late holds the last speed
    # (feedback_ok 0). A synchronous TPDO1 does not say which SYNC it answers: a drive late by
    # more than a cycle (a guest stalled on a loaded host) answers the previous SYNC after the
    # next one, and the master may read that before the cycle's own answer comes.
    windows, current = [], []
    for _, f, d in frames:
        if f == 0x080:
            current = []
        elif f == 0x181:
            current.append(decoded(f, d).get("drive_velocity_actual", math.nan) * RPM)
        elif f == 0x201:
            windows.append(current)
            current = []
    fb_bad = fb_late = 0
    for i, r in enumerate(rows):
        if r["feedback_ok"] != "1":
            continue
        got = windows[k0 + i] if k0 + i < len(windows) else []
        fb_late += len(got) > 1
        fb_bad += not any(abs(v - float(r["speed_radps"])) <= 1e-9 for v in got)
    expect(fb_bad == 0, f"normal: node 1's TPDO1 velocity equals the telemetry speed: one of the "
           f"cycle's own TPDO1s, between its SYNC and its RPDO1 ({fb_bad} differ; {fb_late} cycles "
           f"with two, one of them a late answer to the SYNC before)")

    # The cycle's bus load, counted from candump over the ready cycles.
    syncs = [t for t, f, _ in frames if f == 0x080]
    t_begin, t_end = syncs[k0], syncs[k0 + len(rows) - 1]
    window = [(f, len(d)) for t, f, d in frames if t_begin <= t < t_end]
    cycles = len([1 for f, _ in window if f == 0x080])
    nominal = sum(frame_bits(dlc, False) for _, dlc in window) / cycles
    worst = sum(frame_bits(dlc, True) for _, dlc in window) / cycles
    per_cycle = len(window) / cycles
    print(f"      bus load: {per_cycle:.2f} frames per cycle, {nominal:.0f} bits (worst-case "
          f"stuffing {worst:.0f}); utilisation at 500 kbit/s {100 * nominal / (period * 500e3):.2f} % "
          f"({100 * worst / (period * 500e3):.2f} %), at 1 Mbit/s {100 * nominal / (period * 1e6):.2f} % "
          f"({100 * worst / (period * 1e6):.2f} %)")
    # SYNC, two TPDO1 and two RPDO1 a cycle, and three heartbeats every 100 ms (1.2 a cycle).
    expect(abs(per_cycle - 6.2) < 0.15, "normal: SYNC, 2 TPDO1, 2 RPDO1 a cycle and the heartbeats")

    # Wake-up latency beside cyclictest's, same priority and period, same run.
    ct = cyclictest_latencies(os.path.join(n, "cyclictest.txt"))
    w = ctl["wakeup_latency_us"]
    print(f"      wake-up latency us   controller p50 {w['p50']:.0f} p99 {w['p99']:.0f} max {w['max']:.0f}"
          f" | cyclictest p50 {pct(ct, .5)} p99 {pct(ct, .99)} max {max(ct)}  ({len(ct)} samples)")
    s2c = ctl["sync_to_command_us"]
    print(f"      SYNC-to-command us   p50 {s2c['p50']:.0f} p99 {s2c['p99']:.0f} max {s2c['max']:.0f}")
    expect(len(ct) >= 500, "normal: cyclictest ran alongside")

    # The controller's own bus log (candump format, written off the RT thread) holds the same
    # frames, and canplayer replays it. Compared identifier by identifier: a late TPDO is logged
    # when the controller reads it, candump saw it before.
    own_frames = candump(os.path.join(n, "bus.log"))
    ids = (0x80, 0x181, 0x182, 0x201, 0x202)
    same = all([d for _, f, d in own_frames if f == fid] ==
               [d for _, f, d in frames if f == fid][:sum(1 for _, f, _ in own_frames if f == fid)]
               for fid in ids)
    own = [fid for _, fid, _ in own_frames if fid in ids]
    expect(same and len(own) >= 5 * len(rows),
           f"normal: the controller's bus log matches candump ({len(own)} frames)")
    expect(rc(os.path.join(n, "replay.rc")) == 0 and len(candump(os.path.join(n, "replay.log"))) == 50,
           "normal: canplayer replays the bus log")

    # Without rights: one clear line and a non-zero exit, or --best-effort recorded.
    msg = open(os.path.join(n, "norights.out")).read().strip().splitlines()
    expect(rc(os.path.join(n, "norights.rc")) == 2 and len(msg) == 1 and "no real-time rights" in msg[0],
           f"no rights: refused in one line: {msg[-1] if msg else ''}")
    be = load(os.path.join(n, "besteffort.json"))
    expect(rc(os.path.join(n, "besteffort.rc")) == 0 and be["realtime"]["best_effort"]
           and not be["realtime"]["sched_fifo"] and be["realtime"]["warning"],
           "no rights: --best-effort runs and says so in the summary")

    # ---- scene 2: emulator killed: the drives' heartbeats stop ----
    c2 = load(os.path.join(out, "kill_emulator", "controller.json"))
    expect(rc(os.path.join(out, "kill_emulator", "controller.rc")) == 3,
           "kill emulator: controller trips with exit status 3")
    expect(c2["stopped_by"] == "heartbeat_lost" and c2["fault"]["cause"] == "heartbeat_lost",
           f"kill emulator: the heartbeat loss trips it (stopped by {c2['stopped_by']}, "
           f"{c2['feedback_missing']} feedback missing)")
    # The consumer time is 300 ms: latched after 7 or 8 cycles without a TPDO, then the five
    # cycles of the 0.2 s ramp.
    expect(c2["feedback_missing"] <= 8 + 5 + 2,
           f"kill emulator: latched within the heartbeat consumer time ({c2['feedback_missing']} missing)")
    f2 = candump(os.path.join(out, "kill_emulator", "candump.log"))
    last = frames_of(f2, 0x201)[-1]
    expect(last["drive_target_torque"] == 0, "kill emulator: the last RPDO1 targets zero torque")

    # ---- scene 3: controller killed: the drives fault on their own ----
    e3 = load(os.path.join(out, "kill_controller", "emulator.json"))
    expect(rc(os.path.join(out, "kill_controller", "emulator.rc")) == 0, "kill controller: emulator exits 0")
    codes = sorted({x["error_code"] for x in e3["nodes"]})
    expect(all(c in (0x8250, 0x8130) for c in codes) and e3["faulted_at_exit"],
           f"kill controller: both drives in Fault by the RPDO watchdog (0x8250) or the heartbeat "
           f"consumer (0x8130): 0x603F = {[hex(c) for c in codes]}")
    expect(all(x["drive_state"] == "fault" for x in e3["nodes"]) and e3["applied_torque_at_exit_nm"] == 0.0,
           "kill controller: torque ramped to zero, the drives latched in Fault")

    # ---- scene 3b: SIGTERM to the controller ----
    t = os.path.join(out, "term_controller")
    c3 = load(os.path.join(t, "controller.json"))
    cycles_logged = sum(1 for _ in open(os.path.join(t, "telemetry.csv"))) - 1
    expect(rc(os.path.join(t, "controller.rc")) == 0 and c3["stopped_by"] == "signal",
           f"SIGTERM: controller exits 0, stopped by {c3['stopped_by']}")
    expect(cycles_logged == c3["cycles"] and c3["cycles"] > 50,
           f"SIGTERM: telemetry flushed ({cycles_logged} rows for {c3['cycles']} cycles)")
    f3 = candump(os.path.join(t, "candump.log"))
    r3 = frames_of(f3, 0x201)
    cws = [c["drive_controlword"] for c in r3]
    expect(r3[-1]["drive_target_torque"] == 0 and cws[-1] == 0x0006 and 0x0007 in cws[-6:],
           f"SIGTERM: torque 0, then disable operation (0x0007) and shutdown (0x0006): "
           f"last controlwords {[hex(c) for c in cws[-4:]]}")
    nmt = [d for _, f, d in f3 if f == 0x000]
    expect(0x80 in [d[0] for d in nmt], "SIGTERM: NMT enter pre-operational at the end")
    again = load(os.path.join(t, "again.json"))
    expect(rc(os.path.join(t, "again.rc")) == 0 and again["stopped_by"] == "duration",
           f"SIGTERM: a second controller starts the same drives again without a fault reset "
           f"(stopped by {again['stopped_by']}, start-up {again['startup_s']:.3f} s)")

    # ---- scene 4: link down ----
    c4 = load(os.path.join(out, "link", "controller.json"))
    e4 = load(os.path.join(out, "link", "emulator.json"))
    expect(rc(os.path.join(out, "link", "controller.rc")) == 3
           and c4["stopped_by"] in ("heartbeat_lost", "feedback_missing"),
           f"link down: controller trips on the long outage (stopped by {c4['stopped_by']}, "
           f"{c4['feedback_missing']} feedback missing)")
    t4 = list(csv.DictReader(open(os.path.join(out, "link", "telemetry.csv"))))
    # The scene takes vcan0 down for 0.1 s once the run has 75 cycles (3 s), and for 3 s about
    # 4 s later: the short outage is the first cycles without feedback after the rows written
    # when the scene started it (short_after_rows), the long one the first run of more than 10
    # (the short one is about 6). Between the two, from 0.5 s after the
    # short one, feedback is back on every cycle; no fixed times, as a loaded host starts both
    # later.
    after = int(open(os.path.join(out, "link", "short_after_rows")).read())
    short_end, t_long, run = None, None, []
    for r in t4[max(after, 0):]:
        ok = r["feedback_ok"] == "1"
        if short_end is None:
            if not ok:
                run.append(float(r["time_s"]))
            elif run:
                short_end, run = float(r["time_s"]), []
            continue
        run = [] if ok else run + [float(r["time_s"])]
        if len(run) > 10:
            t_long = run[0]
            break
    # A guest stalled on a loaded host can miss the 30 ms feedback window once (scene 1 allows
    # that too): between the outages a lone cycle without feedback is a stall, two in a row or
    # more than 2 % of the cycles are not the feedback back.
    start = (short_end or 0) + 0.5
    between = [r["feedback_ok"] == "1" for r in t4 if start < float(r["time_s"]) < (t_long or 0)]
    missing = between.count(False)
    in_a_row = any(not a and not b for a, b in zip(between, between[1:]))
    expect(short_end is not None and t_long is not None and t_long - start >= 1.5
           and not in_a_row and missing <= max(1, 0.02 * len(between)),
           "link down: the short outage is ridden through, feedback back afterwards "
           f"(the short outage over at {short_end} s, the long one at {t_long} s; "
           f"{missing} lone cycle(s) of {len(between)} between without feedback)")
    expect(open(os.path.join(out, "link", "short_state")).read().strip() == "down",
           "link down: the short outage took vcan0 down")
    expect(c4["bus"]["down_events"] + c4["send_failures"] > 0, "link down: controller reported it")
    expect(e4["faulted_at_exit"] and rc(os.path.join(out, "link", "emulator.rc")) == 0,
           "link down: the drives faulted on the long outage (a safe state) and the emulator exited cleanly")

    if failures:
        print(f"{len(failures)} expectation(s) failed")
        sys.exit(1)
    print("all expectations met")


if __name__ == "__main__":
    main()
