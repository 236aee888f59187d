# Runs inside vcan-setup/vm-run --forward HOSTPORT:8080 (busybox sh, vcan0 up, wtsim on PATH,
# outputs to $WTSIM_OUT). The real pair with the operator page on 0.0.0.0:8080, reached from the
# host through the forwarded port (tests/e2e/run_live_page_vm.py drives the browsers there). The
# speed sensor freezes at $freeze s (run_live_page_vm.py's FREEZE_S, set before this script): the
# controller trips, ramps to zero, stops cleanly, and keeps
# serving the final state for 40 s (--http-linger-s). The controller's memory (VmRSS) is sampled
# every second.
set -u
o=$WTSIM_OUT
cfg=config/scenarios/table1.yaml
slow="--set realtime.feedback_timeout_s=0.03"
# The browsers run on the host beside the VM's software emulation and take CPU from it: the VM
# stalls at times for a few hundred ms. This scene is about the page, not the bench's timing, so
# the drives' RPDO watchdog and heartbeat consumer time, the master's consumer time of theirs and
# the overrun limit are widened; the latency figures are reported as measured. And the loop runs
# at M = 2.5, the paper's other multiple: at M = 10 the compensation is 9 J_s times the measured
# acceleration, and the speed's jump after a stall of the starved VM once held the torque at its
# rate limit for 25 cycles (torque_saturated at 74.6 s, under a CPU hog per host core).
for d in wtsim-emulated wtsim-emulated-generator; do
  sed 's/^consumer_heartbeat_ms:.*/consumer_heartbeat_ms: 3000/' config/drives/$d.yaml > /tmp/$d.yaml
done
wide="--set compensation.multiple=2.5 --set emulator.watchdog_cycles=75 --set can.drive_consumer_ms=3000
 --set realtime.max_consecutive_overruns=75 --set can.drive_file=/tmp/wtsim-emulated.yaml
 --set can.generator_file=/tmp/wtsim-emulated-generator.yaml"
wtsim-emulator --config $cfg $slow $wide --set emulator.faults.freeze_speed_at_s=$freeze --interface vcan0 \
  --summary-json $o/emulator.json > $o/emulator.log 2>&1 &
emu=$!
sleep 0.5
wtsim-controller --config $cfg $slow $wide --interface vcan0 --duration-s $((freeze + 20)) \
  --http 0.0.0.0:8080 --http-linger-s 40 \
  --telemetry $o/telemetry.csv --summary-json $o/controller.json > $o/controller.log 2>&1 &
ctl=$!
while kill -0 $ctl 2>/dev/null; do
  echo "$(cut -d' ' -f1 /proc/uptime) $(awk '/^VmRSS/ {print $2}' /proc/$ctl/status 2>/dev/null)"
  sleep 1
done > $o/rss.txt
wait $ctl
echo $? > $o/controller.rc
kill -TERM $emu; wait $emu; echo $? > $o/emulator.rc
