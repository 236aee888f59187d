# Runs inside vcan-setup/vm-run (busybox sh, vcan0 up, wtsim on PATH, outputs to $WTSIM_OUT).
# Commissioning from the drive itself: wtsim-emulator's drives (nodes 1 and 2) are asked over SDO
# by `wtsim drive probe`, and wtsim-controller then runs Table 1 with the two probed files as its
# drive files, for a few seconds, to its clean stop. candump records the whole session, for
# tests/e2e/check_probe.py on the host.
#   1. the emulator (config/scenarios/table1.yaml, its own drive files), until its boot-up
#   2. wtsim drive probe --node 1 --out probed.yaml; --node 2 --out probed-generator.yaml
#   3. wtsim drive probe --node 9 (nobody): a one-line error, exit non-zero
#   4. wtsim-controller with can.drive_file / can.generator_file = the probed files, 5 s
set -u
cfg=config/scenarios/table1.yaml
o=$WTSIM_OUT/probe
mkdir -p $o

candump -L vcan0 > $o/candump.log &
dump=$!
sleep 0.3
candump -L -n 1 -T 20000 vcan0,701:7FF > $o/power_on.txt &
wait_up=$!
sleep 0.2
wtsim-emulator --config $cfg --interface vcan0 --summary-json $o/emulator.json \
  > $o/emulator.out 2>&1 &
emu=$!
wait $wait_up
sleep 0.5

echo "== wtsim drive probe, nodes 1 and 2"
t0=$(date +%s)
wtsim drive probe --interface vcan0 --node 1 --out $o/probed.yaml > $o/probe1.out 2> $o/probe1.err
echo $? > $o/probe1.rc
wtsim drive probe --interface vcan0 --node 2 --out $o/probed-generator.yaml \
  > $o/probe2.out 2> $o/probe2.err
echo $? > $o/probe2.rc
echo $(( $(date +%s) - t0 )) > $o/probe_s
echo "== wtsim drive probe, node 9 (not on the bus)"
wtsim drive probe --interface vcan0 --node 9 --timeout-ms 300 > $o/probe9.out 2> $o/probe9.err
echo $? > $o/probe9.rc
cat $o/probe1.err $o/probe9.err
# The bus so far is the probes' alone (and the emulator's heartbeats): marked for the checker.
cansend vcan0 7FF#50524F4245  # "PROBE": end of the probe phase (no CANopen node uses 0x7FF)
sleep 0.2

echo "== wtsim-controller with the probed drive files"
wtsim-controller --config $cfg --set can.drive_file=$o/probed.yaml \
  --set can.generator_file=$o/probed-generator.yaml --set realtime.feedback_timeout_s=0.03 \
  --interface vcan0 --duration-s 5 --summary-json $o/controller.json > $o/controller.out 2>&1
echo $? > $o/controller.rc
kill -TERM $emu; wait $emu; echo $? > $o/emulator.rc
sleep 0.3
kill $dump
