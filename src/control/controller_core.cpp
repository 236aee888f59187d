#include "wtsim/control/controller_core.hpp"

#include "wtsim/control/telemetry.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace wtsim::control {

std::string_view to_string(ControllerConfig::Preview p) {
  return p == ControllerConfig::Preview::kWind ? "wind" : "none";
}

std::optional<ControllerConfig::Preview> parse_preview(std::string_view name) {
  if (name == "none") return ControllerConfig::Preview::kNone;
  if (name == "wind") return ControllerConfig::Preview::kWind;
  return std::nullopt;
}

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
  if (c.preview == ControllerConfig::Preview::kWind) {
    if (c.input != ControllerConfig::Input::kWind) {
      throw std::invalid_argument("compensation.preview: wind needs input.type wind");
    }
    if (control_) {
      throw std::invalid_argument(
          "compensation.preview: wind needs a turbine without its own controller (the pitch "
          "loop's response over the command delay is not predicted)");
    }
  }
}

void ControllerCore::fill_in_flight(double u) noexcept {
  sent_.fill(u);
  sent_next_ = 0;
}

void ControllerCore::push_in_flight(double u) noexcept {
  sent_[sent_next_] = u;
  sent_next_ = (sent_next_ + 1) % kInFlight;
}

ControllerCore::PreviewResult ControllerCore::preview(
    double t, double speed_radps, const double* measured_generator_nm) const noexcept {
  const model::CompensationDesign& d = strategy_.design();
  const double period = d.period_s;
  const auto k0 = static_cast<std::size_t>(d.delay_cycles);
  const double lambda = d.delay_fraction;
  PreviewResult r;
  r.start_s = t + d.delay_s();
  // eq. 5 over [t_k, t_k + tau]: u_{k-k0-1} for lambda0 T, then u_{k-k0} ... u_{k-1}, T each.
  double impulse = lambda * in_flight(k0);  // u_{k-k0-1}
  for (std::size_t age = 0; age < k0; ++age) impulse += in_flight(age);
  const double inv_js = 1.0 / d.shaft_inertia_kgm2;
  r.speed_start_radps = speed_radps + period * inv_js * impulse;
  r.accel_radps2 = in_flight(0) * inv_js;
  // 3-point Gauss-Legendre on [0, T]: nodes T/2 (1 + x_i), weights w_i/2.
  static constexpr double kX = 0.7745966692414834;  // sqrt(3/5)
  static constexpr std::array<double, 3> kNodes{-kX, 0.0, kX};
  static constexpr std::array<double, 3> kWeights{5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};
  for (std::size_t i = 0; i < kNodes.size(); ++i) {
    const double s = 0.5 * period * (1.0 + kNodes[i]);
    const double ts = r.start_s + s;
    const double w = r.speed_start_radps + s * r.accel_radps2;
    r.aero_torque_nm += kWeights[i] * turbine_->aero_torque_bench(wind_->speed(ts), w);
    r.generator_torque_nm +=
        kWeights[i] * (measured_generator_nm != nullptr ? *measured_generator_nm
                                                        : turbine_->generator_torque_bench(w, ts));
  }
  r.delta_torque_nm = r.aero_torque_nm - r.generator_torque_nm;
  return r;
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
  fill_in_flight(last_u_);  // the plant has held the steady state's command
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
  fill_in_flight(last_u_);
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
    } else if (c_.preview == ControllerConfig::Preview::kWind) {
      // Delta T over the interval in which this cycle's command acts (preview()).
      rec.pitch_deg = turbine_->params().pitch_deg;
      const PreviewResult p =
          preview(t, w, c_.generator_measured ? &good.generator_torque_nm : nullptr);
      rec.aero_torque_nm = p.aero_torque_nm;
      generator = p.generator_torque_nm;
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
  // The net torque the shaft will see from this command: with the generator's own controller,
  // the drive's against the generator torque it reported (the one the drive's was set against).
  push_in_flight(c_.generator_measured ? cmd.drive_torque_nm - good.generator_torque_nm
                                       : rec.command_nm);
  tuning_.observe(cycle_sample(rec));
  if (reset_pending_) {
    cmd.control |= model::kControlResetFault;
    reset_pending_ = false;
  }
  return cmd;
}

}  // namespace wtsim::control
