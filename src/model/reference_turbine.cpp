#include "wtsim/model/reference_turbine.hpp"

#include <algorithm>

namespace wtsim::model {

ReferenceTurbine::ReferenceTurbine(const Turbine& turbine, const Wind& wind, double inertia_kgm2,
                                   double input_delay_s, double step_s, double initial_speed_radps)
    : ReferenceTurbine(turbine, wind, inertia_kgm2, DelaySchedule{input_delay_s, std::nullopt},
                       step_s, initial_speed_radps) {}

ReferenceTurbine::ReferenceTurbine(const Turbine& turbine, const Wind& wind, double inertia_kgm2,
                                   const DelaySchedule& input_delay, double step_s,
                                   double initial_speed_radps, double control_period_s,
                                   TurbineController* external)
    : turbine_(turbine),
      wind_(wind),
      inertia_(inertia_kgm2),
      delay_(input_delay),
      step_(step_s),
      speed_(initial_speed_radps) {
  if (!(control_period_s > 0.0) || (external == nullptr && !turbine.params().controlled())) return;
  control_.emplace(turbine, external);
  control_period_ = control_period_s;
  const double v = wind_.speed(std::max(0.0, delay_.input_time(0.0)));
  const TurbineSteadyState ss = steady_state(turbine, v);
  control_->start(0.0, control_period_s, speed_, v, ss.pitch_deg, ss.generator_torque_nm);
  samples_ = 1;
}

double ReferenceTurbine::pitch_deg() const noexcept {
  return control_ ? control_->pitch_deg_after(time_ - last_sample_) : turbine_.params().pitch_deg;
}

double ReferenceTurbine::rhs(double t, double w) const noexcept {
  const double ti = std::max(0.0, delay_.input_time(t));
  if (control_) {
    return (turbine_.aero_torque_bench(wind_.speed(ti), w,
                                       control_->pitch_deg_after(t - last_sample_)) -
            turbine_.bench_torque(control_->torque_demand_nm())) /
           inertia_;
  }
  return turbine_.delta_torque(wind_.speed(ti), w, ti) / inertia_;
}

void ReferenceTurbine::advance_to(double t) noexcept {
  while (time_ < t) {
    double h = std::min(step_, t - time_);
    if (control_) {
      const double next = static_cast<double>(samples_) * control_period_;
      if (next - time_ <= 1e-12) {  // the controller's instant
        control_->step(next, speed_, wind_.speed(std::max(0.0, delay_.input_time(next))),
                       control_->torque_demand_nm());
        last_sample_ = next;
        ++samples_;
        continue;
      }
      h = std::min(h, next - time_);
    }
    if (h <= 1e-12) {  // what is left is below the clock's resolution here
      time_ = t;
      break;
    }
    const double k1 = rhs(time_, speed_);
    const double k2 = rhs(time_ + 0.5 * h, speed_ + 0.5 * h * k1);
    const double k3 = rhs(time_ + 0.5 * h, speed_ + 0.5 * h * k2);
    const double k4 = rhs(time_ + h, speed_ + h * k3);
    speed_ += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    time_ += h;
  }
}

}  // namespace wtsim::model
