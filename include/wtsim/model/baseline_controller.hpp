#pragma once
// The NREL 5-MW baseline controller (Jonkman, Butterfield, Musial and Scott, "Definition of a 5-MW
// Reference Wind Turbine for Offshore System Development", NREL/TP-500-38060, 2009, section 7),
// for any turbine its parameters describe. Each call:
//
//   speed filter   w_f <- (1 - a) w_g + a w_f,  a = exp(-2 pi f_c dt)  (single pole, f_c)
//   torque law     region 3 when w_f >= w_rated or the last pitch command >= theta_3:
//                    T = P_rated / w_f
//                  region 1 (w_f <= w_cut-in): 0;  region 1 1/2 (below w_2): the line from
//                  (w_cut-in, 0) to (w_2, K w_2^2);  region 2 (below w_trans): K w_f^2;
//                  region 2 1/2: the slip line S25 (w_f - w_sync) through (w_rated,
//                  P_rated/w_rated),
//                    w_sync = w_rated / (1 + slip/100), w_trans where it meets K w^2
//                  at most T_max, then no faster than the torque rate limit from the last demand
//   pitch (PI)     GK = 1 / (1 + theta_last / theta_K)      (theta_last the last pitch command)
//                  e = w_f - w_ref;  I <- I + e dt, held within [min, max] / (GK K_I)
//                  theta = clamp(GK (K_P e + K_I I), min, max), then no faster than the pitch rate
//                  limit from the measured pitch, within [min, max]
//
// (w: generator speed, rad/s; pitch in radians at the interface, degrees in the parameters.)
// Real-time safe after construction.

#include <string_view>

#include "wtsim/model/turbine_controller.hpp"

namespace wtsim::model {

struct BaselineTorqueParams {
  double cut_in_speed_radps = 70.16224;     // VS_CtInSp
  double region2_speed_radps = 91.21091;    // VS_Rgn2Sp: region 1 1/2 ends
  double region2_k_nms2 = 2.332287;         // VS_Rgn2K
  double rated_speed_radps = 121.6805;      // VS_RtGnSp
  double rated_power_w = 5296610.0;         // VS_RtPwr, mechanical (5 MW / 0.944)
  double slip_percent = 10.0;               // VS_SlPc, region 2 1/2
  double max_torque_nm = 47402.91;          // VS_MaxTq
  double torque_rate_limit_nmps = 15000.0;  // VS_MaxRat
  double region3_min_pitch_deg = 1.0;       // VS_Rgn3MP
};

struct BaselinePitchParams {
  double reference_speed_radps = 122.9096;  // PC_RefSpd
  double kp_s = 0.01882681;                 // PC_KP, rad per rad/s at zero pitch
  double ki = 0.008068634;                  // PC_KI, rad per rad at zero pitch
  double kk_deg = 6.302336;                 // PC_KK (0.1099965 rad): the gain halves here
  double min_deg = 0.0;                     // PC_MinPit
  double max_deg = 90.0;                    // PC_MaxPit
  double rate_limit_degps = 8.0;            // PC_MaxRat
};

struct BaselineParams {
  double filter_corner_hz = 0.25;  // CornerFreq 1.570796 rad/s
  BaselineTorqueParams torque;
  BaselinePitchParams pitch;
  // Throws ParameterError (design.hpp) naming the first parameter out of its range.
  void validate() const;
};

class BaselineController final : public TurbineController {
 public:
  explicit BaselineController(const BaselineParams& p);  // validates

  bool start(const ControllerInputs& in, ControllerDemands& out) override;
  bool step(const ControllerInputs& in, ControllerDemands& out) noexcept override;
  std::string_view message() const noexcept override { return {}; }
  std::string_view name() const noexcept override { return "baseline"; }
  bool restartable() const noexcept override { return true; }  // no allocation, no file

  // The torque law at filtered speed w with the last pitch command theta (no rate limit).
  double torque_law(double speed_radps, double last_pitch_rad) const noexcept;
  const BaselineParams& params() const noexcept { return p_; }
  double filtered_speed() const noexcept { return speed_f_; }
  // Region 2 1/2's: where the slip line meets K w^2 (w_sync when K = 0), its slope, w_sync.
  double transition_speed() const noexcept { return trans_speed_; }

 private:
  BaselineParams p_;
  double slope15_, slope25_, sync_speed_, trans_speed_;
  double speed_f_ = 0.0, last_time_ = 0.0, last_torque_ = 0.0, last_pitch_ = 0.0;
  double integral_ = 0.0;
};

}  // namespace wtsim::model
