# Fault injection: the Table 1 bench under the suppressor at M = 10 in turbulent wind, with one
# fault at a time, run offline through the same controller and emulator cores (and the CAN
# codec) as the real-time pair. Each run states what the protection should do (expect); the
# report's "Protective behaviour" table holds every run against it and the campaign fails when
# one does not match. Faults start at 20 s, after the start-up has settled.
name: faults
description: what the controller does under each fault, and what the fault costs in deviation
base: ../scenarios/table1.yaml
groups:
  - name: baseline
    description: none
    set: {duration_s: 60}
    expect: {outcome: completed}
  - name: feedback-loss-1pct
    description: 1 % of feedback frames lost at random
    set: {duration_s: 60, emulator.faults.drop_feedback_fraction: 0.01, emulator.faults.seed: 11}
    expect: {outcome: completed}
  - name: feedback-loss-10pct
    description: 10 % of feedback frames lost at random
    set: {duration_s: 60, emulator.faults.drop_feedback_fraction: 0.10, emulator.faults.seed: 12}
    expect: {outcome: completed}
  - name: burst-10
    description: bursts of 10 lost feedback frames every 5 s from 20 s
    set: {duration_s: 60, emulator.faults.burst_start_s: 20, emulator.faults.burst_cycles: 10,
          emulator.faults.burst_every_s: 5}
    expect: {outcome: completed}
  - name: burst-30
    description: 30 feedback frames lost in a row at 20 s (more than max_missing_feedback, 25)
    set: {duration_s: 60, emulator.faults.burst_start_s: 20, emulator.faults.burst_cycles: 30}
    # The 25th missing feedback is that of 20 s + 24 T.
    expect: {outcome: tripped, fault: feedback_missing, fault_at_s: [20.95, 20.97]}
  - name: jitter
    description: the command delay jitters uniformly by +-10 ms (a quarter cycle)
    set: {duration_s: 60, emulator.faults.delay_jitter_s: 0.01, emulator.faults.seed: 13}
    expect: {outcome: completed}
  - name: frozen-sensor
    description: the speed sensor freezes at 20 s
    set: {duration_s: 60, emulator.faults.freeze_speed_at_s: 20}
    # 25 unchanged readings while the shaft's torque should have moved it: 20 s + 25 T, or
    # somewhat later when the net torque is near zero at the freeze.
    expect: {outcome: tripped, fault: sensor_frozen, fault_at_s: [20.99, 22]}
  - name: corrupted-frames
    description: 1 % of the drives' frames corrupted (truncated, foreign identifier, destroyed)
    set: {duration_s: 60, emulator.faults.corrupt_frame_fraction: 0.01, emulator.faults.seed: 14}
    expect: {outcome: completed}
  - name: corrupted-frames-10pct
    description: 10 % of the drives' frames corrupted; two heartbeats lost in a row (300 ms
      without one, the consumer time) happen within the minute, and the consumer trips
    set: {duration_s: 60, emulator.faults.corrupt_frame_fraction: 0.10, emulator.faults.seed: 23}
    expect: {outcome: tripped, fault: heartbeat_lost, fault_at_s: [0, 60]}
  - name: delay-cycles-mismatch
    description: the plant's delay a cycle shorter or longer than the design's k0 = 4
    set: {duration_s: 60}
    matrix:
      plant.delay.k0: [3, 5]
    expect: {outcome: completed}
  - name: delay-fraction-mismatch
    description: the plant's lambda0 0.2 off the design's 0.5
    set: {duration_s: 60}
    matrix:
      plant.delay.lambda: [0.3, 0.7]
    expect: {outcome: completed}
  - name: inertia-mismatch
    description: the plant's J_s is 10 % off the design's 0.72 kg m^2
    set: {duration_s: 60}
    matrix:
      plant.inertia_kgm2: [0.648, 0.792]
    expect: {outcome: completed}
  - name: overspeed
    description: a wind step from 8 to 16 m/s at 20 s, the generator torque capped at 105 N m
    set: {duration_s: 60, wind: {type: step, mean_mps: 8, step_time_s: 20, step_to_mps: 16}}
    expect: {outcome: tripped, fault: overspeed, fault_at_s: [20, 60]}
  - name: unstable-loop
    description: the conventional loop at M = 10, beyond its limit M* = 2.04
    set: {duration_s: 60, compensation.strategy: conventional}
    expect: {outcome: tripped, fault: torque_saturated, fault_at_s: [0, 5]}
  - name: drive-refuses
    description: the drive limits at 30 N m (its 0x6072), the controller at 400 N m; the drive
      says so in its statusword (bit 11, internal limit active)
    set: {duration_s: 60, emulator.torque_limit_nm: 30}
    # The drive refuses the first command and says so in its next feedback.
    expect: {outcome: tripped, fault: command_refused, fault_at_s: [0.04, 0.04]}
