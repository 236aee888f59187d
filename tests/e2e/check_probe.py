#!/usr/bin/env python3
"""Commissioning from the drive itself, checked on the host.

  check_probe.py OUT

OUT is what tests/e2e/probe_in_vm.sh left: probed.yaml and probed-generator.yaml (wtsim drive
probe of nodes 1 and 2 of wtsim-emulator), probeN.rc/.err, candump.log (the whole session, the
probe phase ended by a frame on 0x7FF), controller.json/.rc (wtsim-controller run on the probed
files), emulator.json/.rc. Checked against CiA 301 and the emulated drives' own files
(config/drives/wtsim-emulated*.yaml: 100 N m, 0.001 min^-1, 4000 per thousand, heartbeat 100 ms),
not against what the probe printed:
  - both probes exit 0 and write a drive file with those values, the default PDO mapping and the
    one SDO write 0x1016:01 = 0x0010012C (the master, node 16, 300 ms); spin-up CSV (0x6502 =
    0x304: CST, CSV, PV);
  - in the probe phase, every frame to a node is an SDO upload request (0x40), an upload segment
    request (0x60/0x70) or an abort (0x80): no download, no NMT command at all;
  - node 9 (nobody) gives one line naming the node, exit status non-zero;
  - wtsim-controller on the probed files started, ran its cycles and stopped cleanly (exit 0,
    stopped_clean, both drives left Ready to switch on), and the emulator exited 0.
Prints one line per check and "N passed, M failed"; exits 1 when a check fails.
"""
import json
import os
import re
import sys

import yaml

results = []


def check(cond, what):
    print(("ok    " if cond else "FAIL  ") + what)
    results.append(bool(cond))
    return cond


def read(path):
    try:
        with open(path, encoding="utf-8") as f:
            return f.read()
    except OSError:
        return None


def rc(out, name):
    t = read(os.path.join(out, name + ".rc"))
    return int(t.strip()) if t and t.strip().lstrip("-").isdigit() else None


def frames(out):
    """candump -L lines: (time, id, data bytes)."""
    text = read(os.path.join(out, "candump.log")) or ""
    for line in text.splitlines():
        m = re.match(r"\((\d+\.\d+)\)\s+\S+\s+([0-9A-Fa-f]+)#([0-9A-Fa-f]*)", line)
        if m:
            yield float(m.group(1)), int(m.group(2), 16), bytes.fromhex(m.group(3))


def check_file(out, name, node, label):
    text = read(os.path.join(out, name))
    if not check(text is not None, f"{label}: {name} written"):
        return
    doc = yaml.safe_load(text)
    check(doc.get("node_id") == node, f"{label}: node_id {doc.get('node_id')} == {node}")
    check(doc.get("rated_torque_nm") == 100 and doc.get("verify_rated_torque") is True,
          f"{label}: rated_torque_nm {doc.get('rated_torque_nm')} (0x6076 = 100000 mN m), verified")
    check(doc.get("velocity_unit_rpm") == 0.001 and doc.get("verify_velocity_unit") is True,
          f"{label}: velocity_unit_rpm {doc.get('velocity_unit_rpm')} (0x60A9 = 0xFDB44700), "
          "verified")
    check(doc.get("max_torque_permille") == 4000,
          f"{label}: max_torque_permille {doc.get('max_torque_permille')} (0x6072 = 4000)")
    check(doc.get("heartbeat_ms") == 100 and doc.get("consumer_heartbeat_ms") == 300,
          f"{label}: heartbeat {doc.get('heartbeat_ms')} / {doc.get('consumer_heartbeat_ms')} ms")
    check(doc.get("pdo_mapping") == "default",
          f"{label}: pdo_mapping {doc.get('pdo_mapping')!r} (the drive's own is the master's)")
    writes = doc.get("sdo_writes") or []
    check(len(writes) == 1 and writes[0].get("index") == 0x1016 and
          writes[0].get("subindex") == 1 and writes[0].get("value") == 0x0010012C,
          f"{label}: sdo_writes {writes} is 0x1016:01 = 0x0010012C alone")
    check("spin-up: CSV (mode 9)" in text, f"{label}: spin-up CSV (0x6502 = 0x304)")
    check(doc.get("identity") == {"vendor_id": 0, "product_code": 0},
          f"{label}: identity {doc.get('identity')} (0x1018:01/02 = 0)")


