# Runs inside vcan-setup/vm-run (busybox sh, vcan0 up, wtsim on PATH, outputs to $WTSIM_OUT).
# A real-time campaign of three runs with --emulator: stopped (SIGTERM) 8 s into its second run,
# then started again to resume. The campaign file is written here (the VM has config/ only):
# software emulation answers slowly, so each cycle waits up to 30 ms for its feedback. Then the
# shipped config/campaigns/bench-acceptance.yaml as a real drive's bench runs it.
set -u
o=$WTSIM_OUT
slow="--set realtime.feedback_timeout_s=0.03"
camp=/tmp/realtime-campaign.yaml
cat > $camp <<YAML
name: realtime-vm
description: three short runs on the real-time pair
base: $(pwd)/config/scenarios/table1.yaml
groups:
  - name: suppressor
    set:
      duration_s: 20
      metrics.settle_s: 5
      realtime.feedback_timeout_s: 0.03
    matrix:
      compensation.multiple: [2.5, 10]
    expect: {outcome: completed, prediction_error_radps: 0.5}
runs:
  - name: frozen-sensor
    description: the speed sensor freezes at 8 s; the controller trips on it
    set:
      duration_s: 20
      metrics.settle_s: 5
      realtime.feedback_timeout_s: 0.03
      emulator.faults.freeze_speed_at_s: 8
    expect: {outcome: tripped, fault: sensor_frozen, fault_at_s: [8, 12]}
YAML
echo "== the campaign, stopped in its second run"
wtsim campaign $camp --realtime --interface vcan0 --emulator --settle-s 1 --no-plots \
  --out $o/c > $o/first.log 2>&1 &
pid=$!
n=0
while [ -z "$(ls $o/c/runs/*/result.json 2>/dev/null)" ] && [ $n -lt 120 ]; do
  sleep 1; n=$((n + 1))
done
for f in $o/c/runs/*/result.json; do cp "$f" $o/first_result.json; done
sleep 8
kill -TERM $pid
wait $pid
echo $? > $o/first.rc
ls $o/c/runs/*/result.json > $o/after_stop.txt 2>/dev/null
echo "== started again: resumes"
wtsim campaign $camp --realtime --interface vcan0 --emulator --settle-s 1 --no-plots \
  --out $o/c > $o/second.log 2>&1
echo $? > $o/second.rc
echo "== config/campaigns/bench-acceptance.yaml from rest, one run after another"
# Against ONE wtsim-emulator up for the whole campaign, as a real drive is (no --emulator): each
# run starts where the last one left the shaft.
wtsim-emulator --config config/scenarios/table1.yaml $slow --interface vcan0 \
  --summary-json $o/acc-emulator.json > $o/acc-emulator.log 2>&1 &
epid=$!
sleep 1
wtsim campaign config/campaigns/bench-acceptance.yaml --realtime --interface vcan0 $slow \
  --settle-s 1 --no-plots --out $o/acc > $o/acc.log 2>&1
echo $? > $o/acc.rc
kill -TERM $epid
wait $epid
echo $? > $o/acc-emulator.rc
