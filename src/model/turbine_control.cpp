#include "wtsim/model/turbine_control.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "wtsim/model/baseline_controller.hpp"

namespace wtsim::model {
namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
}  // namespace

TurbineControl::TurbineControl(const Turbine& turbine, TurbineController* external)
    : turbine_(turbine),
      actuator_(turbine.params().pitch_actuator, turbine.params().pitch_deg),
      pitch_demand_deg_(actuator_.pitch_deg()) {
  if (external != nullptr) {
    controller_ = external;
  } else if (turbine.params().discon) {
    throw std::invalid_argument("the turbine's DISCON controller " +
                                turbine.params().discon->library +
                                " is not loaded (discon::make_controller)");
  } else if (turbine.params().controlled()) {
    own_ = std::make_unique<BaselineController>(turbine.params().baseline);
    controller_ = own_.get();
  }
}

ControllerInputs TurbineControl::inputs(double t, double speed, double wind,
                                        double torque) const noexcept {
  const TurbineParams& p = turbine_.params();
  ControllerInputs in;
  in.time_s = t;
  in.step_s = step_s_;
  in.pitch_rad = actuator_.pitch_deg() * kDeg;
  in.generator_speed_radps = speed;
  in.rotor_speed_radps = speed / p.gearbox_ratio;
  in.wind_mps = wind;
  in.generator_torque_nm = torque;
  in.electrical_power_w = p.generator_efficiency * torque * speed;
  return in;
}

bool TurbineControl::take(bool ok, const ControllerDemands& d) noexcept {
  non_finite_ = ok && (!std::isfinite(d.generator_torque_nm) || !std::isfinite(d.pitch_rad));
  if (!ok || non_finite_) return false;
  torque_demand_nm_ = d.generator_torque_nm;
  pitch_demand_deg_ = d.pitch_rad / kDeg;
  return true;
}

bool TurbineControl::start(double t, double step_s, double generator_speed_radps, double wind_mps,
                           double pitch_deg, double generator_torque_nm) {
  actuator_.reset(pitch_deg);
  pitch_demand_deg_ = actuator_.pitch_deg();
  torque_demand_nm_ = generator_torque_nm;
  last_time_ = t;
  step_s_ = step_s;
  if (controller_ == nullptr || (started_ && !controller_->restartable())) return true;
  started_ = true;
  ControllerDemands d;
  const bool ok =
      controller_->start(inputs(t, generator_speed_radps, wind_mps, generator_torque_nm), d);
  return take(ok, d);
}

bool TurbineControl::step(double t, double generator_speed_radps, double wind_mps,
                          double generator_torque_nm) noexcept {
  if (controller_ == nullptr) return true;
  if (t > last_time_) actuator_.advance(pitch_demand_deg_, t - last_time_);
  last_time_ = t;
  ControllerDemands d;
  const bool ok =
      controller_->step(inputs(t, generator_speed_radps, wind_mps, generator_torque_nm), d);
  return take(ok, d);
}

std::string_view TurbineControl::message() const noexcept {
  if (controller_ == nullptr) return {};
  if (non_finite_) return "the controller's demands are not finite numbers";
  return controller_->message();
}

TurbineSteadyState steady_state(const Turbine& turbine, double wind_mps) {
  const TurbineParams& p = turbine.params();
  TurbineSteadyState op;
  if (p.generator.kind != GeneratorLaw::Kind::kBaseline) {
    op.speed_radps = turbine.optimal_shaft_speed(wind_mps);
    op.pitch_deg = p.pitch_deg;
    op.generator_torque_nm = turbine.generator_torque_bench(op.speed_radps, 0.0) * p.capacity_scale;
    return op;
  }
  const BaselineController& law = *turbine.baseline_law();
  const double n_s = p.capacity_scale;
  const double min_pitch = std::max(p.baseline.pitch.min_deg, p.pitch_actuator.min_deg);
  const double max_pitch = std::min(p.baseline.pitch.max_deg, p.pitch_actuator.max_deg);
  const double w_ref = p.baseline.pitch.reference_speed_radps;
  // Aerodynamic minus generator torque on the bench at speed w, min pitch, below rated.
  auto surplus = [&](double w) {
    return turbine.aero_torque_bench(wind_mps, w, min_pitch) - law.torque_law(w, 0.0) / n_s;
  };
  auto bisect = [](auto f, double lo, double hi) {  // f(lo) > 0 > f(hi)
    for (int i = 0; i < 200 && hi - lo > 1e-12 * std::max(1.0, std::abs(hi)); ++i) {
      const double mid = 0.5 * (lo + hi);
      (f(mid) > 0.0 ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  };
  if (surplus(w_ref) >= 0.0) {  // region 3: the pitch loop holds w_ref
    const double torque =
        std::min(p.baseline.torque.rated_power_w / w_ref, p.baseline.torque.max_torque_nm);
    auto pitch_surplus = [&](double beta) {
      return turbine.aero_torque_bench(wind_mps, w_ref, beta) - torque / n_s;
    };
    op.speed_radps = w_ref;
    op.generator_torque_nm = torque;
    op.pitch_deg =
        pitch_surplus(max_pitch) >= 0.0 ? max_pitch : bisect(pitch_surplus, min_pitch, max_pitch);
    return op;
  }
  // Below rated: from w_ref down to where the surplus turns positive, then the crossing.
  const double dw = 0.01 * w_ref;
  double hi = w_ref;
  double lo = hi - dw;
  while (lo > 0.0 && surplus(lo) <= 0.0) {
    hi = lo;
    lo -= dw;
  }
  op.pitch_deg = min_pitch;
  if (lo <= 0.0) return op;  // below cut-in: the rotor at rest
  op.speed_radps = bisect(surplus, lo, hi);
  op.generator_torque_nm = law.torque_law(op.speed_radps, 0.0);
  return op;
}

}  // namespace wtsim::model
