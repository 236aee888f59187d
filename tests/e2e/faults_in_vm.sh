# Runs inside vcan-setup/vm-run (busybox sh, vcan0 up, wtsim on PATH, outputs to $WTSIM_OUT):
# config/campaigns/faults.yaml on the real pair (tests/e2e/run_faults_vm.sh). Software emulation
# answers slowly: each cycle waits up to 30 ms for its feedback.
wtsim campaign config/campaigns/faults.yaml --realtime --interface vcan0 --emulator \
  --settle-s 1 --no-plots --set realtime.feedback_timeout_s=0.03 --out $WTSIM_OUT/realtime \
  > $WTSIM_OUT/realtime.log 2>&1
echo $? > $WTSIM_OUT/realtime.rc