def main():
    out = sys.argv[1]
    for n, name in ((1, "probed.yaml"), (2, "probed-generator.yaml")):
        check(rc(out, f"probe{n}") == 0, f"probe of node {n}: exit status {rc(out, f'probe{n}')}")
        check_file(out, name, n, f"node {n}")

    err9 = (read(os.path.join(out, "probe9.err")) or "").strip().splitlines()
    check(rc(out, "probe9") not in (None, 0), f"probe of node 9 (nobody): exit status "
          f"{rc(out, 'probe9')}, non-zero")
    check(len(err9) == 1 and "node 9 does not answer" in err9[0],
          f"probe of node 9: one line naming the node: {err9}")
    check(not os.path.exists(os.path.join(out, "probe9.yaml")), "probe of node 9: no file")

    # The probe phase: from the start of the log to the 0x7FF marker.
    phase, marker = [], False
    for t, cid, data in frames(out):
        if cid == 0x7FF:
            marker = True
            break
        phase.append((t, cid, data))
    check(marker, "the end of the probe phase (0x7FF) is in the bus log")
    requests = [(cid, d) for _, cid, d in phase if 0x601 <= cid <= 0x67F]
    answers = [(cid, d) for _, cid, d in phase if 0x581 <= cid <= 0x5FF]
    check(len(requests) > 60, f"the probes sent {len(requests)} SDO requests")
    check(len(answers) >= len(requests) - 2,
          f"the drives answered {len(answers)} of them (node 9's timed out)")
    bad = [(hex(cid), d.hex()) for cid, d in requests
           if len(d) != 8 or not (d[0] == 0x40 or d[0] in (0x60, 0x70) or d[0] == 0x80)]
    check(not bad, f"every SDO request is an upload, an upload segment or an abort: {bad[:5]}")
    nmt = [d.hex() for _, cid, d in phase if cid == 0x000]
    check(not nmt, f"no NMT command in the probe phase: {nmt}")
    others = sorted({hex(cid) for _, cid, _ in phase
                     if not (0x601 <= cid <= 0x67F or 0x581 <= cid <= 0x5FF or
                             0x701 <= cid <= 0x77F)})
    check(not others, f"nothing else but heartbeats in the probe phase: {others}")
    segmented = [d for cid, d in requests if d[0] in (0x60, 0x70)]
    check(len(segmented) >= 2, f"0x1008 read by segmented upload ({len(segmented)} segments)")

    ctl_text = read(os.path.join(out, "controller.json"))
    check(rc(out, "controller") == 0, f"wtsim-controller on the probed files: exit status "
          f"{rc(out, 'controller')}")
    if check(ctl_text is not None, "controller.json written"):
        ctl = json.loads(ctl_text)
        check(ctl.get("startup_error") in (None, ""), f"start-up: {ctl.get('startup_error')}")
        check(ctl["cycles"] >= 100 and ctl["cycles"] == ctl["cycles_requested"],
              f"it ran {ctl['cycles']} of {ctl['cycles_requested']} cycles")
        check(ctl["stopped_clean"] and
              all(x["drive_state"] == "ready to switch on" for x in ctl["nodes"]),
              f"clean stop, drives {[x['drive_state'] for x in ctl['nodes']]}")
        check(ctl.get("fault") is None, f"no trip: {ctl.get('fault')}")
    check(rc(out, "emulator") == 0, f"wtsim-emulator: exit status {rc(out, 'emulator')}")

    passed = sum(results)
    print(f"{passed} passed, {len(results) - passed} failed")
    return 0 if passed == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
