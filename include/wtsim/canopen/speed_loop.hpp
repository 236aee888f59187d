#pragma once
// A CiA 402 drive's own speed control, for the velocity modes: the reference of profile velocity
// (PV, mode 3) and of cyclic synchronous velocity (CSV, mode 9), the drive's PI speed loop, and
// the PV statusword bits 10 and 12. Pure units for the emulated drive (DriveDevice wires them to
// its objects: 0x60FF, 0x6083, 0x6084, 0x6072, 0x606D..0x6070); here every quantity is SI
// (rad/s, rad/s², N·m, kg·m²) and the owner converts the objects' units.
//
// Time is passed in, in ns (int64), as durations since the previous call (dt_ns), as in the rest
// of this layer. Construction and configure()/validate() check the configuration (throwing
// std::invalid_argument naming the field); everything else is real-time safe: no allocation, no
// exception, no lock.
//
// ---- VelocityProfile: PV's reference (CiA 402 "profile velocity") ----
//
//   The drive ramps its reference ω_ref from where it is to the target velocity 0x60FF at the
//   profile acceleration a = 0x6083 while |ω_ref| grows and at the profile deceleration
//   d = 0x6084 while |ω_ref| falls, a reversal included: through zero it decelerates to 0 at d,
//   then accelerates to the target at a. From ω0 (the reference when the target or the limits
//   were last set) to ω_t the plan is at most two linear pieces:
//
//     reversal (ω0·ω_t < 0):   ω0 → 0 at d, in t1 = |ω0| / d;  0 → ω_t at a, in t2 = |ω_t| / a
//     |ω_t| < |ω0| (same sign, or ω_t = 0):   ω0 → ω_t at d,  t1 = |ω_t − ω0| / d,  t2 = 0
//     otherwise (|ω_t| ≥ |ω0|, ω0 = 0 too):   ω0 → ω_t at a,  t1 = |ω_t − ω0| / a,  t2 = 0
//
//     ω_ref(t) = ω0 + s1·r1·t               0 ≤ t ≤ t1        (s1, s2: the pieces' signs,
//              = ω_m + s2·r2·(t − t1)       t1 < t < t1 + t2   r1, r2: their rates,
//              = ω_t                        t ≥ t1 + t2        ω_m: ω_t, or 0 on a reversal)
//
//   evaluated at t = the ns elapsed since the plan (an integer) / 10^9: exact piecewise-linear
//   (no Euler accumulation), so a step across the end lands on the target and a step across
//   zero turns at zero, whatever the step. target_reached() is the reference at the target; the
//   statusword's bit 10 compares the *actual* speed with the target (SpeedStatus below).
//
// ---- CsvReference: CSV's reference ----
//
//   In CSV the master's 0x60FF, sent every SYNC, is the reference itself: CsvReference holds the
//   last value received (a cycle without a new value keeps the previous one, as drives do;
//   no interpolation, no extrapolation).
//
// ---- SpeedLoop: the drive's PI speed controller ----
//
//   Designed for a rigid shaft of inertia J (the drive's tuned inertia) by a bandwidth:
//
//     T = Kp·e + Ki·∫e dt,   e = ω_ref − ω,   Kp = 2ζ·ω_c·J,   Ki = ω_c²·J,   ω_c = 2π·f_bw
//
//   On J·dω/dt = T the closed loop ω_ref → ω is (Kp s + Ki) / (J s² + Kp s + Ki)
//   = (2ζω_c s + ω_c²) / (s² + 2ζω_c s + ω_c²): natural frequency ω_c, damping ζ, and the PI's
//   zero at −ω_c / (2ζ) (hence a step's overshoot even at ζ = 1: ω(t) = 1 − (1 − ω_c t)e^{−ω_c t}
//   peaks at 1 + e^{−2} at t = 2/ω_c).
//
//   Discretisation: step(ω_ref, ω, dt) at the times t_k, dt = t_k − t_{k−1}:
//
//     I_k = I_{k−1} + Ki·e_{k−1}·dt        forward Euler: the error held over the interval
//     u_k = Kp·e_k + I_k                   the unlimited output
//     T_k = clamp(u_k, −T_max, +T_max)     held by the drive until the next step
//
//   Stability: with the torque held over dt on J·dω/dt = T the sampled closed loop is exactly
//   the forward Euler step of the continuous one: its poles are z = 1 + s·dt for the continuous
//   poles s = ω_c(−ζ ± √(ζ² − 1)). It is stable iff |1 + s·dt| < 1, i.e. x = ω_c·dt below
//
//     x_max(ζ) = 2ζ                    for ζ ≤ 1   (|z|² = 1 − 2ζx + x²)
//              = 2(ζ − √(ζ² − 1))      for ζ > 1   (the fast real pole z = 1 − x(ζ + √(ζ² − 1)))
//
//   That bound leaves no margin (no measurement delay, no model error), so the configuration is
//   refused beyond a quarter of it: ω_c·period ≤ x_max(ζ)/4 (0.5 at ζ = 1, where the poles are a
//   double z = 0.5 against the continuous e^{−0.5} = 0.61; a drive's speed loop usually runs 10
//   to 20 samples per bandwidth period, ω_c·dt ≈ 0.3..0.6). A step longer than the period (an
//   overrun) integrates one period only: the bound holds, and a stall does not wind the
//   integrator up.
//
//   Anti-windup: conditional integration (clamping). The integrator does not take e_{k−1} when
//   the previous output was limited and e_{k−1} pushed it further into the limit
//   (u_{k−1} > T_max with e_{k−1} > 0, or u_{k−1} < −T_max with e_{k−1} < 0), and it is held
//   within ±T_max (alone it never asks for more than the drive may give). That clamp is a
//   safeguard: while |I_{k−1}| ≤ T_max, a u_{k−1} beyond the limit has e_{k−1} on its side (it
//   is not integrated), and one within it gives I_k = I_{k−1} + Ki·dt·e_{k−1} between I_{k−1}
//   and u_{k−1} = I_{k−1} + Kp·e_{k−1} as long as Ki·dt ≤ Kp (ω_c·dt ≤ 2ζ, implied by the safe
//   bound): |I| ≤ T_max holds by itself, and the clamp acts only after set_torque_limit() lowers
//   the limit (and in reset()). After a long saturation from rest the integrator has stayed
//   where it was, and the loop leaves the limit at e = T_max/Kp as a linear loop would from that
//   error: at ζ = 1 on a rigid shaft the overshoot is then (T_max/Kp)·e^{−2}, the overshoot of
//   the largest step that does not saturate, whatever the size of the step. limited()
//   (statusword bit 11, internal limit active) is true while |u| > T_max.
//
//   reset(ω, T) is bumpless: the integrator is preset to T (clamped to ±T_max) and the held
//   error to 0, so the next step outputs exactly T when its error is 0. A step with a non-finite
//   speed returns the previous torque and changes nothing.
//
//   Integral action makes the step error vanish with viscous friction (J dω/dt = T − bω) too.
//   The loop is type 2 on a pure inertia (ramp error 0) but only type 1 with friction: a ramp
//   ω_ref = α·t leaves the steady error e = α·b/Ki (the integrator's torque must grow at b·α).
//
// ---- SpeedStatus: PV's statusword bits 10 and 12 ----
//
//   Bit 10 target reached: |ω − ω_target| ≤ velocity window 0x606D for the window time 0x606E;
//   bit 12 speed 0: |ω| ≤ velocity threshold 0x606F for the threshold time 0x6070. Each condition
//   is sampled at every update(ω, ω_target, dt_ns); its time runs from the first sample of a run
//   of samples that meet it (a run of n samples has lasted the sum of the n − 1 dt after its
//   first), and the bit is set when that time reaches the configured time (time 0: at once). A
//   sample outside clears the bit at once; a new target (a value different from the previous
//   update's) restarts the window time. Bit 11 is SpeedLoop::limited(). (In CSV, bits 10 and 12
//   mean other things: reserved, and "drive follows the command value"; these are PV's.)

