#include "wtsim/control/protection.hpp"

#include <algorithm>
#include <cmath>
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
    case FaultCause::kHeartbeatLost:
      return "heartbeat_lost";
    case FaultCause::kDriveLost:
      return "drive_lost";
    case FaultCause::kTurbineController:
      return "turbine_controller";
  }
  return "unknown";
}

std::optional<FaultCause> parse_fault_cause(std::string_view name) {
  for (FaultCause c : kAllFaultCauses) {
    if (to_string(c) == name) return c;
  }
  return std::nullopt;
}

std::string_view to_string(ProtectionPhase p) {
  switch (p) {
    case ProtectionPhase::kRunning:
      return "running";
    case ProtectionPhase::kRamping:
      return "ramping";
    case ProtectionPhase::kStopped:
      return "stopped";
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

Protection::Protection(const ProtectionConfig& c, double period_s, double shaft_inertia_kgm2)
    : c_(c), period_s_(period_s), inv_inertia_(1.0 / shaft_inertia_kgm2) {
  validate(c);
}

void Protection::reset(double speed_radps) noexcept {
  held_ = model::FeedbackMsg{};
  held_.speed_radps = speed_radps;
  clear_counters();
  have_sent_ = false;
}

void Protection::clear_counters() noexcept {
  missing_in_row_ = frozen_in_row_ = 0;
  limited_level_ = 0.0;
  frozen_expected_change_ = 0.0;
}

void Protection::raise(FaultCause cause, double t) noexcept {
  if (faulted()) return;  // the first cause is kept
  phase_ = ProtectionPhase::kRamping;
  fault_ = cause;
  fault_t_ = t;
  ramp_drive_ = have_sent_ ? sent_drive_ : 0.0;
  ramp_generator_ = have_sent_ ? sent_generator_ : 0.0;
  ramp_cycles_ = 0;
  ++stats_.faults;
}

bool Protection::clear_fault() noexcept {
  if (!faulted()) return false;
  phase_ = ProtectionPhase::kRunning;
  fault_ = FaultCause::kNone;
  clear_counters();
  ++stats_.resets;
  return true;
}

bool Protection::check_feedback(const model::FeedbackMsg& fb, bool fresh, double t) noexcept {
  const bool valid = fresh && std::isfinite(fb.speed_radps) && std::isfinite(fb.applied_torque_nm);
  if (fresh && !valid) ++stats_.feedback_invalid;
  if (valid) {
    if (fb.speed_radps == held_.speed_radps) {
      ++frozen_in_row_;
      frozen_expected_change_ += std::abs(fb.applied_torque_nm) * period_s_ * inv_inertia_;
    } else {
      frozen_in_row_ = 0;
      frozen_expected_change_ = 0.0;
    }
    held_ = fb;
    missing_in_row_ = 0;
  } else {
    ++missing_in_row_;
    ++stats_.feedback_held;
  }
  if (missing_in_row_ >= c_.max_missing_feedback) raise(FaultCause::kFeedbackMissing, t);
  if (valid && (fb.status & model::kStatusFault)) raise(FaultCause::kDriveFault, t);
  if (valid && (fb.status & model::kStatusCommandRefused)) raise(FaultCause::kCommandRefused, t);
  if (c_.speed_trips) {
    if (held_.speed_radps > c_.overspeed_radps) raise(FaultCause::kOverspeed, t);
    if (held_.speed_radps < c_.underspeed_radps) raise(FaultCause::kUnderspeed, t);
  }
  if (c_.frozen_sensor_cycles > 0 && frozen_in_row_ >= c_.frozen_sensor_cycles &&
      frozen_expected_change_ >= c_.frozen_min_change_radps) {
    raise(FaultCause::kSensorFrozen, t);
  }
  return valid;
}

model::CommandMsg Protection::limit(double drive_nm, double generator_nm, double t,
                                    bool* limited) noexcept {
  double d = std::clamp(drive_nm, -c_.torque_limit_nm, c_.torque_limit_nm);
  double g = std::clamp(generator_nm, -c_.torque_limit_nm, c_.torque_limit_nm);
  if (have_sent_) {
    const double step = c_.torque_rate_limit_nmps * period_s_;
    d = std::clamp(d, sent_drive_ - step, sent_drive_ + step);
    g = std::clamp(g, sent_generator_ - step, sent_generator_ + step);
  }
  // A leaky count: +1 for a limited cycle, -1/2 for one that is not.
  *limited = d != drive_nm || g != generator_nm;
  if (*limited) {
    ++stats_.limited_cycles;
    limited_level_ += 1.0;
  } else {
    limited_level_ = std::max(0.0, limited_level_ - 0.5);
  }
  sent_drive_ = d;
  sent_generator_ = g;
  have_sent_ = true;
  // Limited too long: this command goes out, the ramp starts from it in the next cycle.
  if (c_.max_saturated_cycles > 0 && limited_level_ >= c_.max_saturated_cycles) {
    raise(FaultCause::kTorqueSaturated, t);
  }
  return {d, g, model::kControlEnable};
}

model::CommandMsg Protection::ramp_down() noexcept {
  // Linear from the torques sent before the fault to zero over fault_ramp_s; then disabled.
  ++ramp_cycles_;
  const double ramp = c_.fault_ramp_s;
  const double x = ramp > 0.0 ? 1.0 - ramp_cycles_ * period_s_ / ramp : 0.0;
  model::CommandMsg m{0.0, 0.0, 0};
  if (x > 1e-9) {
    m = {ramp_drive_ * x, ramp_generator_ * x, model::kControlEnable};
  } else {
    phase_ = ProtectionPhase::kStopped;
  }
  sent_drive_ = m.drive_torque_nm;
  sent_generator_ = m.generator_torque_nm;
  have_sent_ = true;
  return m;
}

}  // namespace wtsim::control
