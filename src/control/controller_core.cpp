#include "wtsim/control/controller_core.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace wtsim::control {

std::string_view to_string(FaultCause c) {
  switch (c) {
    case FaultCause::kNone:
      return "none";
    case FaultCause::kFeedbackMissing:
      return "feedback_missing";
    case FaultCause::kDriveFault:
      return "drive_fault";
    case FaultCause::kCommandRefused:
      return "command_refused";
    case FaultCause::kOverspeed:
      return "overspeed";
    case FaultCause::kUnderspeed:
      return "underspeed";
    case FaultCause::kSensorFrozen:
      return "sensor_frozen";
    case FaultCause::kNonFinite:
      return "non_finite";
    case FaultCause::kTorqueSaturated:
      return "torque_saturated";
    case FaultCause::kOverruns:
      return "overruns";
    case FaultCause::kStopRequested:
      return "stop_requested";
  }
  return "unknown";
}

void validate(const ProtectionConfig& c) {
  auto need = [](bool ok, const char* field, const std::string& expected) {
    if (!ok)
      throw std::invalid_argument(std::string("protection.") + field + ": expected " + expected);
  };
  need(std::isfinite(c.torque_limit_nm) && c.torque_limit_nm > 0.0, "torque_limit_nm",
       "a finite number > 0");
  need(c.torque_rate_limit_nmps > 0.0, "torque_rate_limit_nmps", "a number > 0");
  need(c.max_saturated_cycles >= 0, "max_saturated_cycles", "an integer >= 0");
  need(std::isfinite(c.overspeed_radps) && std::isfinite(c.underspeed_radps) &&
           c.underspeed_radps < c.overspeed_radps,
       "underspeed_radps", "finite speeds with underspeed_radps < overspeed_radps");
  need(c.max_missing_feedback >= 1, "max_missing_feedback", "an integer >= 1");
  need(c.frozen_sensor_cycles >= 0, "frozen_sensor_cycles", "an integer >= 0");
  need(std::isfinite(c.frozen_min_change_radps) && c.frozen_min_change_radps >= 0.0,
       "frozen_min_change_radps", "a finite number >= 0");
  need(std::isfinite(c.fault_ramp_s) && c.fault_ramp_s >= 0.0, "fault_ramp_s",
       "a finite number >= 0");
}

ControllerCore::ControllerCore(const ControllerConfig& c, const model::Turbine* turbine,
                               const model::Wind* wind)
    : c_(c), turbine_(turbine), wind_(wind), strategy_(c.strategy, c.design) {
  if (c.input == ControllerConfig::Input::kWind && (turbine == nullptr || wind == nullptr)) {
    throw std::invalid_argument("the wind input needs a turbine and a wind model");
  }
  validate(c.protection);
}

double ControllerCore::delta_torque(double t, double speed_radps) const noexcept {
  if (c_.input == ControllerConfig::Input::kTorqueSine) {
    return c_.sine_amplitude_nm * std::sin(2.0 * std::numbers::pi * c_.sine_frequency_hz * t);
  }
  return turbine_->delta_torque(wind_->speed(t), speed_radps, t);
}

void ControllerCore::reset(double t0, double speed0) noexcept {
  strategy_.reset(delta_torque(t0, speed0), speed0);
  good_ = can::FeedbackMsg{};
  good_.speed_radps = speed0;
  clear_counters();
  have_sent_ = false;
}

void ControllerCore::clear_counters() noexcept {
  missing_in_row_ = frozen_in_row_ = 0;
  limited_level_ = 0.0;
  frozen_expected_change_ = 0.0;
}

void ControllerCore::raise_fault(FaultCause cause, double t) noexcept {
  if (faulted()) return;  // the first cause is kept
  fault_ = cause;
  fault_t_ = t;
  ramp_drive_ = have_sent_ ? sent_drive_ : 0.0;
  ramp_generator_ = have_sent_ ? sent_generator_ : 0.0;
  ramp_cycles_ = 0;
  stopped_ = false;
  ++pstats_.faults;
}

bool ControllerCore::reset_fault(double t) noexcept {
  if (!faulted()) return false;
  fault_ = FaultCause::kNone;
  stopped_ = false;
  // The steady state at the present operating point: no history from before the fault (a NaN
  // in a filter state included) reaches the next command.
  strategy_.reset(delta_torque(t, good_.speed_radps), good_.speed_radps);
  clear_counters();
  reset_pending_ = true;
  ++pstats_.resets;
  return true;
}

