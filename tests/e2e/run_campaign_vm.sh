#!/usr/bin/env bash
# A real-time campaign on the real pair on a real vcan0, inside the VM harness
# (vcan-setup/vm-run): tests/e2e/campaign_in_vm.sh runs it, check_campaign.py checks what it left.
#   tests/e2e/run_campaign_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]
set -euo pipefail
. "$(dirname "$0")/vm_scene.sh"
export VM_SCENE_TIMEOUT=${VM_SCENE_TIMEOUT:-1200}  # about 400 s here; a loaded CI machine is slower
vm_scene campaign_in_vm.sh "$@"
# The figures on the host (the VM has no matplotlib): the real-time runs beside their prediction.
/usr/bin/python3 "$root/tools/plot_campaign.py" "$out/c"
/usr/bin/python3 "$root/tests/e2e/check_campaign.py" "$out"
