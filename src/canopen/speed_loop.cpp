#include "wtsim/canopen/speed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace wtsim::canopen {
namespace {

constexpr double kNsPerS = 1e9;

bool positive(double v) noexcept {
  return std::isfinite(v) && v > 0.0;
}

bool non_negative(double v) noexcept {
  return std::isfinite(v) && v >= 0.0;
}

// a + b for b > 0, saturated at the int64 range (a run that never ends must not wrap).
std::int64_t add_ns(std::int64_t a, std::int64_t b) noexcept {
  return b > std::numeric_limits<std::int64_t>::max() - a ? std::numeric_limits<std::int64_t>::max()
                                                          : a + b;
}

// Divides exactly where both are representable: 2'000'000'000 ns is 2.0 s, not 2.0000000000000004.
double seconds(std::int64_t ns) noexcept {
  return static_cast<double>(ns) / kNsPerS;
}

}  // namespace

// ---- VelocityProfile ----

void validate(const VelocityProfileConfig& c) {
  const std::string where = "velocity profile: ";
  if (!positive(c.acceleration_radps2))
    throw std::invalid_argument(where + "acceleration_radps2 (0x6083) must be finite and above 0");
  if (!positive(c.deceleration_radps2))
    throw std::invalid_argument(where + "deceleration_radps2 (0x6084) must be finite and above 0");
}

VelocityProfile::VelocityProfile(const VelocityProfileConfig& c) : limits_(c) {
  validate(c);
  reset(0.0);
}

void VelocityProfile::reset(double omega_now) noexcept {
  reference_ = std::isfinite(omega_now) ? omega_now : 0.0;
  target_ = reference_;
  plan();
}

bool VelocityProfile::set_target(double omega_target) noexcept {
  if (!std::isfinite(omega_target)) return false;
  target_ = omega_target;
  plan();
  return true;
}

bool VelocityProfile::set_limits(const VelocityProfileConfig& c) noexcept {
  if (!positive(c.acceleration_radps2) || !positive(c.deceleration_radps2)) return false;
  limits_ = c;
  plan();
  return true;
}

void VelocityProfile::plan() noexcept {
  const double w0 = reference_;
  const double wt = target_;
  const double a = limits_.acceleration_radps2;
  const double d = limits_.deceleration_radps2;
  start_ = w0;
  elapsed_ns_ = 0;
  if (wt == w0) {
    middle_ = wt;
    rate1_ = rate2_ = 0.0;
    t1_ = t_end_ = 0.0;
    done_ = true;
    return;
  }
  done_ = false;
  if ((w0 > 0.0 && wt < 0.0) || (w0 < 0.0 && wt > 0.0)) {
    // Reversal: ω0 → 0 at d in t1 = |ω0|/d, then 0 → ω_t at a in t2 = |ω_t|/a.
    middle_ = 0.0;
    rate1_ = w0 > 0.0 ? -d : d;
    t1_ = std::fabs(w0) / d;
    rate2_ = wt > 0.0 ? a : -a;
    t_end_ = t1_ + std::fabs(wt) / a;
  } else {
    // One piece: at d while |ω| falls (|ω_t| < |ω0|), at a while it grows; t1 = |ω_t − ω0|/r.
    const double r = std::fabs(wt) < std::fabs(w0) ? d : a;
    middle_ = wt;
    rate1_ = wt > w0 ? r : -r;
    t1_ = std::fabs(wt - w0) / r;
    rate2_ = 0.0;
    t_end_ = t1_;
  }
}

double VelocityProfile::evaluate() const noexcept {
  const double t = seconds(elapsed_ns_);
  if (t <= t1_) return start_ + rate1_ * t;  // ω0 + s1·r1·t
  return middle_ + rate2_ * (t - t1_);       // ω_m + s2·r2·(t − t1)
}

double VelocityProfile::step(std::int64_t dt_ns) noexcept {
  if (done_ || dt_ns <= 0) return reference_;
  elapsed_ns_ = add_ns(elapsed_ns_, dt_ns);
  if (seconds(elapsed_ns_) >= t_end_) {
    // t ≥ t1 + t2: on the target exactly (a step across the end lands on it).
    reference_ = target_;
    done_ = true;
  } else {
    reference_ = evaluate();
  }
  return reference_;
}

// ---- SpeedLoop ----

double speed_loop_stability_bound(double damping) noexcept {
  if (!positive(damping)) return 0.0;
  // |1 + s·dt| < 1 for s = ω_c(−ζ ± √(ζ² − 1)): x < 2ζ (ζ ≤ 1), x < 2(ζ − √(ζ² − 1)) written as
  // 2/(ζ + √(ζ² − 1)) (ζ > 1; no cancellation for large ζ).
  if (damping <= 1.0) return 2.0 * damping;
  return 2.0 / (damping + std::sqrt(damping * damping - 1.0));
}

double speed_loop_safe_bound(double damping) noexcept {
  return 0.25 * speed_loop_stability_bound(damping);
}

