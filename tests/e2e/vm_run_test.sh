#!/usr/bin/env bash
# vm-run: vcan0 and lo are up inside (no eth0 without --forward), COMMAND's exit status is
# vm-run's, --out brings $WTSIM_OUT back, a timeout is reported clearly with exit 124, bad usage
# exits 2, --file brings a file in. --forward has its own test (vm_run_forward_test.sh).
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
build=$1
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
echo "a file of the user's" > "$out/mine.txt"
"$root/vcan-setup/vm-run" --build "$build" --out "$out" --file "$out/mine.txt" -- \
  'cat /sys/class/net/vcan0/operstate > $WTSIM_OUT/state; cansend vcan0 123#11 && ls config/scenarios > $WTSIM_OUT/ls
   cat /wtsim/files/mine.txt > $WTSIM_OUT/file
   ip -o addr show dev lo > $WTSIM_OUT/lo; ls /sys/class/net > $WTSIM_OUT/ifaces
   echo "fwd=${WTSIM_VM_FORWARD-}" > $WTSIM_OUT/env; exit 7'
rc=$?
[ $rc -eq 7 ] || fail "exit status $rc, expected 7"
grep -q unknown "$out/state" || grep -q up "$out/state" || fail "vcan0 not up: $(cat "$out/state" 2>/dev/null)"
grep -q table1.yaml "$out/ls" || fail "config/ not at /wtsim/config"
grep -qx "a file of the user's" "$out/file" || fail "--file not at /wtsim/files/mine.txt"
msg=$("$root/vcan-setup/vm-run" --build "$build" --file /nonexistent -- true 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "no such file" <<<"$msg" || fail "--file /nonexistent: exit $rc, $msg"
grep -q "inet 127.0.0.1/8" "$out/lo" || fail "lo has no 127.0.0.1: $(cat "$out/lo" 2>/dev/null)"
! grep -qx eth0 "$out/ifaces" || fail "eth0 without --forward"
grep -qx "fwd=" "$out/env" || fail "WTSIM_VM_FORWARD set without --forward: $(cat "$out/env" 2>/dev/null)"
msg=$("$root/vcan-setup/vm-run" --build "$build" --timeout 3 -- 'sleep 100' 2>&1); rc=$?
[ $rc -eq 124 ] || fail "timeout exit $rc, expected 124"
grep -q "timed out after 3 s" <<<"$msg" || fail "no clear timeout message: $msg"
"$root/vcan-setup/vm-run" >/dev/null 2>&1; [ $? -eq 2 ] || fail "no COMMAND accepted"
"$root/vcan-setup/vm-run" --kernel bogus -- true >/dev/null 2>&1; [ $? -eq 2 ] || fail "--kernel bogus accepted"
echo "1 passed, 0 failed"
