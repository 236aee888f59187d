# The paper's Table 1 bench with the default turbine, MPPT and turbulent wind: the base scenario
# of the paper campaign. Every key can be changed with --set key=value.
name: table1
duration_s: 300.0
bench:
  period_s: 0.04          # T, controller period
  inertia_kgm2: 0.72      # J_s
  viscous_friction_nms: 0.0
  substep_s: 0.001        # shaft integration sub-step of the emulator
  bus: canopen            # CANopen frames through the master and the emulated CiA 402 drives
                          # (canopen), or the controller's messages as they are (ideal)
  # start: at_rest        # the default on CANopen: the shaft at rest at power-up, the drive's
                          # spin-up to the start speed, t = 0 at its switch to CST, as on a
                          # bench; at_speed: the paper's idealised start, the shaft waiting at
                          # speed (the ideal bus's only start)
  # initial_speed_radps:  # the start speed; default the MPPT speed at the first wind
  delay:
    k0: 4                 # integer part of the command delay, cycles
    lambda: 0.5           # fractional part
startup:                  # the drive motor's spin-up before t = 0 (CANopen, from rest)
  accel_radps2: 40.0      # its ramp (CSV: 0x60FF every cycle; PV: 0x6083/0x6084)
  speed_tolerance_radps: 0.2  # within this of the start speed ...
  hold_s: 0.5             # ... for this long, then the switch to CST (t = 0)
  timeout_margin_s: 2.0   # the time limit: 1.5 x step/accel + hold + this
shutdown:
  mode: ramp              # ramp: back to the speed loop, down to rest, then disabled; coast
  decel_radps2: 40.0
compensation:
  strategy: suppressor    # none | conventional | corrector | suppressor
  multiple: 10.0          # M, J_t = M J_s
  design: configured      # configured | identified | tracking (self_tuning.hpp)
input:
  type: wind              # wind | torque_sine
  frequency_hz: 1.0       # torque_sine only
  amplitude_nm: 1.0       # torque_sine only
turbine: ../turbines/small-52kw.yaml
wind:
  type: kaimal            # IEC 61400-1 Kaimal, normal turbulence model
  mean_mps: 8.0
  turbulence_class: A
  hub_height_m: 30.0
  seed: 1
reference:
  step_s: 0.01            # RK4 step of the real turbine
metrics:
  settle_s: 5.0           # skipped at the start
  hf_cutoff_hz: 1.0       # speed minus its low-pass above this is "high-frequency"
protection:               # the controller's protective logic (include/wtsim/control/protection.hpp)
  torque_limit_nm: 400.0        # |drive| and |generator| commands; MPPT here stays below 125
  torque_rate_limit_nmps: 2500  # 100 N m a cycle; the compensated loops change < 25 N m a cycle
  max_saturated_cycles: 25      # leaky count of limited cycles that trips (1 s in a row)
  overspeed_radps: 220.0        # the turbulent runs stay within 60..170 rad/s
  underspeed_radps: 20.0
  max_missing_feedback: 25      # cycles without a good feedback (speed held), then a fault
  frozen_sensor_cycles: 25      # speed unchanged this long while the torque should move it
  frozen_min_change_radps: 0.01
  fault_ramp_s: 0.2             # torque ramp to zero on a fault
# identification:         # an identification run (wtsim simulate --out, wtsim-controller --identify
#   excitation: prbs      # DIR): prbs | multisine, added to the compensated command in its window
#   amplitude_nm: 2.0     # 2 % of the drives' 100 N m rated torque
#   duration_s: 10.0      # with compensation.design: identified, the phase the design comes from
#   max_duration_s: 20.0  # on a loaded host: on until min_rows usable rows, 20 s at most
can:                      # the CANopen bus (include/wtsim/bench/bus_config.hpp)
  drive_file: ../drives/wtsim-emulated.yaml                # the drive motor, node 1
  generator_file: ../drives/wtsim-emulated-generator.yaml  # the generator, node 2
  generator_mode: commanded  # commanded (CST, the generator law) | measured (its own controller
                             # sets its torque; 0x6077 read) | none (the drive motor alone)
  master_node: 16            # the controller's node id (its heartbeat 0x710)
