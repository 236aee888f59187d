# The paper's Table 1 bench with the default turbine, MPPT and turbulent wind: the base scenario
# of the paper campaign. Every key can be changed with --set key=value.
name: table1
duration_s: 300.0
bench:
  period_s: 0.04          # T, controller period
  inertia_kgm2: 0.72      # J_s
  viscous_friction_nms: 0.0
  substep_s: 0.001        # shaft integration sub-step of the emulator
  bus: can                # frames through the CAN codec (can) or messages as they are (ideal)
  delay:
    k0: 4                 # integer part of the command delay, cycles
    lambda: 0.5           # fractional part
compensation:
  strategy: suppressor    # none | conventional | corrector | suppressor
  multiple: 10.0          # M, J_t = M J_s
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
