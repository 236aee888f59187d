# Issue 12: the suppressor designed for the Table 1 bench (k0, lambda0, J_s) = (4, 0.5, 0.72) at
# M = 10 (J_t = 7.2 kg m^2) on plants whose delay is anywhere in k0 2..6, lambda0 0.1..0.9 and
# whose J_s is 0.80, through the CANopen bus in Kaimal wind with 1 % of the feedback frames
# lost. Each plant under four designs:
#   configured  the design as configured, (4, 0.5, 0.72)
#   identified  the plant identified over a PRBS window, then the design switched to it
#   tracking    redesigned whenever the loop's recursive estimate moves
#   matched     configured with the plant's true values (bench.delay, bench.inertia_kgm2 0.8;
#               M = 7.2 / 0.8 = 9 so that J_t = 7.2 as configured): each deviation's yardstick
# Every run has the same identification window, a PRBS of 2 N m (2 % of the drive file's rated
# 100 N m) over the first 10 s at M = 1 (identification.multiple: no compensation, stable whatever
# the plant's delay: under the configured design at M = 10 the plants of k0 2 and 6 trip before
# the window ends), so the four differ only in the design after it; the metrics window is the
# same for all, from 30 s (the bench's speed, left to the bare shaft over the window, is back on
# the turbine's by then).
# A matrix cannot couple bench.delay to plant.delay: the matched group sets the design alone, and
# the plant, left unset, is the design.
name: identification
description: configured, identified, tracking and matched designs against plant delay and inertia
base: ../scenarios/table1.yaml
groups:
  - name: mismatched
    description: the design (4, 0.5, 0.72) at M = 10 on the plant (k0, lambda0, 0.80)
    set:
      duration_s: 90
      metrics.settle_s: 30
      emulator.faults.drop_feedback_fraction: 0.01
      emulator.faults.seed: 21
      plant.inertia_kgm2: 0.8
      identification: {excitation: prbs, amplitude_nm: 2, duration_s: 10, multiple: 1}
    matrix:
      compensation.design: [configured, identified, tracking]
      plant.delay.k0: [2, 3, 4, 5, 6]
      plant.delay.lambda: [0.1, 0.3, 0.5, 0.7, 0.9]
  - name: matched
    description: the design set to the plant's true values (k0, lambda0, 0.80) at M = 9
    set:
      duration_s: 90
      metrics.settle_s: 30
      emulator.faults.drop_feedback_fraction: 0.01
      emulator.faults.seed: 21
      plant.inertia_kgm2: 0.8
      identification: {excitation: prbs, amplitude_nm: 2, duration_s: 10, multiple: 1}
      bench.inertia_kgm2: 0.8
      compensation.multiple: 9
    matrix:
      bench.delay.k0: [2, 3, 4, 5, 6]
      bench.delay.lambda: [0.1, 0.3, 0.5, 0.7, 0.9]
