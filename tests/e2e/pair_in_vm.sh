# Runs inside vcan-setup/vm-run (busybox sh, vcan0 up, wtsim on PATH, outputs to $WTSIM_OUT).
# Four scenes of the real pair on a real vcan0; the host-side checker reads what they leave.
set -u
cfg=config/scenarios/table1.yaml
# Software emulation answers slowly: let a cycle wait up to 30 ms of its 40 for its feedback.
slow="--set realtime.feedback_timeout_s=0.03"
# The scenes that act mid-run at a fixed time (kill, SIGTERM, link down): the shaft powers up at
# the start speed, so that the spin-up is its hold alone and the run has begun by then. Scene 1
# starts from rest.
at_speed="--set bench.start=at_speed"
o=$WTSIM_OUT
mkdir -p $o/normal $o/kill_emulator $o/kill_controller $o/link
# The scenes that act mid-run wait for the run's cycles, not for a time: on a loaded machine the
# start-up takes longer. wait_rows FILE N: until the telemetry FILE has N rows after its header
# (its writer flushes within a few cycles), at most 60 s.
wait_rows() {
  i=0
  while [ "$(cat "$1" 2>/dev/null | wc -l)" -le "$2" ] && [ $i -lt 600 ]; do
    sleep 0.1; i=$((i + 1))
  done
}

echo "== scene 1: normal run, 601 cycles, candump and cyclictest alongside"
wtsim-emulator --config $cfg --interface vcan0 --summary-json $o/normal/emulator.json &
emu=$!
candump -L vcan0 > $o/normal/candump.log &
dump=$!
cyclictest -m -p 80 -i 40000 -l 601 -q -h 20000 > $o/normal/cyclictest.txt 2>&1 &
ct=$!
sleep 0.5
wtsim-controller --config $cfg $slow --interface vcan0 --duration-s 24 \
  --summary-json $o/normal/controller.json --telemetry $o/normal/telemetry.csv \
  --bus-log $o/normal/bus.log
echo $? > $o/normal/controller.rc
wait $ct
kill -TERM $emu; wait $emu; echo $? > $o/normal/emulator.rc
kill $dump; wait $dump 2>/dev/null

echo "== scene 1b: the controller's bus log replays with canplayer"
canplayer -I $o/normal/bus.log -l 1 vcan0=vcan0 > /dev/null 2>&1 &
sleep 0.3
candump -L -n 50 -T 3000 vcan0 > $o/normal/replay.log 2>&1
echo $? > $o/normal/replay.rc
kill %1 2>/dev/null; wait 2>/dev/null

echo "== scene 1c: without real-time rights (user nobody): refused, or --best-effort"
nobody="/usr/bin/setpriv --reuid=65534 --regid=65534 --clear-groups --inh-caps=-all --bounding-set=-all"
$nobody wtsim-controller --config $cfg --interface vcan0 --duration-s 1 \
  > $o/normal/norights.out 2>&1
echo $? > $o/normal/norights.rc
wtsim-emulator --config $cfg --interface vcan0 &
emu=$!
sleep 0.5
$nobody wtsim-controller --config $cfg $slow --interface vcan0 --duration-s 1 --best-effort \
  --summary-json /tmp/be.json > /dev/null 2>&1
echo $? > $o/normal/besteffort.rc
kill -TERM $emu; wait $emu
cp /tmp/be.json $o/normal/besteffort.json 2>/dev/null

echo "== scene 2: the emulator is killed mid-run"
wtsim-emulator --config $cfg $at_speed --interface vcan0 &
emu=$!
candump -L vcan0 > $o/kill_emulator/candump.log &
dump=$!
sleep 0.5
wtsim-controller --config $cfg $slow $at_speed --interface vcan0 --duration-s 30 \
  --summary-json $o/kill_emulator/controller.json --telemetry $o/kill_emulator/telemetry.csv &
ctl=$!
wait_rows $o/kill_emulator/telemetry.csv 100
kill -KILL $emu
wait $ctl; echo $? > $o/kill_emulator/controller.rc
kill $dump; wait $dump 2>/dev/null