void validate(const SpeedLoopConfig& c) {
  const std::string where = "speed loop: ";
  if (!positive(c.inertia_kgm2))
    throw std::invalid_argument(where + "inertia_kgm2 must be finite and above 0");
  if (!positive(c.bandwidth_hz))
    throw std::invalid_argument(where + "bandwidth_hz must be finite and above 0");
  if (!positive(c.damping))
    throw std::invalid_argument(where + "damping must be finite and above 0");
  if (!non_negative(c.torque_limit_nm))
    throw std::invalid_argument(where + "torque_limit_nm must be finite and not negative");
  if (c.period_ns <= 0) throw std::invalid_argument(where + "period_ns must be above 0");
  const double x = 2.0 * std::numbers::pi * c.bandwidth_hz * seconds(c.period_ns);
  const double safe = speed_loop_safe_bound(c.damping);
  if (!(x <= safe)) {
    throw std::invalid_argument(
        where + "bandwidth_hz " + std::to_string(c.bandwidth_hz) + " with period_ns " +
        std::to_string(c.period_ns) + " gives omega_c*dt = " + std::to_string(x) +
        ", above the safe bound " + std::to_string(safe) + " (a quarter of the stability bound " +
        std::to_string(speed_loop_stability_bound(c.damping)) + " at damping " +
        std::to_string(c.damping) + "): lower bandwidth_hz or period_ns");
  }
}

SpeedLoop::SpeedLoop(const SpeedLoopConfig& c) {
  configure(c);
}

void SpeedLoop::configure(const SpeedLoopConfig& c) {
  validate(c);
  config_ = c;
  const double wc = 2.0 * std::numbers::pi * c.bandwidth_hz;  // ω_c = 2π·f_bw
  kp_ = 2.0 * c.damping * wc * c.inertia_kgm2;                // Kp = 2ζ·ω_c·J
  ki_ = wc * wc * c.inertia_kgm2;                             // Ki = ω_c²·J
  period_s_ = seconds(c.period_ns);
  reset(0.0, 0.0);
}

void SpeedLoop::reset(double omega_now, double torque_now) noexcept {
  const double tmax = config_.torque_limit_nm;
  // I = T_now, e = 0: the next step's u = Kp·0 + I = T_now.
  integrator_ = std::isfinite(torque_now) ? std::clamp(torque_now, -tmax, tmax) : 0.0;
  error_ = 0.0;
  unlimited_ = integrator_;
  torque_ = integrator_;
  limited_ = false;
  speed_ = std::isfinite(omega_now) ? omega_now : 0.0;
}

double SpeedLoop::step(double omega_ref, double omega_measured, std::int64_t dt_ns) noexcept {
  if (!std::isfinite(omega_ref) || !std::isfinite(omega_measured)) return torque_;
  const double tmax = config_.torque_limit_nm;
  if (dt_ns > 0) {
    // I_k = I_{k−1} + Ki·e_{k−1}·dt (forward Euler), dt at most one period; conditional
    // integration: not while e_{k−1} drove the previous output further into its limit.
    const double dt = dt_ns >= config_.period_ns ? period_s_ : seconds(dt_ns);
    const bool winds_up =
        (unlimited_ > tmax && error_ > 0.0) || (unlimited_ < -tmax && error_ < 0.0);
    if (!winds_up) integrator_ = std::clamp(integrator_ + ki_ * error_ * dt, -tmax, tmax);
  }
  error_ = omega_ref - omega_measured;            // e_k = ω_ref − ω
  unlimited_ = kp_ * error_ + integrator_;        // u_k = Kp·e_k + I_k
  torque_ = std::clamp(unlimited_, -tmax, tmax);  // T_k = clamp(u_k, ±T_max)
  limited_ = unlimited_ > tmax || unlimited_ < -tmax;
  speed_ = omega_measured;
  return torque_;
}

bool SpeedLoop::set_torque_limit(double torque_limit_nm) noexcept {
  if (!non_negative(torque_limit_nm)) return false;
  config_.torque_limit_nm = torque_limit_nm;
  integrator_ = std::clamp(integrator_, -torque_limit_nm, torque_limit_nm);
  return true;
}

// ---- SpeedStatus ----

void validate(const SpeedStatusConfig& c) {
  const std::string where = "speed status: ";
  if (!non_negative(c.velocity_window_radps))
    throw std::invalid_argument(where +
                                "velocity_window_radps (0x606D) must be finite and not negative");
  if (c.window_time_ns < 0)
    throw std::invalid_argument(where + "window_time_ns (0x606E) must not be negative");
  if (!non_negative(c.velocity_threshold_radps))
    throw std::invalid_argument(
        where + "velocity_threshold_radps (0x606F) must be finite and not negative");
  if (c.threshold_time_ns < 0)
    throw std::invalid_argument(where + "threshold_time_ns (0x6070) must not be negative");
}

SpeedStatus::SpeedStatus(const SpeedStatusConfig& c) : config_(c) {
  validate(c);
}

void SpeedStatus::reset() noexcept {
  in_window_ = below_ = false;
  window_ns_ = below_ns_ = 0;
  reached_ = zero_ = false;
}

void SpeedStatus::update(double omega, double omega_target, std::int64_t dt_ns) noexcept {
  // Bit 10: a run of samples with |ω − ω_target| ≤ window, for one target, lasting the window
  // time (the run's time counts from its first sample).
  const bool in = in_velocity_window(omega, omega_target, config_.velocity_window_radps);
  if (in && in_window_ && omega_target == last_target_) {
    if (dt_ns > 0) window_ns_ = add_ns(window_ns_, dt_ns);
  } else {
    window_ns_ = 0;
  }
  in_window_ = in;
  last_target_ = omega_target;
  reached_ = in && window_ns_ >= config_.window_time_ns;
  // Bit 12: a run of samples with |ω| ≤ threshold lasting the threshold time.
  const bool below = below_velocity_threshold(omega, config_.velocity_threshold_radps);
  if (below && below_) {
    if (dt_ns > 0) below_ns_ = add_ns(below_ns_, dt_ns);
  } else {
    below_ns_ = 0;
  }
  below_ = below;
  zero_ = below && below_ns_ >= config_.threshold_time_ns;
}

}  // namespace wtsim::canopen
