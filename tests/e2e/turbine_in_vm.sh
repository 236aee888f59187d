# Runs inside vcan-setup/vm-run (busybox sh, vcan0 up, wtsim on PATH, outputs to $WTSIM_OUT), with
# the project's DISCON test library at /wtsim/files/libwtsim_discon_test.so (vm-run --file).
# NREL's 5-MW in region 3 on the real pair: config/scenarios/nrel-5mw.yaml (18 m/s, Kaimal class
# B, M = 12.90 from the turbine's inertia), the turbine's controller the DISCON library (tuned as
# the baseline: tests/support/discon_test_controller.cpp), 40 s. The operator page's status is
# fetched at 30 s (busybox wget), for the DISCON call's time beside the latencies.
set -u
o=$WTSIM_OUT
t=/tmp/turbine
mkdir -p $t
printf 'k 2.332287\nrated_torque 43093.6\nref_speed 122.9096\nkp 0.01882681\nki 0.008068634\nkk 0.1099965\n' > $t/discon.in
sed 's#nrel-5mw/Cp_Ct_Cq#/wtsim/config/turbines/nrel-5mw/Cp_Ct_Cq#' config/turbines/nrel-5mw.yaml > $t/turbine.yaml
printf 'controller:\n  type: discon\n  library: /wtsim/files/libwtsim_discon_test.so\n  infile: %s/discon.in\n' $t >> $t/turbine.yaml
cfg=config/scenarios/nrel-5mw.yaml
sets="--set turbine=$t/turbine.yaml --set realtime.feedback_timeout_s=0.03"
wtsim-emulator --config $cfg $sets --interface vcan0 --summary-json $o/emulator.json > $o/emulator.log 2>&1 &
emu=$!
sleep 0.5
wtsim-controller --config $cfg $sets --interface vcan0 --duration-s 40 --http 127.0.0.1:8080 \
  --telemetry $o/telemetry.csv --summary-json $o/controller.json > $o/controller.log 2>&1 &
ctl=$!
i=0
while [ $i -lt 60 ] && kill -0 $ctl 2>/dev/null; do
  # The status once the loop has run 30 s of cycles (the spin-up comes before its t = 0).
  wget -qO $o/status.tmp http://127.0.0.1:8080/api/status 2>/dev/null &&
    grep -q '"time_s":3[0-9]' $o/status.tmp && mv $o/status.tmp $o/status.json && break
  sleep 1
  i=$((i + 1))
done
wait $ctl
echo $? > $o/controller.rc
kill -TERM $emu; wait $emu; echo $? > $o/emulator.rc
