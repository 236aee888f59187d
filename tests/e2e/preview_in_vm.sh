# Runs inside vcan-setup/vm-run (busybox sh, vcan0 up, wtsim on PATH, outputs to $WTSIM_OUT), with
# a recorded wind at /wtsim/files/wind.csv (vm-run --file; run_preview_vm.sh writes it). A
# real-time campaign of two runs on the pair at M = 10 replaying that wind file, 60 s each from
# rest: compensation.preview none and wind. The campaign's metrics give each run's raw and
# aligned deviations from its telemetry (check_preview.py puts them beside the offline runs).
set -u
o=$WTSIM_OUT
camp=/tmp/preview-campaign.yaml
cat > $camp <<YAML
name: preview-vm
description: preview on the real-time pair, a wind file replayed
base: $(pwd)/config/scenarios/table1.yaml
groups:
  - name: m10
    set:
      duration_s: 60
      metrics.settle_s: 10
      realtime.feedback_timeout_s: 0.03
      compensation.multiple: 10
      wind.type: csv
      wind.file: /wtsim/files/wind.csv
    matrix:
      compensation.preview: [none, wind]
    expect: {outcome: completed}
YAML
wtsim campaign $camp --realtime --interface vcan0 --emulator --settle-s 1 --no-plots \
  --out $o/c > $o/campaign.log 2>&1
echo $? > $o/campaign.rc
