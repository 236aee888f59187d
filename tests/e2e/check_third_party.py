#!/usr/bin/env python3
"""The emulated drive driven by a third-party CANopen master, checked from the bus alone.

  check_third_party.py OUT EDS DBC

OUT is what tests/e2e/third_party_master.sh left (inside the VM harness): candump.log (the whole
session as candump -L saw it), sdo.txt (each SDO request and the answer the script waited for),
emulator.json / emulator.rc (wtsim-emulator's summary and exit status), failures.txt (what the
script itself saw go wrong). EDS is the drive's config/can/wtsim-drive.eds, DBC
config/can/wtsim.dbc. No wtsim code: the log is decoded by tests/e2e/canopen_dbc.py, and held
to CiA 301, CiA 402 and the EDS:
  - every frame is explained (decode_session: the DBC, SDO by CiA 301 with the EDS's objects),
    with TPDO1 decoded by the mapping the master wrote (the DBC's TPDO1 describes the default
    mapping: its signals are moved to the offsets of the new one), and no SDO aborts;
  - the answers the script saved are the ones on the bus; the uploads give the EDS defaults
    (0x1000 = 0x00020192, 0x1018, ...) or what was written before; every download is to an
    object the EDS says is writable (rw/rww/wo), and the remapping follows CiA 301's sequence,
    in pre-operational;
  - NMT: reset communication, a boot-up, heartbeats pre-operational / operational /
    pre-operational; no EMCY, no PDO outside operational;
  - TPDO1 after the remapping: 6 bytes (statusword, velocity actual), one per SYNC; the
    statusword at each SYNC is the state the controlword actuated at that SYNC commands, and
    the walk is Switch on disabled -> Ready to switch on (& 0x6F = 0x21) -> Switched on (0x23)
    -> Operation enabled (0x27) -> Switched on -> Ready to switch on;
  - the speed (0x606C, 0.001 min^-1: rpm * 2 pi / 60 rad/s) against the TPDO timestamps: in the
    middle half of the window where the target torque is in force (from (k0 + lambda0) T =
    0.18 s after the SYNC of the cycle that sent it, or from the SYNC that actuates it when
    this script's slow cycles bring that later, to the same instant of the cycle that sent 0),
    its slope is torque / J_s (10 N m / 0.72 kg m^2) within 5 %; before and after, it is flat
    (|slope| < 0.5 rad/s^2); the speed gained is torque / J_s times the window's length, and
    the fitted line meets the flat levels within one period of those instants.
Prints the figures, one line per check and "N passed, M failed"; writes OUT/figures.json; exits
1 when a check fails.
"""
import copy
import json
import math
import os
import sys

# canopen_dbc.py lives next to this file (tests/e2e/).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import canopen_dbc as co  # noqa: E402

NODE = 1
J_S = 0.72             # kg m^2, the bench's shaft (config/scenarios/table1.yaml bench.inertia_kgm2)
DELAY_S = 0.18         # (k0 + lambda0) T = (4 + 0.5) * 0.04 s (table1.yaml bench.delay)
SLOPE_TOLERANCE = 0.05
FLAT_RADPS2 = 0.5
RPM_TO_RADPS = 2.0 * math.pi / 60.0
TPDO1, RPDO1, SDO_RX, SDO_TX, HEARTBEAT = 0x181, 0x201, 0x581, 0x601, 0x701

results = []


def check(cond, what):
    print(("ok    " if cond else "FAIL  ") + what)
    results.append(bool(cond))
    return cond


def fit(points):
    """Least-squares line through [(t, y)]: (slope, intercept, rms residual); None when fewer
    than 3 points."""
    if len(points) < 3:
        return None
    n = len(points)
    mt = sum(t for t, _ in points) / n
    my = sum(y for _, y in points) / n
    stt = sum((t - mt) ** 2 for t, _ in points)
    if stt == 0:
        return None
    slope = sum((t - mt) * (y - my) for t, y in points) / stt
    icpt = my - slope * mt
    rms = math.sqrt(sum((y - icpt - slope * t) ** 2 for t, y in points) / n)
    return slope, icpt, rms


