#!/usr/bin/env bash
# NREL's 5-MW in region 3 with a DISCON controller on the real pair on a real vcan0, inside the VM
# harness: tests/e2e/turbine_in_vm.sh runs it, check_turbine.py checks what it left.
#   tests/e2e/run_turbine_vm.sh BUILD_DIR DISCON_LIBRARY [--kernel stock|rt] [--out DIR]
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $(basename "$0") BUILD_DIR DISCON_LIBRARY [--kernel stock|rt] [--out DIR]" >&2; exit 2; }
build_dir=$1 library=$2
shift 2
. "$(dirname "$0")/vm_scene.sh"
VM_SCENE_FILES=$library vm_scene turbine_in_vm.sh "$build_dir" "$@"
/usr/bin/python3 "$root/tests/e2e/check_turbine.py" "$out"
