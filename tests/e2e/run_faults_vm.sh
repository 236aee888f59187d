#!/usr/bin/env bash
# faults.yaml on the real pair in the VM (wtsim campaign --realtime --emulator, 18 runs, about
# 16 minutes under software emulation) beside the same campaign offline, compared by
# compare_faults.py. A measurement for a quiet machine, not part of the suite (it is 16 minutes,
# and a host busy enough to stall the VM for a few hundred ms trips a drive's RPDO watchdog).
#   tests/e2e/run_faults_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
[ $# -ge 1 ] || { echo "usage: $(basename "$0") BUILD_DIR [--kernel stock|rt] [--out DIR]" >&2; exit 2; }
build=$1
shift
out=""
kernel=stock
while [ $# -gt 0 ]; do
  case "$1" in
    --kernel) kernel=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "usage: $(basename "$0") BUILD_DIR [--kernel stock|rt] [--out DIR]" >&2; exit 2 ;;
  esac
done
[ -n "$out" ] || out=$(mktemp -d /tmp/wtsim-faults-vm.XXXXXX)
mkdir -p "$out"
"$build/src/wtsim" campaign "$root/config/campaigns/faults.yaml" --no-plots --out "$out/offline" \
  > "$out/offline.log" 2>&1 || true
# Software emulation answers slowly: each cycle waits up to 30 ms for its feedback.
"$root/vcan-setup/vm-run" --kernel "$kernel" --build "$build/src" --timeout 2400 --out "$out" -- \
  'wtsim campaign config/campaigns/faults.yaml --realtime --interface vcan0 --emulator \
     --settle-s 1 --no-plots --set realtime.feedback_timeout_s=0.03 --out $WTSIM_OUT/realtime \
     > $WTSIM_OUT/realtime.log 2>&1; echo $? > $WTSIM_OUT/realtime.rc'
echo "real-time campaign exit $(cat "$out/realtime.rc")"
exec /usr/bin/python3 "$root/tests/e2e/compare_faults.py" "$out/offline" "$out/realtime"
