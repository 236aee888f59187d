#!/usr/bin/env bash
# The emulated drive driven by a third-party CANopen master (tests/e2e/third_party_master.sh:
# plain NMT, SDO, SYNC and RPDO frames with cansend) inside the VM harness (vcan-setup/vm-run),
# then checked on the host with check_third_party.py against the EDS and the DBC.
#   tests/e2e/run_third_party_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]
# --out keeps what the VM left (candump.log, sdo.txt, emulator.json) in DIR instead of a
# temporary directory.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=$1
shift
kernel=stock keep=""
while [ $# -gt 0 ]; do
  case "$1" in
    --kernel) kernel=$2; shift 2 ;;
    --out) keep=$2; shift 2 ;;
    *) echo "usage: run_third_party_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]" >&2; exit 2 ;;
  esac
done
if [ -n "$keep" ]; then
  out=$keep
  mkdir -p "$out"
else
  out=$(mktemp -d /tmp/wtsim-third-party.XXXXXX)
  trap 'rm -rf "$out"' EXIT
fi
"$root/vcan-setup/vm-run" --kernel "$kernel" --build "$build/src" --timeout 600 --out "$out" -- \
  "uname -v > \$WTSIM_OUT/uname; $(cat "$root/tests/e2e/third_party_master.sh")"
echo "kernel: $(cat "$out/uname")"
if [ "$kernel" = rt ] && ! grep -q PREEMPT_RT "$out/uname"; then
  echo "FAIL: --kernel rt booted a kernel whose uname -v lacks PREEMPT_RT"
  exit 1
fi
/usr/bin/python3 "$root/tests/e2e/check_third_party.py" "$out/third_party" \
  "$root/config/can/wtsim-drive.eds" "$root/config/can/wtsim.dbc"
