#include "wtsim/control/controller_core.hpp"

#include "wtsim/control/telemetry.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace wtsim::control {

ControllerCore::ControllerCore(const ControllerConfig& c, const model::Turbine* turbine,
                               const model::Wind* wind, model::TurbineController* external)
    : c_(c),
      turbine_(turbine),
      wind_(wind),
      strategy_(c.strategy, c.design),
      protection_(c.protection, c.design.period_s, c.design.shaft_inertia_kgm2),
      tuning_(c.tuning, c.excitation, c.design),
      late_tolerance_s_(0.25 * c.design.period_s) {
  if (c.input == ControllerConfig::Input::kWind && (turbine == nullptr || wind == nullptr)) {
    throw std::invalid_argument("the wind input needs a turbine and a wind model");
  }
  if (c.input == ControllerConfig::Input::kWind &&
      (external != nullptr || turbine->params().controlled())) {
    control_.emplace(*turbine, external);
  }
}

double ControllerCore::delta_torque(double t, double speed_radps) const noexcept {
  if (c_.input == ControllerConfig::Input::kTorqueSine) {
    return c_.sine_offset_nm +
           c_.sine_amplitude_nm * std::sin(2.0 * std::numbers::pi * c_.sine_frequency_hz * t);
  }
  if (control_) {
    return turbine_->aero_torque_bench(wind_->speed(t), speed_radps, control_->pitch_deg()) -
           turbine_->bench_torque(control_->torque_demand_nm());
  }
  return turbine_->delta_torque(wind_->speed(t), speed_radps, t);
}

void ControllerCore::reset(double t0, double speed0) noexcept {
  if (control_) {
    // The turbine's controller starts in the steady state at the first wind: its pitch there,
    // the torque its law gives at the start speed.
    const double v = wind_->speed(t0);
    const model::TurbineSteadyState ss = model::steady_state(*turbine_, v);
    if (!control_->start(t0, c_.design.period_s, speed0, v, ss.pitch_deg, ss.generator_torque_nm)) {
      protection_.raise(FaultCause::kTurbineController, t0);
    }
  }
  const double dt = delta_torque(t0, speed0);
  tuning_.reset();
  // The design the run starts with: the configured one, or the identification window's.
  if (!(strategy_.design() == tuning_.initial())) strategy_.redesign(tuning_.initial(), dt);
  strategy_.reset(dt, speed0);
  protection_.reset(speed0);
  last_u_ = strategy_.steady_state(dt).command_nm;
  offset_ = offset_step_ = 0.0;
  timing_count_ = timing_next_ = 0;
  late_ = false;
}

void ControllerCore::cycle_timing(double sampled_s) noexcept {
  if (!std::isfinite(sampled_s)) return;
  timing_[timing_next_] = sampled_s;
  timing_next_ = (timing_next_ + 1) % kTimingWindow;
  timing_count_ = std::min(timing_count_ + 1, kTimingWindow);
  // The usual: the median of the window (this cycle's included), on a copy (no allocation).
  std::array<double, kTimingWindow> v = timing_;
  const auto end = v.begin() + static_cast<std::ptrdiff_t>(timing_count_);
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(timing_count_ / 2);
  std::nth_element(v.begin(), mid, end);
  late_ = std::abs(sampled_s - *mid) > late_tolerance_s_;
}

bool ControllerCore::reset_fault(double t) noexcept {
  if (!protection_.clear_fault()) return false;
  // The steady state at the present operating point: no history from before the fault (a NaN
  // in a filter state included) reaches the next command.
  const double w = protection_.held().speed_radps;
  const double dt = delta_torque(t, w);
  strategy_.reset(dt, w);
  last_u_ = strategy_.steady_state(dt).command_nm;
  offset_ = offset_step_ = 0.0;
  reset_pending_ = true;
  return true;
}

