# The paper's section 4: the Table 1 bench (T = 40 ms, J_s = 0.72 kg m^2, delay (4, 0.5)) under
# turbulent wind, the corrector of ref. [10] against the proposed suppressor at multiples 2.5
# and 10, each beside the real turbine (Figs. 5, 9-12); and Fig. 4, the acceleration deviation
# under a unit sinusoidal Delta T against the multiple. Every run starts as the paper's do, at
# speed (bench.start: at_speed: the shaft waits at the start speed for t = 0), not from rest
# through the drive's spin-up as a bench run does.
name: paper
description: Wang et al., inertia compensation with a fractional-order delay deviation suppressor
base: ../scenarios/table1.yaml
groups:
  - name: turbulent
    set:
      duration_s: 300
      bench.start: at_speed
    matrix:
      compensation.multiple: [2.5, 10]
      compensation.strategy: [corrector, suppressor]
  - name: bus
    description: the suppressor at M = 10 through the CANopen wire (per-thousand torque of the
      shipped drive files' 100 N m, velocity in 0.001 min^-1) against the ideal bus
    set:
      duration_s: 300
      compensation.multiple: 10
      compensation.strategy: suppressor
      bench.start: at_speed
    matrix:
      bench.bus: [canopen, ideal]
  - name: preview
    description: the suppressor without and with compensation.preview wind (the wind read over
      the command delay, the bench speed predicted there), against the undelayed turbine (raw)
    set:
      duration_s: 300
      compensation.strategy: suppressor
      bench.start: at_speed
    matrix:
      compensation.multiple: [2.5, 10]
      compensation.preview: [none, wind]
  - name: conventional
    set:
      duration_s: 60
      compensation.strategy: conventional
      bench.start: at_speed
    matrix:
      compensation.multiple: [2.5, 10]
  - name: fig4
    set:
      duration_s: 60
      bench.bus: ideal         # the algorithm alone, without the CANopen wire's quantisation
      bench.start: at_speed
      input: {type: torque_sine, frequency_hz: 1.0, amplitude_nm: 1.0}
      protection.underspeed_radps: -20   # the linear test runs about standstill
    matrix:
      compensation.strategy: [corrector, suppressor]
      compensation.multiple: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
