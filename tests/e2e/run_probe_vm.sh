#!/usr/bin/env bash
# Commissioning a drive from the drive itself, in the VM harness (vcan-setup/vm-run): `wtsim
# drive probe` asks wtsim-emulator's two drives over SDO, wtsim-controller runs Table 1 on the
# probed files (tests/e2e/probe_in_vm.sh); then check_probe.py on the host holds the probed files,
# the bus log and the controller's summary to what they must be.
#   tests/e2e/run_probe_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]
# --out keeps what the VM left (probed.yaml, candump.log, controller.json, ...) in DIR.
set -euo pipefail
. "$(dirname "$0")/vm_scene.sh"
vm_scene probe_in_vm.sh "$@"
/usr/bin/python3 "$root/tests/e2e/check_probe.py" "$out/probe"