bool ControllerCore::check_feedback(const can::FeedbackMsg& fb, bool fresh, double t) noexcept {
  const ProtectionConfig& p = c_.protection;
  const bool valid = fresh && std::isfinite(fb.speed_radps) && std::isfinite(fb.applied_torque_nm);
  if (fresh && !valid) ++pstats_.feedback_invalid;
  if (valid) {
    if (fb.speed_radps == good_.speed_radps) {
      ++frozen_in_row_;
      frozen_expected_change_ +=
          std::abs(fb.applied_torque_nm) * c_.design.period_s / c_.design.shaft_inertia_kgm2;
    } else {
      frozen_in_row_ = 0;
      frozen_expected_change_ = 0.0;
    }
    good_ = fb;
    missing_in_row_ = 0;
  } else {
    ++missing_in_row_;
    ++pstats_.feedback_held;
  }
  if (missing_in_row_ >= p.max_missing_feedback) raise_fault(FaultCause::kFeedbackMissing, t);
  if (valid && (fb.status & can::kStatusFault)) raise_fault(FaultCause::kDriveFault, t);
  if (valid && (fb.status & can::kStatusCommandRefused))
    raise_fault(FaultCause::kCommandRefused, t);
  if (good_.speed_radps > p.overspeed_radps) raise_fault(FaultCause::kOverspeed, t);
  if (good_.speed_radps < p.underspeed_radps) raise_fault(FaultCause::kUnderspeed, t);
  if (p.frozen_sensor_cycles > 0 && frozen_in_row_ >= p.frozen_sensor_cycles &&
      frozen_expected_change_ >= p.frozen_min_change_radps) {
    raise_fault(FaultCause::kSensorFrozen, t);
  }
  return valid;
}

can::CommandMsg ControllerCore::limit(double drive, double generator, ControlRecord& rec) noexcept {
  const ProtectionConfig& p = c_.protection;
  double d = std::clamp(drive, -p.torque_limit_nm, p.torque_limit_nm);
  double g = std::clamp(generator, -p.torque_limit_nm, p.torque_limit_nm);
  if (have_sent_) {
    const double step = p.torque_rate_limit_nmps * c_.design.period_s;
    d = std::clamp(d, sent_drive_ - step, sent_drive_ + step);
    g = std::clamp(g, sent_generator_ - step, sent_generator_ + step);
  }
  // A leaky count: +1 for a limited cycle, -1/2 for one that is not.
  if (d != drive || g != generator) {
    ++pstats_.limited_cycles;
    rec.flags |= kRecordLimited;
    limited_level_ += 1.0;
  } else {
    limited_level_ = std::max(0.0, limited_level_ - 0.5);
  }
  sent_drive_ = d;
  sent_generator_ = g;
  have_sent_ = true;
  return {d, g, can::kControlEnable, 0};
}

can::CommandMsg ControllerCore::ramp_down() noexcept {
  // Linear from the torques sent before the fault to zero over fault_ramp_s; then disabled.
  const double ramp = c_.protection.fault_ramp_s;
  ++ramp_cycles_;
  const double x = ramp > 0.0 ? 1.0 - ramp_cycles_ * c_.design.period_s / ramp : 0.0;
  can::CommandMsg m{0.0, 0.0, 0, 0};
  if (x > 1e-9) {
    m = {ramp_drive_ * x, ramp_generator_ * x, can::kControlEnable, 0};
  } else {
    stopped_ = true;
  }
  sent_drive_ = m.drive_torque_nm;
  sent_generator_ = m.generator_torque_nm;
  have_sent_ = true;
  return m;
}

can::CommandMsg ControllerCore::step(const can::FeedbackMsg& fb, bool fresh, double t,
                                     ControlRecord& rec) noexcept {
  rec.flags = 0;
  if (!check_feedback(fb, fresh, t)) rec.flags |= kRecordFeedbackHeld;
  const double w = good_.speed_radps;
  rec.time_s = t;
  rec.speed_radps = w;
  rec.applied_torque_nm = good_.applied_torque_nm;
  double generator = 0.0;
  if (c_.input == ControllerConfig::Input::kTorqueSine) {
    rec.wind_mps = 0.0;
    rec.aero_torque_nm = delta_torque(t, w);
  } else {
    rec.wind_mps = wind_->speed(t);
    rec.aero_torque_nm = turbine_->aero_torque_bench(rec.wind_mps, w);
    generator = turbine_->generator_torque_bench(w, t);
  }
  rec.delta_torque_nm = rec.aero_torque_nm - generator;
  can::CommandMsg cmd;
  bool running = false;
  if (!faulted()) {
    const double u = strategy_.step(rec.delta_torque_nm, w);
    rec.accel_radps2 = strategy_.acceleration();
    const double drive = u + generator;
    if (!std::isfinite(rec.wind_mps) || !std::isfinite(rec.aero_torque_nm) ||
        !std::isfinite(generator) || !std::isfinite(u) || !std::isfinite(rec.accel_radps2) ||
        !std::isfinite(drive)) {
      raise_fault(FaultCause::kNonFinite, t);
    } else {
      cmd = limit(drive, generator, rec);
      running = true;
    }
  }
  if (!running) cmd = ramp_down();
  // Limited too long: this command goes out, the ramp starts from it in the next cycle.
  const int max_limited = c_.protection.max_saturated_cycles;
  if (running && max_limited > 0 && limited_level_ >= max_limited) {
    raise_fault(FaultCause::kTorqueSaturated, t);
  }
  if (faulted()) rec.flags |= kRecordFaulted;
  rec.fault = fault_;
  rec.drive_torque_nm = cmd.drive_torque_nm;
  rec.generator_torque_nm = cmd.generator_torque_nm;
  rec.command_nm = cmd.drive_torque_nm - cmd.generator_torque_nm;
  if (reset_pending_) {
    cmd.control |= can::kControlResetFault;
    reset_pending_ = false;
  }
  cmd.counter = fb.counter;
  return cmd;
}

}  // namespace wtsim::control
