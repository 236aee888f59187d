# NREL's 5-MW reference turbine (Jonkman, Butterfield, Musial and Scott, "Definition of a 5-MW
# Reference Wind Turbine for Offshore System Development", NREL/TP-500-38060, 2009), with its
# baseline controller (section 7): the variable-speed torque law and the gain-scheduled PI
# collective pitch control. The names in the comments are the baseline DISCON's.
#
# On the Table 1 bench the bench emulates the generator side: the bench shaft runs at generator
# speed (rated 122.9 rad/s), and torques and inertia are divided by capacity_scale = 500, so that
# rated generator torque (43,094 N m) is 86.2 N m on the drive (rated 100 N m) and the
# drivetrain's 43,702,538 kg m^2 at the rotor is J_t = 43,702,538 / (97^2 x 500) = 9.289 kg m^2
# at the bench (compensation.multiple: turbine, M = 12.90 with J_s = 0.72 kg m^2).
name: nrel-5mw
rotor_radius_m: 63.0
air_density_kgm3: 1.225
gearbox_ratio: 97.0
capacity_scale: 500.0
drivetrain_inertia_kgm2: 43702538.0  # rotor and generator, at the low-speed shaft
pitch_deg: 0.0                       # where the blades start (the controller moves them)
cp:
  model: rosco_table                 # ROSCO's Cp surface for this rotor (nrel-5mw/NOTICE)
  file: nrel-5mw/Cp_Ct_Cq.NREL5MW.txt
generator:
  law: baseline                      # the baseline controller's torque law (regions 1 to 3)
  efficiency: 0.944                  # electrical power = 0.944 x mechanical
  speed_filter_corner_hz: 0.25       # CornerFreq 1.570796 rad/s, the generator speed's filter
  cut_in_speed_radps: 70.16224       # VS_CtInSp (670 rpm): region 1 ends
  region2_speed_radps: 91.21091      # VS_Rgn2Sp (871 rpm): region 1 1/2 ends
  region2_k_nms2: 2.332287           # VS_Rgn2K: T = K w^2 in region 2
  rated_speed_radps: 121.6805        # VS_RtGnSp (1161.963 rpm), 99 % of the pitch reference
  rated_power_w: 5296610.0           # VS_RtPwr: 5 MW / 0.944, mechanical
  slip_percent: 10.0                 # VS_SlPc: region 2 1/2's slip line
  torque_min_nm: 0.0
  torque_max_nm: 47402.91            # VS_MaxTq: 10 % above rated torque
  torque_rate_limit_nmps: 15000.0    # VS_MaxRat
  region3_min_pitch_deg: 1.0         # VS_Rgn3MP: region 3's torque once the pitch passes this
pitch:
  actuator:
    rate_limit_degps: 8.0            # the blades' 8 deg/s
    time_constant_s: 0.1             # not in the definition (its pitch follows the command); a
                                     # fast actuator's lag
    min_deg: 0.0
    max_deg: 90.0
  controller:                        # PI on the filtered generator speed, gain x 1/(1 + theta/kk)
    reference_speed_radps: 122.9096  # PC_RefSpd (1173.7 rpm)
    kp_s: 0.01882681                 # PC_KP
    ki: 0.008068634                  # PC_KI
    kk_deg: 6.302336                 # PC_KK 0.1099965 rad: the gain halves at this pitch
    min_deg: 0.0                     # PC_MinPit
    max_deg: 90.0                    # PC_MaxPit
    rate_limit_degps: 8.0            # PC_MaxRat 0.1396263 rad/s
published:                           # drawn beside the bench's on the power-curve figures
  source: OpenFAST steady states with the baseline controller, 94.4 % generator efficiency
  steady_states:
    - {wind_mps: 8, rotor_rpm: 9.00, pitch_deg: 0.0, power_kw: 1681}
    - {wind_mps: 14, rotor_rpm: 12.1, pitch_deg: 8.13, power_kw: 5000}
    - {wind_mps: 25, rotor_rpm: 12.1, pitch_deg: 23.05, power_kw: 5000}
