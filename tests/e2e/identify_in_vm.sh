# Runs inside vcan-setup/vm-run (busybox sh, vcan0 up, wtsim on PATH, outputs to $WTSIM_OUT).
# The real pair with the emulator's plant mismatched against the controller's design: the plant
# (k0, lambda0, J_s) = (3, 0.7, 0.80 kg m^2), the design left at Table 1's (4, 0.5, 0.72).
#   scene 1: wtsim-controller --identify with a PRBS of 2 N m (2 % of the drives' 100 N m rated)
#            for 10 s (up to 18 s while short of usable rows), its telemetry kept for wtsim identify on the host
#   scene 2: compensation.design identified: the loop redesigns itself at the window's end
#            (10 s, or later as in scene 1)
set -u
cfg=config/scenarios/table1.yaml
slow="--set realtime.feedback_timeout_s=0.03"
plant="--set plant.inertia_kgm2=0.8 --set plant.delay.k0=3 --set plant.delay.lambda=0.7"
# 10 s, extended to 18 s at most while cycles late on a loaded host leave it short of rows.
prbs="--set identification.excitation=prbs --set identification.amplitude_nm=2 --set identification.duration_s=10 --set identification.max_duration_s=18"
o=$WTSIM_OUT
mkdir -p $o/identify $o/identified

echo "== scene 1: wtsim-controller --identify against the mismatched plant"
wtsim-emulator --config $cfg $plant --interface vcan0 --summary-json $o/identify/emulator.json &
emu=$!
sleep 0.5
wtsim-controller --config $cfg $slow $prbs --interface vcan0 --duration-s 20 \
  --identify $o/identify --summary-json $o/identify/controller.json \
  --telemetry $o/identify/telemetry.csv
echo $? > $o/identify/controller.rc
kill -TERM $emu; wait $emu; echo $? > $o/identify/emulator.rc

echo "== scene 2: compensation.design identified on the real pair"
wtsim-emulator --config $cfg $plant --interface vcan0 --summary-json $o/identified/emulator.json &
emu=$!
sleep 0.5
wtsim-controller --config $cfg $slow $prbs --set compensation.design=identified \
  --interface vcan0 --duration-s 30 --summary-json $o/identified/controller.json \
  --telemetry $o/identified/telemetry.csv
echo $? > $o/identified/controller.rc
kill -TERM $emu; wait $emu; echo $? > $o/identified/emulator.rc
