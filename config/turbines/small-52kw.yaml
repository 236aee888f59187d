# A small stall-free turbine scaled to the paper's Table 1 bench (J_s = 0.72 kg m^2).
# The paper gives no turbine; this one is chosen so that its generator-side speed and torque,
# divided by the capacity scaling, suit a ~10 kW bench motor at ~1500 rpm:
#   rated ~52 kW at 11 m/s (Cp max 0.48 at TSR 8.1), rotor radius 6.5 m, gearbox 11:1
#   -> generator speed 151 rad/s at 11 m/s, 110 rad/s at 8 m/s
#   capacity scaling n_s = 4 -> bench torque ~86 N m at 11 m/s, ~46 N m at 8 m/s.
name: small-52kw
rotor_radius_m: 6.5
air_density_kgm3: 1.225
gearbox_ratio: 11.0
capacity_scale: 4.0
pitch_deg: 0.0
cp:
  model: analytic        # the theory note's c1..c6 form; or rosco_table with file:
generator:
  law: mppt              # T_g = K_opt w_g^2, K_opt from the Cp maximum
  torque_min_nm: 0.0
  torque_max_nm: 420.0   # generator-side limit, ~1.2 x rated