model::CommandMsg ControllerCore::step(const model::FeedbackMsg& fb, bool fresh, double t,
                                       ControlRecord& rec) noexcept {
  rec.flags = late_ ? kRecordLate : 0;
  late_ = false;
  if (!protection_.check_feedback(fb, fresh, t)) rec.flags |= kRecordFeedbackHeld;
  const model::FeedbackMsg& good = protection_.held();
  const double w = good.speed_radps;
  rec.time_s = t;
  rec.speed_radps = w;
  rec.applied_torque_nm = good.applied_torque_nm;
  double generator = 0.0;
  if (c_.input == ControllerConfig::Input::kTorqueSine) {
    rec.wind_mps = 0.0;
    rec.aero_torque_nm = delta_torque(t, w);
  } else {
    rec.wind_mps = wind_->speed(t);
    if (control_) {
      // The turbine's controller at t_k: the generator torque in effect (the measured one, or
      // its last demand), then the blades' pitch now and this cycle's demand.
      const double in_effect = c_.generator_measured
                                   ? good.generator_torque_nm * turbine_->params().capacity_scale
                                   : control_->torque_demand_nm();
      if (!control_->step(t, w, rec.wind_mps, in_effect)) {
        protection_.raise(FaultCause::kTurbineController, t);
      }
      rec.pitch_deg = control_->pitch_deg();
      rec.aero_torque_nm = turbine_->aero_torque_bench(rec.wind_mps, w, rec.pitch_deg);
      generator = c_.generator_measured ? good.generator_torque_nm
                                        : turbine_->bench_torque(control_->torque_demand_nm());
    } else {
      rec.pitch_deg = turbine_->params().pitch_deg;
      rec.aero_torque_nm = turbine_->aero_torque_bench(rec.wind_mps, w);
      generator =
          c_.generator_measured ? good.generator_torque_nm : turbine_->generator_torque_bench(w, t);
    }
  }
  rec.delta_torque_nm = rec.aero_torque_nm - generator;
  model::CommandMsg cmd;
  bool sent = false;
  if (!protection_.faulted()) {
    double u = 0.0;
    if (const model::CompensationDesign* next = tuning_.due(t); next != nullptr) {
      const bool switched = strategy_.redesign(*next, rec.delta_torque_nm);
      tuning_.switched(t, switched);
      u = strategy_.step(rec.delta_torque_nm, w);
      if (switched && std::isfinite(u)) {
        // Bumpless: from the last command, the offset ramps to zero over switch_ramp_s, and no
        // faster than half the rate limit.
        rec.flags |= kRecordRedesigned;
        offset_ = last_u_ - u;
        const double period = c_.design.period_s;
        offset_step_ = std::abs(offset_) * period / std::max(c_.tuning.switch_ramp_s, period);
        offset_step_ = std::min(offset_step_, 0.5 * c_.protection.torque_rate_limit_nmps * period);
      }
    } else {
      u = strategy_.step(rec.delta_torque_nm, w);
    }
    u += offset_;
    offset_ = offset_ > 0.0 ? std::max(0.0, offset_ - offset_step_)
                            : std::min(0.0, offset_ + offset_step_);
    last_u_ = u;
    if (tuning_.excitation_signal().active(t)) rec.flags |= kRecordExcited;
    u += tuning_.excitation(t);
    rec.accel_radps2 = strategy_.acceleration();
    const double drive = u + generator;
    if (!std::isfinite(rec.wind_mps) || !std::isfinite(rec.aero_torque_nm) ||
        !std::isfinite(generator) || !std::isfinite(u) || !std::isfinite(rec.accel_radps2) ||
        !std::isfinite(drive)) {
      protection_.raise(FaultCause::kNonFinite, t);  // never sent
    } else {
      bool limited = false;
      cmd = protection_.limit(drive, generator, t, &limited);
      if (limited) rec.flags |= kRecordLimited;
      sent = true;
    }
  }
  if (!sent) cmd = protection_.ramp_down();
  if (protection_.faulted()) rec.flags |= kRecordFaulted;
  rec.fault = protection_.fault();
  rec.drive_torque_nm = cmd.drive_torque_nm;
  rec.generator_torque_nm = cmd.generator_torque_nm;
  rec.command_nm = cmd.drive_torque_nm - cmd.generator_torque_nm;
  tuning_.observe(cycle_sample(rec));
  if (reset_pending_) {
    cmd.control |= model::kControlResetFault;
    reset_pending_ = false;
  }
  return cmd;
}

}  // namespace wtsim::control
