#!/usr/bin/env bash
# faults.yaml on the real pair in the VM (tests/e2e/faults_in_vm.sh: wtsim campaign --realtime
# --emulator, 18 runs, about 16 minutes under software emulation) beside the same campaign
# offline, compared by compare_faults.py. A measurement for a quiet machine, not part of the suite
# (it is 16 minutes, and a host busy enough to stall the VM for a few hundred ms trips a drive's
# RPDO watchdog).
#   tests/e2e/run_faults_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]
set -euo pipefail
. "$(dirname "$0")/vm_scene.sh"
VM_SCENE_TIMEOUT=2400 vm_scene faults_in_vm.sh "$@"
echo "real-time campaign exit $(cat "$out/realtime.rc")"
"$build/src/wtsim" campaign "$root/config/campaigns/faults.yaml" --no-plots --out "$out/offline" \
  > "$out/offline.log" 2>&1 || true
/usr/bin/python3 "$root/tests/e2e/compare_faults.py" "$out/offline" "$out/realtime"
