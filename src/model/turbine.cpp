#include "wtsim/model/turbine.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <tuple>

#include "wtsim/model/design.hpp"

namespace wtsim::model {

Turbine::Turbine(TurbineParams p) : p_(std::move(p)), cp_max_(0.0), tsr_opt_(0.0) {
  auto positive = [](double v, const char* name) {
    if (!std::isfinite(v) || v <= 0.0) {
      throw ParameterError(std::string("invalid turbine parameter ") + name + " = " +
                           std::to_string(v) + ": expected a finite number > 0");
    }
  };
  positive(p_.rotor_radius_m, "rotor_radius_m");
  positive(p_.air_density_kgm3, "air_density_kgm3");
  positive(p_.gearbox_ratio, "gearbox_ratio");
  positive(p_.capacity_scale, "capacity_scale");
  if (!std::isfinite(p_.generator_efficiency) || !(p_.generator_efficiency > 0.0) ||
      p_.generator_efficiency > 1.0) {
    throw ParameterError("invalid turbine parameter generator_efficiency = " +
                         std::to_string(p_.generator_efficiency) + ": expected a number in (0, 1]");
  }
  if (!std::isfinite(p_.drivetrain_inertia_kgm2) || p_.drivetrain_inertia_kgm2 < 0.0) {
    throw ParameterError("invalid turbine parameter drivetrain_inertia_kgm2 = " +
                         std::to_string(p_.drivetrain_inertia_kgm2) + ": expected a number >= 0");
  }
  if (p_.generator.kind == GeneratorLaw::Kind::kBaseline) baseline_.emplace(p_.baseline);
  if (p_.controlled()) {
    PitchActuator check(p_.pitch_actuator);  // throws on bad parameters
  }
  std::tie(cp_max_, tsr_opt_) = p_.cp.maximum(p_.pitch_deg);
  if (!(cp_max_ > 0.0)) throw ParameterError("the power coefficient is never positive");
  // P = K_opt w_g^3 on the MPPT curve: 0.5 rho pi R^2 (w_r R/lambda_opt)^3 Cp_max, w_r = w_g/n_g
  const double r = p_.rotor_radius_m;
  k_opt_ = p_.generator.k_opt_nms2 > 0.0
               ? p_.generator.k_opt_nms2
               : 0.5 * p_.air_density_kgm3 * std::numbers::pi * std::pow(r, 5) * cp_max_ /
                     (std::pow(tsr_opt_, 3) * std::pow(p_.gearbox_ratio, 3));
}

double Turbine::aero_torque_bench(double wind_mps, double shaft_speed_radps,
                                  double pitch_deg) const noexcept {
  if (!(wind_mps > 0.0)) return 0.0;
  const double r = p_.rotor_radius_m;
  const double w_rotor = shaft_speed_radps / p_.gearbox_ratio;
  const double tsr = w_rotor * r / wind_mps;
  // T_a = 0.5 rho pi R^2 v^3 Cp / w_r = 0.5 rho pi R^3 v^2 Cp / lambda (finite as w_r -> 0)
  if (!(tsr > 1e-9)) return 0.0;
  const double ta = 0.5 * p_.air_density_kgm3 * std::numbers::pi * r * r * r * wind_mps * wind_mps *
                    p_.cp(tsr, pitch_deg) / tsr;
  return ta / (p_.gearbox_ratio * p_.capacity_scale);
}

double Turbine::generator_torque_bench(double shaft_speed_radps, double time_s) const noexcept {
  const GeneratorLaw& g = p_.generator;
  double tg = 0.0;
  switch (g.kind) {
    case GeneratorLaw::Kind::kMppt:
      tg = k_opt_ * shaft_speed_radps * std::abs(shaft_speed_radps);
      break;
    case GeneratorLaw::Kind::kConstant:
      tg = g.torque_nm;
      break;
    case GeneratorLaw::Kind::kBaseline:
      tg = baseline_->torque_law(shaft_speed_radps, 0.0);
      break;
    case GeneratorLaw::Kind::kProfile: {
      const auto& pr = g.profile;
      if (pr.empty()) break;
      if (time_s <= pr.front().first) {
        tg = pr.front().second;
      } else if (time_s >= pr.back().first) {
        tg = pr.back().second;
      } else {
        const auto it = std::upper_bound(pr.begin(), pr.end(), time_s,
                                         [](double t, const auto& e) { return t < e.first; });
        const auto& b = *it;
        const auto& a = *(it - 1);
        tg = a.second + (b.second - a.second) * (time_s - a.first) / (b.first - a.first);
      }
      break;
    }
  }
  tg = std::clamp(tg, g.torque_min_nm, g.torque_max_nm);
  return tg / p_.capacity_scale;
}

double Turbine::bench_torque(double generator_torque_nm) const noexcept {
  const GeneratorLaw& g = p_.generator;
  return std::clamp(generator_torque_nm, g.torque_min_nm, g.torque_max_nm) / p_.capacity_scale;
}

double Turbine::equivalent_inertia() const noexcept {
  return p_.drivetrain_inertia_kgm2 / (p_.gearbox_ratio * p_.gearbox_ratio * p_.capacity_scale);
}

double Turbine::optimal_shaft_speed(double wind_mps) const noexcept {
  return tsr_opt_ * wind_mps / p_.rotor_radius_m * p_.gearbox_ratio;
}

}  // namespace wtsim::model
