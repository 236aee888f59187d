#include "wtsim/model/plant.hpp"

#include <cmath>
#include <stdexcept>

namespace wtsim::model {

using dsp::Poly;
using dsp::TransferFunction;

bool delay_polynomial(int k0, double lambda0, std::span<double> out) noexcept {
  const auto n = static_cast<std::size_t>(k0) + 3;
  if (k0 < 0 || out.size() < n) return false;
  for (std::size_t i = 0; i < n; ++i) out[i] = 0.0;
  out[n - 2] = 1.0 - lambda0;
  out[n - 1] = lambda0;
  return true;
}

Poly delay_polynomial(int k0, double lambda0) {
  Poly p(static_cast<std::size_t>(k0) + 3, 0.0);
  delay_polynomial(k0, lambda0, p);
  return dsp::poly_trim(p);
}

TransferFunction delayed_acceleration(const CompensationDesign& d, double inertia_kgm2) {
  validate(d);
  return {dsp::poly_scale(delay_polynomial(d.delay_cycles, d.delay_fraction), 1.0 / inertia_kgm2),
          Poly{1.0}};
}

TransferFunction acceleration_plant(const CompensationDesign& d) {
  return delayed_acceleration(d, d.shaft_inertia_kgm2);
}

TransferFunction speed_plant(const CompensationDesign& d) {
  validate(d);
  const double t = d.period_s;
  const auto k0 = static_cast<std::size_t>(d.delay_cycles);
  // z^-k0 (1 - lambda0) T z^-1  +  z^-k0 T z^-1/(z - 1) = z^-k0 T z^-2/(1 - z^-1)
  Poly prop(k0 + 2, 0.0);
  prop[k0 + 1] = (1.0 - d.delay_fraction) * t;
  Poly integ(k0 + 3, 0.0);
  integ[k0 + 2] = t;
  const TransferFunction sum =
      dsp::parallel(TransferFunction(prop, Poly{1.0}), TransferFunction(integ, Poly{1.0, -1.0}));
  return dsp::series(sum, TransferFunction(1.0 / d.shaft_inertia_kgm2));
}

SampledPlant::SampledPlant(const CompensationDesign& d, double initial_speed_radps)
    : g_(speed_plant(d)), omega0_(initial_speed_radps), speed_(initial_speed_radps) {}

ContinuousPlant::ContinuousPlant(double inertia_kgm2, double viscous_friction_nms,
                                 double max_substep_s, double initial_speed_radps,
                                 double initial_torque_nm)
    : inertia_(inertia_kgm2),
      friction_(viscous_friction_nms),
      max_substep_(max_substep_s),
      speed_(initial_speed_radps),
      torque_(initial_torque_nm) {
  if (!std::isfinite(inertia_kgm2) || inertia_kgm2 <= 0.0) {
    throw ParameterError("invalid shaft inertia " + std::to_string(inertia_kgm2) +
                         " kg m^2: expected a finite number > 0");
  }
  if (!std::isfinite(viscous_friction_nms) || viscous_friction_nms < 0.0) {
    throw ParameterError("invalid viscous friction " + std::to_string(viscous_friction_nms) +
                         " N m s: expected a finite number >= 0");
  }
  if (!std::isfinite(max_substep_s) || max_substep_s <= 0.0) {
    throw ParameterError("invalid sub-step " + std::to_string(max_substep_s) +
                         " s: expected a finite number > 0");
  }
}

bool ContinuousPlant::schedule(double apply_time_s, double torque_nm) noexcept {
  if (count_ == kMaxPending) return false;
  std::size_t i = count_;
  // Insert after every command due no later: equal times keep their arrival order.
  while (i > 0 && queue_[i - 1].time > apply_time_s) {
    queue_[i] = queue_[i - 1];
    --i;
  }
  queue_[i] = {apply_time_s, torque_nm};
  ++count_;
  apply_due();
  return true;
}

void ContinuousPlant::drop_after(double time_s) noexcept {
  while (count_ > 0 && queue_[count_ - 1].time > time_s) --count_;  // sorted by time
}

void ContinuousPlant::apply_due() noexcept {
  std::size_t n = 0;
  while (n < count_ && queue_[n].time <= time_) {
    torque_ = queue_[n].torque;
    last_apply_ = queue_[n].time;
    ++n;
  }
  if (n == 0) return;
  for (std::size_t i = n; i < count_; ++i) queue_[i - n] = queue_[i];
  count_ -= n;
}

void ContinuousPlant::integrate(double dt) noexcept {
  if (friction_ == 0.0) {
    speed_ += torque_ / inertia_ * dt;
  } else {
    // Closed form of J w' = tau - b w over dt with tau constant.
    const double w_inf = torque_ / friction_;
    speed_ = w_inf + (speed_ - w_inf) * std::exp(-friction_ / inertia_ * dt);
  }
  ++substeps_;
}

void ContinuousPlant::advance_to(double time_s) noexcept {
  while (time_ < time_s) {
    double next = std::min(time_s, time_ + max_substep_);
    if (count_ > 0 && queue_[0].time < next) next = queue_[0].time;
    integrate(next - time_);
    time_ = next;
    apply_due();
  }
}

}  // namespace wtsim::model
