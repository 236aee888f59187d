#!/usr/bin/env bash
# The identification on the real pair on a real vcan0, inside the VM harness (vcan-setup/vm-run):
# tests/e2e/identify_in_vm.sh runs it, check_identify.py holds wtsim-controller --identify's
# estimate, and wtsim identify's on the controller's telemetry, against the emulated plant.
#   tests/e2e/run_identify_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]
set -euo pipefail
. "$(dirname "$0")/vm_scene.sh"
vm_scene identify_in_vm.sh "$@"
# wtsim identify on the controller's telemetry, on the host (exit 1: refused, kept for the check).
set +e
"$build/src/wtsim" identify "$out/identify/telemetry.csv" --json > "$out/identify/offline.json"
echo $? > "$out/identify/offline.rc"
set -e
/usr/bin/python3 "$root/tests/e2e/check_identify.py" "$out"