# ---- CiA 402 ----

SOD, RTSO, SO, OE = "Switch on disabled", "Ready to switch on", "Switched on", "Operation enabled"


def state_of(sw):
    if sw & 0x4F == 0x40:
        return SOD
    if sw & 0x4F == 0x00:
        return "Not ready to switch on"
    if sw & 0x4F == 0x08:
        return "Fault"
    if sw & 0x4F == 0x0F:
        return "Fault reaction active"
    return {0x21: RTSO, 0x23: SO, 0x27: OE, 0x07: "Quick stop active"}.get(sw & 0x6F,
                                                                           f"? 0x{sw:04X}")


def next_state(state, cw):
    """CiA 402's transition for the device-control commands this master sends (None: one it
    does not send from that state)."""
    if cw & 0x0080:
        return None  # fault reset: not used here
    if cw & 0x0002 == 0:  # disable voltage (bit 1 clear)
        return SOD
    if cw & 0x0006 == 0x0002:  # quick stop
        return None
    command = cw & 0x000F
    if command == 0x0006:  # shutdown
        return RTSO if state in (SOD, RTSO, SO, OE) else None
    if command == 0x0007:  # switch on / disable operation
        return {RTSO: SO, SO: SO, OE: SO, SOD: SOD}.get(state)
    if command == 0x000F:  # enable operation (switch on + enable operation from RTSO)
        return {SO: OE, OE: OE, RTSO: OE, SOD: SOD}.get(state)
    return None


# ---- the mapping the master wrote, and the DBC made to follow it ----

def mapping_entries(values):
    """[(object index, subindex, bits)] of a PDO mapping record from its values {sub: value}."""
    n = values.get(0, 0)
    out = []
    for s in range(1, n + 1):
        v = values.get(s, 0)
        out.append((v >> 16, (v >> 8) & 0xFF, v & 0xFF))
    return out


def remapped_dbc(dbc, default_map, new_map):
    """A copy of dbc whose TPDO1 (node 1) is laid out by new_map instead of default_map: each
    of the DBC's signals is assigned to the default-mapped object whose bits it lies in and
    moved to that object's offset in the new mapping (dropped when the object is no longer
    mapped). Returns (dbc, problems)."""
    def offsets(entries):
        out, bit = {}, 0
        for index, sub, bits in entries:
            out[(index, sub)] = (bit, bits)
            bit += bits
        return out, bit

    old, _ = offsets(default_map)
    new, total = offsets(new_map)
    problems = []
    db = copy.deepcopy(dbc)
    msg = db.messages[TPDO1]
    kept = []
    covered = set()
    for s in msg.signals:
        if not s.little_endian:
            problems.append(f"{s.name}: a big-endian signal in TPDO1")
            continue
        owner = [k for k, (b, n) in old.items() if b <= s.start and s.start + s.length <= b + n]
        if not owner:
            problems.append(f"{s.name} lies in no object of the default mapping")
            continue
        obj = owner[0]
        if obj not in new:
            continue
        covered.add(obj)
        s.start += new[obj][0] - old[obj][0]
        kept.append(s)
    for obj in new:
        if obj not in covered:
            problems.append(f"the DBC has no signal for {obj[0]:04X}:{obj[1]:02X}, newly mapped")
    msg.signals = kept
    msg.length = total // 8
    return db, problems