#include <cmath>
#include <cstdint>

namespace wtsim::canopen {

// ---- VelocityProfile ----

struct VelocityProfileConfig {
  double acceleration_radps2 = 100.0;  // 0x6083, > 0
  double deceleration_radps2 = 100.0;  // 0x6084, > 0
};
// Setup: throws std::invalid_argument (naming the field) unless both are finite and above 0.
void validate(const VelocityProfileConfig& c);

class VelocityProfile {
 public:
  // Setup: validate(c) (throws). The reference and the target are 0.
  explicit VelocityProfile(const VelocityProfileConfig& c = {});

  // Real-time safe. The reference and the target become ω_now (a non-finite value: 0); the
  // target is reached.
  void reset(double omega_now) noexcept;
  // Real-time safe. A new target velocity (0x60FF): a new plan from the present reference.
  // False (nothing changed) when it is not finite.
  bool set_target(double omega_target) noexcept;
  // Real-time safe. New profile acceleration / deceleration: a new plan from the present
  // reference. False (nothing changed) unless both are finite and above 0.
  bool set_limits(const VelocityProfileConfig& c) noexcept;
  // Real-time safe. Advances the reference by dt_ns (≤ 0: not at all) and returns it.
  double step(std::int64_t dt_ns) noexcept;

  double reference() const noexcept { return reference_; }
  double target() const noexcept { return target_; }
  // The reference is at the target (exactly: the plan has ended).
  bool target_reached() const noexcept { return done_; }
  const VelocityProfileConfig& limits() const noexcept { return limits_; }

