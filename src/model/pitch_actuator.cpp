#include "wtsim/model/pitch_actuator.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "wtsim/model/design.hpp"

namespace wtsim::model {

PitchActuator::PitchActuator(const PitchActuatorParams& p, double initial_deg) : p_(p) {
  if (!std::isfinite(p.rate_limit_degps) || !(p.rate_limit_degps > 0.0)) {
    throw ParameterError("pitch actuator rate_limit_degps = " + std::to_string(p.rate_limit_degps) +
                         ": expected a finite number > 0");
  }
  if (!std::isfinite(p.time_constant_s) || p.time_constant_s < 0.0) {
    throw ParameterError("pitch actuator time_constant_s = " + std::to_string(p.time_constant_s) +
                         ": expected a finite number >= 0");
  }
  if (!std::isfinite(p.min_deg) || !std::isfinite(p.max_deg) || !(p.min_deg < p.max_deg)) {
    throw ParameterError("pitch actuator limits [" + std::to_string(p.min_deg) + ", " +
                         std::to_string(p.max_deg) + "] deg: expected min_deg < max_deg");
  }
  reset(initial_deg);
}

void PitchActuator::reset(double pitch_deg) noexcept {
  pitch_ = std::clamp(std::isfinite(pitch_deg) ? pitch_deg : p_.min_deg, p_.min_deg, p_.max_deg);
}

double PitchActuator::at(double command_deg, double dt_s) const noexcept {
  if (!(dt_s > 0.0) || !std::isfinite(command_deg)) return pitch_;
  const double c = std::clamp(command_deg, p_.min_deg, p_.max_deg);
  const double e = c - pitch_;
  const double dist = std::abs(e);
  const double dir = e >= 0.0 ? 1.0 : -1.0;
  const double r = p_.rate_limit_degps;
  const double tau = p_.time_constant_s;
  // At the rate limit while |e| > r tau (all the way with no lag).
  const double linear_s = dist > r * tau ? (dist - r * tau) / r : 0.0;
  if (tau == 0.0) return dt_s >= linear_s ? c : pitch_ + dir * r * dt_s;
  if (dt_s <= linear_s) return pitch_ + dir * r * dt_s;
  const double e1 = std::min(dist, r * tau);  // |e| when the lag takes over
  return c - dir * e1 * std::exp(-(dt_s - linear_s) / tau);
}

}  // namespace wtsim::model
