#pragma once
// The emulated turbine, referred to the bench shaft (paper eq. 1-4):
//
//   Delta T = T_a(v, omega_g / n_g) / (n_g n_s) - T_g(omega_g) / n_s
//
// omega_g is the generator (high-speed) shaft speed, which the bench shaft runs at; n_g the
// gearbox ratio, n_s the capacity scaling. Torques of the real turbine in N m; the bench sees
// them divided by n_s. T_a at the blades' pitch: fixed (pitch_deg), or, when the turbine has a
// controller (generator.law baseline: the built-in one, baseline_controller.hpp), the pitch
// actuator's (pitch_actuator.hpp), which TurbineControl (turbine_control.hpp) moves each cycle.
// Evaluation is real-time safe.

#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "wtsim/model/aero.hpp"
#include "wtsim/model/baseline_controller.hpp"
#include "wtsim/model/pitch_actuator.hpp"

namespace wtsim::model {

struct GeneratorLaw {
  // kBaseline: the turbine's controller's (TurbineControl), the built-in baseline's law.
  enum class Kind { kMppt, kConstant, kProfile, kBaseline };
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
  double pitch_deg = 0.0;       // fixed pitch, and the pitch a controlled turbine starts from
  PowerCoefficient cp;
  GeneratorLaw generator;
  double generator_efficiency = 1.0;  // electrical power = efficiency x T_g w_g
  // The drivetrain's inertia at the low-speed shaft (rotor and generator), 0: not given. The
  // bench's J_t follows from it: J_drivetrain / (n_g^2 n_s) (equivalent_inertia).
  double drivetrain_inertia_kgm2 = 0.0;
  PitchActuatorParams pitch_actuator;
  BaselineParams baseline;  // generator.law baseline: the torque law and the pitch PI
  // controller: {type: discon, library, infile}: a Bladed-style library's demands (torque and
  // pitch) instead of the built-in controller's (wtsim/discon/discon.hpp loads it).
  struct Discon {
    std::string library;
    std::string infile;
  };
  std::optional<Discon> discon;
  // Steady states others have published for this turbine (published: {source, steady_states}),
  // for the figures to draw beside the bench's: not used by the model.
  struct PublishedState {
    double wind_mps = 0.0;
    double rotor_rpm = 0.0;
    double pitch_deg = 0.0;
    double power_kw = 0.0;  // electrical
  };
  std::string published_source;
  std::vector<PublishedState> published;
  // The turbine has a controller: the built-in baseline, or a DISCON library.
  bool controlled() const noexcept {
    return discon.has_value() || generator.kind == GeneratorLaw::Kind::kBaseline;
  }
};

class Turbine {
 public:
  explicit Turbine(TurbineParams p);

  // T_a / (n_g n_s) at wind v and bench shaft speed omega_g, at the fixed pitch or at pitch.
  double aero_torque_bench(double wind_mps, double shaft_speed_radps) const noexcept {
    return aero_torque_bench(wind_mps, shaft_speed_radps, p_.pitch_deg);
  }
  double aero_torque_bench(double wind_mps, double shaft_speed_radps,
                           double pitch_deg) const noexcept;
  // T_g / n_s, limited to [torque_min, torque_max] / n_s. kBaseline: the baseline's torque law
  // at this speed, its region by the speed alone (no filter, rate limit or pitch): what a
  // generator with a controller of its own makes (can.generator_mode measured); the turbine's
  // controller's demand is TurbineControl's, which bench_torque converts.
  double generator_torque_bench(double shaft_speed_radps, double time_s) const noexcept;
  // A generator torque of the turbine's (N m) on the bench: limited as above, divided by n_s.
  double bench_torque(double generator_torque_nm) const noexcept;
  // The bench's J_t for the drivetrain inertia: J_drivetrain / (n_g^2 n_s); 0 when not given.
  double equivalent_inertia() const noexcept;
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
  // generator.law baseline: the built-in controller's torque law (null otherwise).
  const BaselineController* baseline_law() const noexcept {
    return baseline_ ? &*baseline_ : nullptr;
  }

 private:
  TurbineParams p_;
  std::optional<BaselineController> baseline_;  // generator.law baseline
  double cp_max_;
  double tsr_opt_;
  double k_opt_;
};

}  // namespace wtsim::model