 private:
  void plan() noexcept;  // a new plan from reference_ to target_
  double evaluate() const noexcept;

  VelocityProfileConfig limits_;
  double reference_ = 0.0;
  double target_ = 0.0;
  // The plan: ω0 → ω_m (rate rate1_, signed, in t1_ s), then → target_ (rate rate2_), ends at
  // t_end_ s after it was made; elapsed_ns_ since.
  double start_ = 0.0;
  double middle_ = 0.0;
  double rate1_ = 0.0;
  double rate2_ = 0.0;
  double t1_ = 0.0;
  double t_end_ = 0.0;
  std::int64_t elapsed_ns_ = 0;
  bool done_ = true;
};

// ---- CsvReference ----

class CsvReference {
 public:
  // Real-time safe. A 0x60FF value received; false (kept the previous one) when not finite.
  bool set(double omega) noexcept {
    if (!std::isfinite(omega)) return false;
    reference_ = omega;
    received_ = true;
    return true;
  }
  // Real-time safe. Back to ω_now, as if nothing had been received.
  void reset(double omega_now) noexcept {
    reference_ = std::isfinite(omega_now) ? omega_now : 0.0;
    received_ = false;
  }
  // The last value received (or the reset's).
  double reference() const noexcept { return reference_; }
  bool received() const noexcept { return received_; }

 private:
  double reference_ = 0.0;
  bool received_ = false;
};

// ---- SpeedLoop ----

struct SpeedLoopConfig {
  double inertia_kgm2 = 1.0;     // J, the drive's tuned inertia, > 0
  double bandwidth_hz = 20.0;    // f_bw: ω_c = 2π·f_bw, > 0
  double damping = 1.0;          // ζ, > 0
  double torque_limit_nm = 1.0;  // T_max (0x6072 in N·m), ≥ 0
  // The loop's period: the longest step it integrates; ω_c·period ≤ speed_loop_safe_bound(ζ).
  std::int64_t period_ns = 250'000;
};
// x_max(ζ) above: the sampled loop is stable iff ω_c·dt < x_max(ζ) (ζ > 0). Real-time safe.
double speed_loop_stability_bound(double damping) noexcept;
// The largest ω_c·period a configuration may have: x_max(ζ)/4. Real-time safe.
double speed_loop_safe_bound(double damping) noexcept;
// Setup: throws std::invalid_argument (naming the field) on a value outside the ranges above,
// or when ω_c·period exceeds speed_loop_safe_bound(ζ) (naming bandwidth_hz and period_ns).
void validate(const SpeedLoopConfig& c);

class SpeedLoop {
 public:
  // Setup: validate(c) (throws); reset(0, 0).
  explicit SpeedLoop(const SpeedLoopConfig& c = {});
  // Setup: validate(c) (throws; the loop unchanged then), new gains, reset(0, 0).
  void configure(const SpeedLoopConfig& c);

