#!/usr/bin/env bash
# End-to-end test of the real pair on a real vcan0: inside the VM harness (vcan-setup/vm-run),
# or directly on the host with --host when its kernel has vcan. Checks with check_pair.py.
#   tests/e2e/run_pair_vm.sh BUILD_DIR [--host | --kernel stock|rt]
# --kernel rt boots Debian's PREEMPT_RT kernel and checks first that uname -v says PREEMPT_RT.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=$1
shift
mode=vm kernel=stock
while [ $# -gt 0 ]; do
  case "$1" in
    --host) mode=--host; shift ;;
    --kernel) kernel=$2; shift 2 ;;
    *) echo "usage: run_pair_vm.sh BUILD_DIR [--host | --kernel stock|rt]" >&2; exit 2 ;;
  esac
done
out=$(mktemp -d /tmp/wtsim-e2e.XXXXXX)
trap 'rm -rf "$out"' EXIT
if [ "$mode" = "--host" ]; then
  if ! "$root/vcan-setup/setup" vcan0 >/dev/null 2>&1; then
    echo "SKIP: this host's kernel has no vcan (run the VM variant instead)"
    exit 77
  fi
  (cd "$root" && PATH="$build/src:$PATH" WTSIM_OUT="$out" sh "$root/tests/e2e/pair_in_vm.sh")
else
  "$root/vcan-setup/vm-run" --kernel "$kernel" --build "$build/src" --timeout 900 --out "$out" -- \
    "uname -v > \$WTSIM_OUT/uname; $(cat "$root/tests/e2e/pair_in_vm.sh")"
  echo "kernel: $(cat "$out/uname")"
  if [ "$kernel" = rt ] && ! grep -q PREEMPT_RT "$out/uname"; then
    echo "FAIL: --kernel rt booted a kernel whose uname -v lacks PREEMPT_RT"
    exit 1
  fi
fi
"$build/src/wtsim" simulate "$root/config/scenarios/table1.yaml" \
  --out "$out/offline" >/dev/null
/usr/bin/python3 "$root/tests/e2e/check_pair.py" "$out" "$out/offline/telemetry.csv" \
  "$root/config/can/wtsim.dbc" "$root/config/can/wtsim-drive.eds"
