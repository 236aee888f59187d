#!/usr/bin/env bash
# vcan-setup/setup either brings vcan0 up (kernel with CAN) or says there is no CAN and points
# at vm-run (exit 3); never an obscure failure.
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
msg=$("$root/vcan-setup/setup" wtsimtest0 2>&1); rc=$?
echo "$msg"
if [ $rc -eq 0 ]; then
  grep -q "wtsimtest0 is up" <<<"$msg" || { echo "FAIL: exit 0 without saying the interface is up"; exit 1; }
  "$root/vcan-setup/setup" wtsimtest0 >/dev/null || { echo "FAIL: not idempotent"; exit 1; }
  "$root/vcan-setup/teardown" wtsimtest0 || exit 1
  "$root/vcan-setup/teardown" wtsimtest0 | grep -q "nothing to do" || { echo "FAIL: teardown not idempotent"; exit 1; }
elif [ $rc -eq 3 ]; then
  grep -q "no SocketCAN here" <<<"$msg" && grep -q "vcan-setup/vm-run" <<<"$msg" \
    || { echo "FAIL: exit 3 without the explanation"; exit 1; }
else
  echo "FAIL: exit status $rc"; exit 1
fi
"$root/vcan-setup/setup" --txqueuelen x >/dev/null 2>&1 && { echo "FAIL: accepted --txqueuelen x"; exit 1; }
echo "1 passed, 0 failed"