  // Real-time safe. Bumpless restart at the switch-over to the speed loop: the integrator preset
  // to torque_now (clamped to ±T_max; 0 if not finite), the held error 0. The loop keeps no speed
  // of its own (the caller starts its reference at omega_now: VelocityProfile::reset), omega_now
  // is only what speed() reports until the next step.
  void reset(double omega_now, double torque_now) noexcept;
  // Real-time safe. One step at dt_ns after the previous (≤ 0: the integrator does not advance;
  // above the period: it advances one period). Returns the torque to apply until the next step.
  double step(double omega_ref, double omega_measured, std::int64_t dt_ns) noexcept;
  // Real-time safe. A new T_max (0x6072 written); the integrator is clamped to it, the output
  // at the next step. False (nothing changed) when negative or not finite.
  bool set_torque_limit(double torque_limit_nm) noexcept;

  double torque() const noexcept { return torque_; }
  // The unlimited output was beyond ±T_max at the last step (statusword bit 11).
  bool limited() const noexcept { return limited_; }
  double integrator() const noexcept { return integrator_; }
  double error() const noexcept { return error_; }
  // The measured speed of the last step (or reset()'s omega_now).
  double speed() const noexcept { return speed_; }
  double kp() const noexcept { return kp_; }
  double ki() const noexcept { return ki_; }
  const SpeedLoopConfig& config() const noexcept { return config_; }

 private:
  SpeedLoopConfig config_;
  double kp_ = 0.0;
  double ki_ = 0.0;
  double period_s_ = 0.0;
  double integrator_ = 0.0;  // I_k
  double error_ = 0.0;       // e_k, held for the next step's integration
  double unlimited_ = 0.0;   // u_k
  double torque_ = 0.0;      // T_k
  double speed_ = 0.0;
  bool limited_ = false;
};

// ---- SpeedStatus ----

// Real-time safe. |ω − ω_target| ≤ window (false when any is NaN).
constexpr bool in_velocity_window(double omega, double omega_target, double window) noexcept {
  const double d = omega - omega_target;
  return d <= window && -d <= window;
}
// Real-time safe. |ω| ≤ threshold (false when any is NaN).
constexpr bool below_velocity_threshold(double omega, double threshold) noexcept {
  return omega <= threshold && -omega <= threshold;
}

inline constexpr std::uint16_t kStatusTargetReached = 1u << 10;
inline constexpr std::uint16_t kStatusInternalLimit = 1u << 11;
inline constexpr std::uint16_t kStatusSpeedZero = 1u << 12;

struct SpeedStatusConfig {
  double velocity_window_radps = 0.1;     // 0x606D, ≥ 0
  std::int64_t window_time_ns = 0;        // 0x606E, ≥ 0
  double velocity_threshold_radps = 0.1;  // 0x606F, ≥ 0
  std::int64_t threshold_time_ns = 0;     // 0x6070, ≥ 0
};
// Setup: throws std::invalid_argument (naming the field) on a negative or non-finite value.
void validate(const SpeedStatusConfig& c);

class SpeedStatus {
 public:
  // Setup: validate(c) (throws). Neither bit set until the first update.
  explicit SpeedStatus(const SpeedStatusConfig& c = {});

  // Real-time safe. One sample: the actual speed, the target 0x60FF, the time since the
  // previous update (ignored on the first sample of a run; ≤ 0 adds nothing).
  void update(double omega, double omega_target, std::int64_t dt_ns) noexcept;
  // Real-time safe. Forget the runs (both bits clear until the next update).
  void reset() noexcept;

  bool target_reached() const noexcept { return reached_; }
  bool speed_zero() const noexcept { return zero_; }
  // kStatusTargetReached | kStatusSpeedZero as they are set.
  std::uint16_t bits() const noexcept {
    return static_cast<std::uint16_t>((reached_ ? kStatusTargetReached : 0u) |
                                      (zero_ ? kStatusSpeedZero : 0u));
  }
  const SpeedStatusConfig& config() const noexcept { return config_; }

 private:
  SpeedStatusConfig config_;
  bool in_window_ = false;  // the last sample was inside the window (a run is on)
  bool below_ = false;      // the last sample was below the threshold
  std::int64_t window_ns_ = 0;
  std::int64_t below_ns_ = 0;
  double last_target_ = 0.0;
  bool reached_ = false;
  bool zero_ = false;
};

}  // namespace wtsim::canopen
