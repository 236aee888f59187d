#pragma once
// The emulated turbine, referred to the bench shaft (paper eq. 1-4):
//
//   Delta T = T_a(v, omega_g / n_g) / (n_g n_s) - T_g(omega_g) / n_s
//
// omega_g is the generator (high-speed) shaft speed, which the bench shaft runs at; n_g the
// gearbox ratio, n_s the capacity scaling. Torques of the real turbine in N m; the bench sees
// them divided by n_s. Evaluation is real-time safe.

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "wtsim/model/aero.hpp"

namespace wtsim::model {

struct GeneratorLaw {
  enum class Kind { kMppt, kConstant, kProfile };
  Kind kind = Kind::kMppt;
  double k_opt_nms2 = 0.0;  // T_g = K_opt omega_g^2; 0 means derive from the Cp maximum
  double torque_nm = 0.0;   // kConstant
  std::vector<std::pair<double, double>> profile;  // kProfile: (time_s, torque_nm), linear
  double torque_min_nm = 0.0;
  double torque_max_nm = std::numeric_limits<double>::infinity();
};

struct TurbineParams {
  std::string name = "turbine";
  double rotor_radius_m = 6.5;
  double air_density_kgm3 = 1.225;
  double gearbox_ratio = 11.0;  // n_g
  double capacity_scale = 4.0;  // n_s
  double pitch_deg = 0.0;       // fixed pitch (below rated)
  PowerCoefficient cp;
  GeneratorLaw generator;
};

class Turbine {
 public:
  explicit Turbine(TurbineParams p);

  // T_a / (n_g n_s) at wind v and bench shaft speed omega_g.
  double aero_torque_bench(double wind_mps, double shaft_speed_radps) const noexcept;
  // T_g / n_s, limited to [torque_min, torque_max] / n_s.
  double generator_torque_bench(double shaft_speed_radps, double time_s) const noexcept;
  double delta_torque(double wind_mps, double shaft_speed_radps, double time_s) const noexcept {
    return aero_torque_bench(wind_mps, shaft_speed_radps) -
           generator_torque_bench(shaft_speed_radps, time_s);
  }
  // The generator speed at the Cp maximum for wind v (the MPPT operating point).
  double optimal_shaft_speed(double wind_mps) const noexcept;
  double k_opt() const { return k_opt_; }
  double cp_max() const { return cp_max_; }
  double tsr_opt() const { return tsr_opt_; }
  const TurbineParams& params() const { return p_; }

 private:
  TurbineParams p_;
  double cp_max_;
  double tsr_opt_;
  double k_opt_;
};

}  // namespace wtsim::model
