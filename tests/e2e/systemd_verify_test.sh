#!/usr/bin/env bash
# The units, and the drop-ins applied to them, pass systemd-analyze verify (with the program
# paths pointed at this build, since verify checks that ExecStart exists).
set -eu
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$1
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
command -v systemd-analyze >/dev/null || { echo "FAIL: systemd-analyze not installed"; exit 1; }
for u in "$root"/systemd/*.service "$root"/systemd/*.target; do
  sed "s|/usr/bin/wtsim|$bin/wtsim|g" "$u" > "$work/$(basename "$u")"
done
verify() {
  out=$(cd "$work" && SYSTEMD_LOG_LEVEL=warning systemd-analyze verify --man=no "$@" 2>&1 | grep -v -e 'sys-subsystem-net-devices' -e "Failed to put bus name" -e "Cannot add dependency job" || true)
  if [ -n "$out" ]; then echo "$out"; echo "FAIL: systemd-analyze verify $*"; exit 1; fi
}
verify wtsim.target wtsim-emulator.service wtsim-controller.service
for d in "$root"/systemd/wtsim-controller.service.d/*.example; do
  mkdir -p "$work/wtsim-controller.service.d"
  rm -f "$work/wtsim-controller.service.d/"*
  sed "s|/usr/bin/wtsim|$bin/wtsim|g" "$d" > "$work/wtsim-controller.service.d/$(basename "${d%.example}")"
  verify wtsim-controller.service
done
grep -q '^RestrictAddressFamilies=AF_CAN AF_UNIX AF_NETLINK$' "$work/wtsim-controller.service"
grep -q '^LimitMEMLOCK=infinity$' "$work/wtsim-emulator.service"
! grep -q '^RestrictRealtime=yes' "$work"/*.service
! grep -q '^PrivateNetwork=yes' "$work"/*.service
echo "1 passed, 0 failed"
