#!/usr/bin/env bash
# The identification on the real pair on a real vcan0, inside the VM harness (vcan-setup/vm-run):
# tests/e2e/identify_in_vm.sh runs it, check_identify.py holds wtsim-controller --identify's
# estimate, and wtsim identify's on the controller's telemetry, against the emulated plant.
#   tests/e2e/run_identify_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=$1
shift
kernel=stock keep=""
while [ $# -gt 0 ]; do
  case "$1" in
    --kernel) kernel=$2; shift 2 ;;
    --out) keep=$2; shift 2 ;;
    *) echo "usage: run_identify_vm.sh BUILD_DIR [--kernel stock|rt] [--out DIR]" >&2; exit 2 ;;
  esac
done
if [ -n "$keep" ]; then
  out=$keep
  mkdir -p "$out"
else
  out=$(mktemp -d /tmp/wtsim-identify.XXXXXX)
  trap 'rm -rf "$out"' EXIT
fi
"$root/vcan-setup/vm-run" --kernel "$kernel" --build "$build/src" --timeout 600 --out "$out" -- \
  "uname -v > \$WTSIM_OUT/uname; $(cat "$root/tests/e2e/identify_in_vm.sh")"
echo "kernel: $(cat "$out/uname")"
# wtsim identify on the controller's telemetry, on the host (exit 1: refused, kept for the check).
set +e
"$build/src/wtsim" identify "$out/identify/telemetry.csv" --json > "$out/identify/offline.json"
echo $? > "$out/identify/offline.rc"
set -e
/usr/bin/python3 "$root/tests/e2e/check_identify.py" "$out"
