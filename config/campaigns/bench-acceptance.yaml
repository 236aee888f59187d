# The checks an engineer runs before trusting a bench, about 5 minutes on the real-time pair:
#   wtsim campaign config/campaigns/bench-acceptance.yaml --realtime --interface can0 --out DIR
# (or --emulator, with a fresh wtsim-emulator per run; or offline, without --realtime). Every
# key here is one a real drive honours: no plant.* or emulator.faults.*. Each run is held against
# its expectation, and a real-time run's speed against the offline bench's prediction for the
# same scenario (prediction_error_radps: the RMS over the metrics window; on the emulated pair in
# the VM it is about 0.01-0.02 rad/s).
name: bench-acceptance
description: identification, the suppressor at M = 2.5 and 10, a wind step, the fault ramp
base: ../scenarios/table1.yaml
groups:
  - name: identification
    description: the bench identified over a PRBS of 2 N m (2 % of the drives' rated 100 N m) for
      10 s at M = 1, then the suppressor designed from it (compensation.design identified)
    set:
      duration_s: 40
      compensation.design: identified
      identification: {excitation: prbs, amplitude_nm: 2, duration_s: 10, multiple: 1}
      metrics.settle_s: 30
    expect: {outcome: completed, prediction_error_radps: 0.5}
  - name: strategies
    description: the suppressor at the paper's multiples, in Kaimal wind
    set:
      duration_s: 60
      compensation.strategy: suppressor
    matrix:
      compensation.multiple: [2.5, 10]
    expect: {outcome: completed, prediction_error_radps: 0.5}
  - name: wind-step
    description: a step of the mean wind from 7 to 10 m/s at 10 s
    set:
      duration_s: 40
      wind: {type: step, mean_mps: 7.0, step_time_s: 10.0, step_to_mps: 10.0}
    expect: {outcome: completed, prediction_error_radps: 0.5}
runs:
  - name: fault-ramp
    description: an overspeed limit inside the run's speed range, which the wind step's rise
      crosses; the protection trips, the torque ramps to zero over fault_ramp_s and the drives
      are disabled
    set:
      duration_s: 30
      wind: {type: step, mean_mps: 7.0, step_time_s: 5.0, step_to_mps: 10.0}
      protection.overspeed_radps: 100
    expect: {outcome: tripped, fault: overspeed, fault_at_s: [5, 30]}
