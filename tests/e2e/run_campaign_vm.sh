#!/usr/bin/env bash
# A real-time campaign on the real pair on a real vcan0, inside the VM harness
# (vcan-setup/vm-run): tests/e2e/campaign_in_vm.sh runs it, check_campaign.py checks what it left.
#   tests/e2e/run_campaign_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=$1
shift
kernel=stock keep=""
while [ $# -gt 0 ]; do
  case "$1" in
    --kernel) kernel=$2; shift 2 ;;
    --out) keep=$2; shift 2 ;;
    *) echo "usage: run_campaign_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]" >&2; exit 2 ;;
  esac
done
if [ -n "$keep" ]; then
  out=$keep
  mkdir -p "$out"
else
  out=$(mktemp -d /tmp/wtsim-rt-campaign.XXXXXX)
  trap 'rm -rf "$out"' EXIT
fi
"$root/vcan-setup/vm-run" --kernel "$kernel" --build "$build/src" --timeout 900 --out "$out" -- \
  "uname -v > \$WTSIM_OUT/uname; $(cat "$root/tests/e2e/campaign_in_vm.sh")"
echo "kernel: $(cat "$out/uname")"
# The figures on the host (the VM has no matplotlib): the real-time runs beside their prediction.
/usr/bin/python3 "$root/tools/plot_campaign.py" "$out/c"
/usr/bin/python3 "$root/tests/e2e/check_campaign.py" "$out"
