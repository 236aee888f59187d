#!/usr/bin/env bash
# compensation.preview on the real pair on a real vcan0, inside the VM harness: a wind recorded
# here (the Table 1 scenario's Kaimal wind, 70 s: the run's 60 s and the look-ahead past it) is
# replayed by a real-time campaign at M = 10 with and without preview
# (tests/e2e/preview_in_vm.sh), and the same two runs offline; check_preview.py holds them
# against each other.
#   tests/e2e/run_preview_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $(basename "$0") BUILD_DIR [--kernel stock|rt] [--out DIR]" >&2; exit 2; }
root=$(cd "$(dirname "$0")/../.." && pwd)
wind_dir=$(mktemp -d /tmp/wtsim-preview-wind.XXXXXX)
trap 'rm -rf "$wind_dir"' EXIT
"$1/src/wtsim" simulate "$root/config/scenarios/table1.yaml" --set duration_s=70 --out "$wind_dir/src" >/dev/null
awk -F, 'NR == 1 { print "time_s,speed_mps"; next } { print $1 "," $2 }' "$wind_dir/src/telemetry.csv" > "$wind_dir/wind.csv"
export VM_SCENE_TIMEOUT=${VM_SCENE_TIMEOUT:-900}
. "$(dirname "$0")/vm_scene.sh"
VM_SCENE_FILES="$wind_dir/wind.csv" vm_scene preview_in_vm.sh "$@"
# The same runs offline, on the same wind file.
for p in none wind; do
  "$build/src/wtsim" simulate "$root/config/scenarios/table1.yaml" --set duration_s=60 \
    --set metrics.settle_s=10 --set compensation.multiple=10 --set wind.type=csv \
    --set wind.file="$wind_dir/wind.csv" --set compensation.preview=$p --json > "$out/offline_$p.json"
done
/usr/bin/python3 "$root/tests/e2e/check_preview.py" "$out"
