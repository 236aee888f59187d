#include "wtsim/control/controller_core.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace wtsim::control {

ControllerCore::ControllerCore(const ControllerConfig& c, const model::Turbine* turbine,
                               const model::Wind* wind)
    : c_(c), turbine_(turbine), wind_(wind), strategy_(c.strategy, c.design) {
  if (c.input == ControllerConfig::Input::kWind && (turbine == nullptr || wind == nullptr)) {
    throw std::invalid_argument("the wind input needs a turbine and a wind model");
  }
}

double ControllerCore::delta_torque(double t, double speed_radps) const noexcept {
  if (c_.input == ControllerConfig::Input::kTorqueSine) {
    return c_.sine_amplitude_nm * std::sin(2.0 * std::numbers::pi * c_.sine_frequency_hz * t);
  }
  return turbine_->delta_torque(wind_->speed(t), speed_radps, t);
}

void ControllerCore::reset(double t0, double speed0) noexcept {
  strategy_.reset(delta_torque(t0, speed0), speed0);
}

can::CommandMsg ControllerCore::step(const can::FeedbackMsg& fb, double t,
                                     ControlRecord& rec) noexcept {
  rec.time_s = t;
  rec.speed_radps = fb.speed_radps;
  rec.applied_torque_nm = fb.applied_torque_nm;
  if (c_.input == ControllerConfig::Input::kTorqueSine) {
    rec.wind_mps = 0.0;
    rec.aero_torque_nm = delta_torque(t, fb.speed_radps);
    rec.generator_torque_nm = 0.0;
  } else {
    rec.wind_mps = wind_->speed(t);
    rec.aero_torque_nm = turbine_->aero_torque_bench(rec.wind_mps, fb.speed_radps);
    rec.generator_torque_nm = turbine_->generator_torque_bench(fb.speed_radps, t);
  }
  rec.delta_torque_nm = rec.aero_torque_nm - rec.generator_torque_nm;
  rec.command_nm = strategy_.step(rec.delta_torque_nm, fb.speed_radps);
  rec.accel_radps2 = strategy_.acceleration();
  rec.drive_torque_nm = rec.command_nm + rec.generator_torque_nm;
  return {rec.drive_torque_nm, rec.generator_torque_nm, can::kControlEnable, fb.counter};
}

}  // namespace wtsim::control
