#include "wtsim/model/reference_turbine.hpp"

#include <algorithm>

namespace wtsim::model {

ReferenceTurbine::ReferenceTurbine(const Turbine& turbine, const Wind& wind, double inertia_kgm2,
                                   double input_delay_s, double step_s, double initial_speed_radps)
    : ReferenceTurbine(turbine, wind, inertia_kgm2, DelaySchedule{input_delay_s, std::nullopt},
                       step_s, initial_speed_radps) {}

ReferenceTurbine::ReferenceTurbine(const Turbine& turbine, const Wind& wind, double inertia_kgm2,
                                   const DelaySchedule& input_delay, double step_s,
                                   double initial_speed_radps)
    : turbine_(turbine),
      wind_(wind),
      inertia_(inertia_kgm2),
      delay_(input_delay),
      step_(step_s),
      speed_(initial_speed_radps) {}

double ReferenceTurbine::rhs(double t, double w) const noexcept {
  const double ti = std::max(0.0, delay_.input_time(t));
  return turbine_.delta_torque(wind_.speed(ti), w, ti) / inertia_;
}

void ReferenceTurbine::advance_to(double t) noexcept {
  while (time_ < t) {
    const double h = std::min(step_, t - time_);
    const double k1 = rhs(time_, speed_);
    const double k2 = rhs(time_ + 0.5 * h, speed_ + 0.5 * h * k1);
    const double k3 = rhs(time_ + 0.5 * h, speed_ + 0.5 * h * k2);
    const double k4 = rhs(time_ + h, speed_ + h * k3);
    speed_ += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    time_ += h;
  }
}

}  // namespace wtsim::model