echo "== scene 3: the controller is killed mid-run"
wtsim-emulator --config $cfg $at_speed --interface vcan0 --summary-json $o/kill_controller/emulator.json &
emu=$!
sleep 0.5
wtsim-controller --config $cfg $slow $at_speed --interface vcan0 --duration-s 30 \
  --telemetry $o/kill_controller/telemetry.csv &
ctl=$!
wait_rows $o/kill_controller/telemetry.csv 100
kill -KILL $ctl
sleep 2
kill -TERM $emu; wait $emu; echo $? > $o/kill_controller/emulator.rc

echo "== scene 3b: SIGTERM to the controller: zero torque, flush, exit 0"
mkdir -p $o/term_controller
wtsim-emulator --config $cfg $at_speed --interface vcan0 &
emu=$!
candump -L vcan0 > $o/term_controller/candump.log &
dump=$!
sleep 0.5
wtsim-controller --config $cfg $slow $at_speed --interface vcan0 --duration-s 30 \
  --summary-json $o/term_controller/controller.json --telemetry $o/term_controller/telemetry.csv &
ctl=$!
wait_rows $o/term_controller/telemetry.csv 75
kill -TERM $ctl; wait $ctl; echo $? > $o/term_controller/controller.rc
sleep 0.5
# The drives were left ready (switched on, not enabled); their consumers saw the controller's
# heartbeat stop, which faults no drive whose power stage is off: a second start needs no reset.
wtsim-controller --config $cfg $slow $at_speed --interface vcan0 --duration-s 2 \
  --summary-json $o/term_controller/again.json > /dev/null 2>&1
echo $? > $o/term_controller/again.rc
sleep 0.3
kill $dump; kill -TERM $emu; wait $emu 2>/dev/null; wait $dump 2>/dev/null

echo "== scene 4: vcan0 down for 0.1 s (ridden through), then for 3 s (both stop safe)"
# An 800 ms RPDO watchdog and 1 s heartbeat consumers on both sides: the short outage plus the
# time ip takes to start under software emulation (70 to 200 ms) plus a stall must not reach
# them (a 400 ms watchdog was reached on the PREEMPT_RT kernel with a CPU hog per host core);
# the 3 s outage does.
for f in wtsim-emulated wtsim-emulated-generator; do
  sed 's/^consumer_heartbeat_ms: .*/consumer_heartbeat_ms: 1000/' config/drives/$f.yaml > /tmp/$f.yaml
done
link="--set can.drive_file=/tmp/wtsim-emulated.yaml --set can.generator_file=/tmp/wtsim-emulated-generator.yaml --set can.drive_consumer_ms=1000"
wtsim-emulator --config $cfg $at_speed --set emulator.watchdog_cycles=20 $link --interface vcan0 \
  --summary-json $o/link/emulator.json &
emu=$!
sleep 0.5
wtsim-controller --config $cfg $slow $at_speed $link --interface vcan0 --duration-s 30 \
  --summary-json $o/link/controller.json --telemetry $o/link/telemetry.csv &
ctl=$!
wait_rows $o/link/telemetry.csv 75
# The rows written by now (the writer may lag the loop): the short outage comes after them.
echo $(($(wc -l < $o/link/telemetry.csv) - 1)) > $o/link/short_after_rows
# One ip process for both: starting ip takes 70 ms under software emulation on the stock
# kernel and 150 to 200 ms on the PREEMPT_RT one, which made the "0.1 s" outage last 0.5 s
# there, past the watchdog. The 0.1 s count from when vcan0 is seen down (ip may start late).
{ echo "link set dev vcan0 down"
  i=0
  until [ "$(cat /sys/class/net/vcan0/operstate)" = down ] || [ $i -ge 200 ]; do
    sleep 0.01; i=$((i + 1))
  done
  cat /sys/class/net/vcan0/operstate > $o/link/short_state
  sleep 0.1
  echo "link set dev vcan0 up"; } | ip -batch -
echo "short outage done" > $o/link/short.done
sleep 4
ip link set dev vcan0 down; sleep 3; ip link set dev vcan0 up
wait $ctl; echo $? > $o/link/controller.rc
sleep 1
kill -TERM $emu; wait $emu; echo $? > $o/link/emulator.rc
echo "== scenes done"
