#!/usr/bin/env bash
# The emulated drive driven by a third-party CANopen master (tests/e2e/third_party_master.sh:
# plain NMT, SDO, SYNC and RPDO frames with cansend) inside the VM harness (vcan-setup/vm-run),
# then checked on the host with check_third_party.py against the EDS and the DBC.
#   tests/e2e/run_third_party_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]
# --out keeps what the VM left (candump.log, sdo.txt, emulator.json) in DIR instead of a
# temporary directory.
set -euo pipefail
. "$(dirname "$0")/vm_scene.sh"
vm_scene third_party_master.sh "$@"
/usr/bin/python3 "$root/tests/e2e/check_third_party.py" "$out/third_party" \
  "$root/config/can/wtsim-drive.eds" "$root/config/can/wtsim.dbc"