def main(argv):
    if len(argv) != 4:
        print(__doc__)
        return 2
    out, eds_path, dbc_path = argv[1:4]
    eds = co.read_eds(eds_path)
    dbc = co.read_dbc(dbc_path)
    log = os.path.join(out, "candump.log")
    frames = co.read_candump(log)
    figures = {"frames": len(frames)}
    print(f"{len(frames)} frames in {log}")

    failures_txt = os.path.join(out, "failures.txt")
    script_problems = open(failures_txt).read().strip() if os.path.exists(failures_txt) else ""
    check(not script_problems, "the script saw no timeout or abort"
          + (f": {script_problems}" if script_problems else ""))

    def default(index, sub):
        return co.default_value(eds[(index, sub)], NODE)

    # ---- first pass: the SDO transfers (the default DBC; TPDO1's new length aside) ----
    first = co.decode_session(frames, dbc, eds)
    sdo = [t for t in first.sdo if t.node == NODE]
    nmt = [e for e in first.events if e.kind == "NMT"]

    def nmt_time(cs):
        ts = [e.time for e in nmt if e.data[0] == cs and e.data[1] in (0, NODE)]
        return ts[0] if ts else None

    t_reset, t_start, t_preop = nmt_time(0x82), nmt_time(0x01), nmt_time(0x80)
    check(None not in (t_reset, t_start, t_preop) and t_reset < t_start < t_preop,
          "NMT: reset communication, start, enter pre-operational (node 1), in that order")
    if None in (t_reset, t_start, t_preop):
        return finish(out, figures)

    # The mapping 0x1A00 and COB-ID 0x1800:01 in force at NMT start: the EDS defaults, then the
    # successful downloads in order.
    map_values = {s: default(0x1A00, s) for s in range(0, 9)}
    default_map = mapping_entries(map_values)
    cob = default(0x1800, 1)
    written = {}
    for t in sdo:
        if t.kind != "download" or t.result != "ok" or t.start_time > t_start:
            continue
        written[(t.index, t.subindex)] = t.value
        if t.index == 0x1A00:
            map_values[t.subindex] = t.value
        if (t.index, t.subindex) == (0x1800, 1):
            cob = t.value
    new_map = mapping_entries(map_values)
    figures["tpdo1_mapping"] = [f"{i:04X}{s:02X}{b:02X}" for i, s, b in new_map]
    print("TPDO1 mapping at NMT start: " + ", ".join(
        f"{i:04X}:{s:02X} ({eds[(i, s)]['ParameterName']}, {b} bits)" for i, s, b in new_map))
    check(new_map == [(0x6041, 0, 16), (0x606C, 0, 32)],
          "TPDO1 remapped to statusword 0x6041 + velocity actual 0x606C")
    check(cob == default(0x1800, 1) and not cob & 0x80000000,
          f"TPDO1 COB-ID 0x{cob:08X} is the EDS's ($NODEID+0x180) and valid")

    ddbc, problems = remapped_dbc(dbc, default_map, new_map)
    check(not problems, "the DBC's TPDO1 signals follow the new mapping"
          + (": " + "; ".join(problems) if problems else ""))

    # ---- the whole session, every frame explained ----
    session = co.decode_session(frames, ddbc, eds)
    for i, t, cid, data, reason in session.unexplained[:20]:
        print(f"  UNEXPLAINED frame {i} ({t:.6f}) {cid:03X}#{data.hex().upper()}: {reason}")
    check(not session.unexplained,
          f"every frame explained by the DBC (TPDO1 as remapped) and CiA 301 "
          f"({len(session.unexplained)} unexplained)")
    sdo = [t for t in session.sdo if t.node == NODE]
    aborts = [t for t in sdo if t.result != "ok"]
    for t in aborts:
        print(f"  {t}")
    check(not aborts, f"{len(sdo)} SDO transfers, none aborted or left open")

    # ---- the answers the script waited for are the bus's ----
    saved = [line.rstrip("\n").split("|", 2)
             for line in open(os.path.join(out, "sdo.txt")) if line.strip()]
    log_lines = {line.strip() for line in open(log)}
    missing = [s for s in saved if s[2] == "TIMEOUT" or s[2].strip() not in log_lines]
    check(saved and not missing, f"{len(saved)} SDO answers saved by the script, each on the bus"
          + (f" (not: {[s[0] for s in missing]})" if missing else ""))

    # ---- uploads against the EDS, downloads where the EDS allows them ----
    wrote = {}
    checked = set()
    bad = []
    for t in sdo:
        key = (t.index, t.subindex)
        entry = eds.get(key)
        if t.kind == "download":
            access = entry["AccessType"] if entry else None
            if access not in ("rw", "rww", "wo"):
                bad.append(f"download {t.index:04X}:{t.subindex:02X}: the EDS says {access}")
            if t.start_time > t_start and (t.index & 0xFF00) in (0x1400, 0x1600, 0x1800, 0x1A00):
                bad.append(f"download {t.index:04X}:{t.subindex:02X} outside pre-operational")
            if t.result == "ok":
                wrote[key] = t.value
            continue
        if t.result != "ok" or entry is None:
            continue
        if key == (0x6061, 0):
            expected = wrote.get((0x6060, 0), default(0x6060, 0))
        elif key in wrote:
            expected = wrote[key]
        else:
            expected = default(*key)
        checked.add(key)
        shown = f"0x{t.value:X}" if isinstance(t.value, int) else repr(t.value)
        want = f"0x{expected:X}" if isinstance(expected, int) else repr(expected)
        ok = t.value == expected
        print(f"  {'ok ' if ok else 'BAD'} upload {t.index:04X}:{t.subindex:02X} "
              f"{t.name}: {shown} (expected {want})")
        if not ok:
            bad.append(f"upload {t.index:04X}:{t.subindex:02X} = {shown}, expected {want}")
    check(not bad, "uploads give the EDS defaults (or the value written), downloads only to "
          "rw/rww objects, the PDO objects only in pre-operational"
          + (": " + "; ".join(bad) if bad else ""))
    check({(0x1000, 0), (0x1018, 1), (0x1018, 2)} <= checked,
          "0x1000, 0x1018:01, 0x1018:02 read")
    dev_type = next((t.value for t in sdo if (t.index, t.subindex) == (0x1000, 0)
                     and t.kind == "upload" and t.result == "ok"), None)
    check(dev_type is not None and dev_type & 0xFFFF == 402,
          f"device type 0x{dev_type or 0:08X}: CiA 402 (0x0192) in the low word")
    check(wrote.get((0x6060, 0)) == 10 and any(
        (t.index, t.kind, t.value) == (0x6061, "upload", 10) for t in sdo),
        "0x6060 = 10 (CST) written, 0x6061 reads 10")
    rated = next((t.value for t in sdo if (t.index, t.subindex) == (0x6076, 0)
                  and t.result == "ok"), default(0x6076, 0))
    figures["rated_torque_nm"] = rated / 1000.0

    # The remapping by CiA 301's sequence (pre-operational, between the boot-up and NMT start).
    steps = [(t.index, t.subindex, t.value) for t in sdo if t.kind == "download"
             and t.result == "ok" and t.index in (0x1800, 0x1A00) and t.start_time < t_start]
    want_cob = default(0x1800, 1)
    seq_ok = False
    try:
        a = steps.index((0x1800, 1, want_cob | 0x80000000))
        b = steps.index((0x1A00, 0, 0), a)
        c = steps.index((0x1A00, 1, 0x60410010), b)
        d = steps.index((0x1A00, 2, 0x606C0020), c)
        e = steps.index((0x1A00, 0, 2), d)
        f = steps.index((0x1800, 1, want_cob), e)
        seq_ok = (0x1800, 2, 1) in steps[a:f]
    except ValueError:
        pass
    print("  remapping: " + ", ".join(f"{i:04X}:{s:02X}=0x{v:X}" for i, s, v in steps))
    check(seq_ok, "remapping sequence: 0x1800:01 bit 31 set, 0x1800:02 = 1, 0x1A00:00 = 0, "
          "0x1A00:01/02, 0x1A00:00 = 2, 0x1800:01 bit 31 clear")

    # ---- NMT, heartbeats, EMCY ----
    hb = [(e.time, e.data[0]) for e in session.events if e.can_id == HEARTBEAT]
    boot = [t for t, s in hb if s == 0x00 and t > t_reset]
    check(boot and boot[0] < min([t.start_time for t in sdo] + [t_start]),
          "boot-up (701#00) after the reset communication, before the first SDO")
    pre = {s for t, s in hb if boot and boot[0] < t < t_start}
    op = {s for t, s in hb if t_start + 0.05 < t < t_preop}
    post = {s for t, s in hb if t > t_preop + 0.05}
    check(pre == {0x7F} and op == {0x05} and post <= {0x7F},
          f"heartbeats: pre-operational {sorted(pre)}, operational {sorted(op)}, "
          f"after enter pre-operational {sorted(post)}")
    emcy = [e for e in session.events if e.kind == "EMCY"]
    for e in emcy:
        print(f"  ({e.time:.6f}) {e.text}")
    check(not emcy, f"no EMCY ({len(emcy)})")
    pdos_out = [e for e in session.events if e.kind and e.kind.startswith("TPDO")
                and not t_start < e.time < t_preop + 0.01]
    check(not pdos_out, f"no TPDO outside operational ({len(pdos_out)})")
    other_tpdo = [e for e in session.events if e.kind in ("TPDO2", "TPDO3", "TPDO4")]
    check(not other_tpdo, "TPDO2..4 silent (not valid)")

    # ---- the cycles: RPDO1, SYNC, TPDO1 ----
    ev = session.events
    tpdos = [e for e in ev if e.can_id == TPDO1]
    syncs = [e for e in ev if e.kind == "SYNC"]
    lengths = sorted({len(e.data) for e in tpdos})
    check(tpdos and lengths == [6], f"{len(tpdos)} TPDO1 frames, lengths {lengths} (6: remapped)")
    check(abs(len(tpdos) - len(syncs)) <= 1, f"one TPDO1 per SYNC ({len(tpdos)} / {len(syncs)})")
    cycles = []  # (sync event, rpdo event or None, the tpdo after the sync or None, sync before)
    last_rpdo = None
    prev_sync = None
    for k, e in enumerate(ev):
        if e.can_id == RPDO1:
            last_rpdo = e
        elif e.kind == "SYNC":
            tp = None
            for f in ev[k + 1:]:
                if f.kind == "SYNC":
                    break
                if f.can_id == TPDO1:
                    tp = f
                    break
            cycles.append((e, last_rpdo, tp, prev_sync))
            last_rpdo = None
            prev_sync = e
    state = SOD
    walk = []
    mismatches = []
    remote_clear = 0
    for s, r, tp, _ in cycles:
        if r is not None:
            nxt = next_state(state, r.signals["drive_controlword"])
            state = nxt if nxt is not None else state
        if tp is None:
            continue
        sw = tp.signals["drive_statusword"]
        got = state_of(sw)
        if not sw & 0x0200:
            remote_clear += 1
        if not walk or walk[-1][0] != got:
            walk.append((got, sw, tp.time))
        if r is not None and got != state:
            mismatches.append(f"({tp.time:.6f}) controlword 0x{r.signals['drive_controlword']:04X}"
                              f": statusword 0x{sw:04X} ({got}), expected {state}")
        state = got
    print("statusword walk: " + " -> ".join(f"{n} (0x{sw:04X})" for n, sw, _ in walk))
    figures["statusword_walk"] = [f"0x{sw:04X}" for _, sw, _ in walk]
    for m in mismatches[:10]:
        print("  " + m)
    check([n for n, _, _ in walk] == [SOD, RTSO, SO, OE, SO, RTSO],
          "the walk: Switch on disabled -> 0x21 -> 0x23 -> 0x27 (Operation enabled) -> 0x23 -> 0x21")
    check(not mismatches, "at each SYNC the statusword is the state its actuated controlword "
          f"commands ({len(mismatches)} not)")
    check(remote_clear == 0, f"statusword bit 9 (remote) set throughout ({remote_clear} not)")
    torque_before_oe = [r for s, r, tp, _ in cycles if r is not None
                        and r.signals["drive_target_torque"] != 0
                        and (tp is None or state_of(tp.signals["drive_statusword"]) != OE)]
    check(not torque_before_oe, "a nonzero target only while Operation enabled")

    # ---- the speed against torque / J_s ----
    on = [c for c in cycles if c[1] is not None and c[1].signals["drive_target_torque"] != 0]
    if not on:
        check(False, "a cycle with a nonzero target torque")
        return finish(out, figures)
    targets = sorted({c[1].signals["drive_target_torque"] for c in on})
    check(len(targets) == 1, f"one target torque: {targets} per thousand")
    target = targets[0]
    torque_nm = target / 1000.0 * rated / 1000.0
    expected = torque_nm / J_S
    # The cycle of an RPDO is the SYNC before it (whose TPDO it answers): the torque acts
    # DELAY_S after that SYNC, but not before the SYNC that actuates it (CiA 301: a synchronous
    # RPDO acts at the next SYNC), which under software emulation can come more than DELAY_S
    # later (a cycle of this script takes up to 0.2 s there). Each SYNC as the drive saw it:
    # the time of the TPDO1 it answered with (the drive samples the shaft when it handles the
    # SYNC and sends its TPDO then), else the SYNC's own.
    def seen(c):
        return c[2].time if c[2] is not None else c[0].time

    def acts(k):
        cyc = cycles[k - 1] if k > 0 else None
        act = seen(cycles[k])
        at = (seen(cyc) if cyc else act - 0.04) + DELAY_S
        return max(at, act), at < act

    first_on = cycles.index(on[0])
    off = next((k for k in range(first_on, len(cycles)) if cycles[k][1] is not None
                and cycles[k][1].signals["drive_target_torque"] == 0), len(cycles) - 1)
    onset, onset_late = acts(first_on)
    end, end_late = acts(off)
    cycle_sync_on = seen(cycles[first_on - 1]) if first_on > 0 else seen(cycles[first_on])
    cycle_sync_off = seen(cycles[off - 1])
    window = end - onset
    speed = [(tp.time, tp.signals["drive_velocity_actual"] * RPM_TO_RADPS)
             for _, _, tp, _ in cycles if tp is not None]
    mid = [(t, w) for t, w in speed if onset + 0.25 * window <= t <= end - 0.25 * window]
    before = [(t, w) for t, w in speed if t < onset - 0.01]
    later = [(t, w) for t, w in speed if t > end + 0.05]
    f_mid, f_before, f_after = fit(mid), fit(before), fit(later)
    print(f"torque: target {target} per thousand of {rated / 1000:g} N m = {torque_nm:g} N m, "
          f"in force {onset - t_start:.3f} .. {end - t_start:.3f} s after NMT start "
          f"({window:.3f} s); expected slope "
          f"{torque_nm:g} / {J_S} = {expected:.4f} rad/s^2")
    figures.update(target_permille=target, torque_nm=torque_nm, expected_slope=expected,
                   window_s=window, fit_points=len(mid))
    if not check(f_mid is not None and len(mid) >= 4,
                 f"{len(mid)} TPDOs in the middle half of the torque window"):
        return finish(out, figures)
    slope, icpt, rms = f_mid
    err = slope / expected - 1.0
    figures.update(slope=slope, slope_error=err, fit_rms_radps=rms)
    print(f"speed slope (middle half, {len(mid)} TPDOs, {mid[0][0] - t_start:.3f} .. "
          f"{mid[-1][0] - t_start:.3f} s): {slope:.4f} rad/s^2, "
          f"{100 * err:+.2f} % of torque/J_s, residual rms {rms * 1000:.2f} mrad/s")
    check(abs(err) <= SLOPE_TOLERANCE,
          f"slope {slope:.4f} rad/s^2 = torque/J_s {expected:.4f} within 5 % ({100 * err:+.2f} %)")
    for name, pts, fr in (("before", before, f_before), ("after", later, f_after)):
        if fr is None:
            check(False, f"speed {name} the torque: {len(pts)} TPDOs, too few to fit")
            continue
        figures[f"slope_{name}"] = fr[0]
        w0 = sum(w for _, w in pts) / len(pts)
        figures[f"speed_{name}_radps"] = w0
        check(abs(fr[0]) < FLAT_RADPS2,
              f"speed flat {name} the torque: slope {fr[0]:+.4f} rad/s^2 over {len(pts)} TPDOs "
              f"({pts[0][0] - t_start:.3f} .. {pts[-1][0] - t_start:.3f} s), {w0:.3f} rad/s")
    if f_before and f_after:
        w_before = sum(w for _, w in before) / len(before)
        w_after = sum(w for _, w in later) / len(later)
        gain = w_after - w_before
        want = expected * window
        figures.update(speed_gain_radps=gain, expected_gain_radps=want)
        check(abs(gain / want - 1.0) <= SLOPE_TOLERANCE,
              f"speed gained {gain:.3f} rad/s = torque/J_s x window {want:.3f} within 5 % "
              f"({100 * (gain / want - 1):+.2f} %)")
        # Where the fitted line meets the levels: when the torque began and ended acting.
        t_on = (w_before - icpt) / slope
        t_off = (w_after - icpt) / slope
        figures.update(onset_after_cycle_sync_s=t_on - cycle_sync_on,
                       end_after_cycle_sync_s=t_off - cycle_sync_off,
                       onset_error_s=t_on - onset, end_error_s=t_off - end)
        print(f"torque seen acting {t_on - cycle_sync_on:.3f} s after the SYNC of the cycle "
              f"that sent it (expected {onset - cycle_sync_on:.3f}"
              f"{': its actuating SYNC came later than ' + str(DELAY_S) if onset_late else ''}),"
              f" stopping {t_off - cycle_sync_off:.3f} s after that of the cycle that sent 0 "
              f"(expected {end - cycle_sync_off:.3f}{', late SYNC' if end_late else ''})")
        check(abs(t_on - onset) < 0.04 and abs(t_off - end) < 0.04,
              f"the torque acts and stops when (k0 + lambda0) T and the SYNCs say, within one "
              f"period ({1000 * (t_on - onset):+.1f} ms, {1000 * (t_off - end):+.1f} ms)")

    # ---- the emulator's own account ----
    summary_path = os.path.join(out, "emulator.json")
    rc_path = os.path.join(out, "emulator.rc")
    rc = open(rc_path).read().strip() if os.path.exists(rc_path) else "?"
    if os.path.exists(summary_path):
        j = json.load(open(summary_path))
        node = next((n for n in j.get("nodes", []) if n.get("node") == NODE), {})
        print(f"emulator: rc {rc}, {j.get('syncs')} SYNCs, {j.get('rpdos')} RPDOs, "
              f"{j.get('actuations')} actuations, {j.get('commands_late')} late, "
              f"watchdog trips {j.get('watchdog_trips')}, node 1 {node.get('nmt_state')} / "
              f"{node.get('drive_state')} statusword 0x{node.get('statusword', 0):04X}, "
              f"delay {j.get('configured_delay_s')} s")
        check(rc == "0" and not j.get("faulted_at_exit") and node.get("error_code") == 0
              and node.get("rpdo_length_errors") == 0,
              "emulator: clean exit, no fault, no RPDO length error")
        if j.get("configured_delay_s") is not None:
            check(abs(j["configured_delay_s"] - DELAY_S) < 1e-9,
                  f"the emulator's delay is (k0 + lambda0) T = {DELAY_S} s")
    else:
        check(False, f"emulator summary {summary_path} written (rc {rc})")
    return finish(out, figures)


def finish(out, figures):
    with open(os.path.join(out, "figures.json"), "w") as f:
        json.dump(figures, f, indent=2)
    passed = sum(results)
    print(f"{passed} passed, {len(results) - passed} failed")
    return 0 if results and all(results) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
