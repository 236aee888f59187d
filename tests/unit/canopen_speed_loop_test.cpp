// The drive's speed control for the velocity modes: the PV profile against its piecewise-linear
// closed form, the PI speed loop on a rigid shaft (integrated exactly here, apart from the loop's
// code) against the closed-form responses of the continuous loop, its anti-windup and its
// stability bound against the sampled loop's eigenvalues, and the PV statusword bits.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <numbers>
#include <stdexcept>
#include <string>

#include "../support/alloc_counter.hpp"
#include "common.hpp"
#include "wtsim/canopen/speed_loop.hpp"

namespace wtsim::canopen {
namespace {

using test::kMs;
constexpr std::int64_t kUs = 1'000;
constexpr std::int64_t kS = 1'000'000'000;

// The message of the std::invalid_argument that f throws ("" when none).
template <typename F>
std::string refusal(F f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// ---- VelocityProfile ----

TEST(canopen_VelocityProfile, RampReachesTheTargetAtExactlyTheClosedFormTime) {
  // 0 → 100 rad/s at 50 rad/s²: ω_ref(t) = min(50 t, 100), reached at t = 2 s exactly, for any
  // step, dividing 2 s or not, and a step across the end lands on 100 exactly.
  for (const std::int64_t dt :
       {1 * kMs, 3 * kMs, 7 * kMs, 250 * kUs, 700 * kMs, 1300 * kMs, 2 * kS, 5 * kS}) {
    VelocityProfile p({50.0, 80.0});
    ASSERT_TRUE(p.set_target(100.0));
    EXPECT_FALSE(p.target_reached());
    for (std::int64_t t = dt; t <= 6 * kS; t += dt) {
      const double ref = p.step(dt);
      const double ts = static_cast<double>(t) * 1e-9;
      EXPECT_NEAR(ref, std::min(50.0 * ts, 100.0), 1e-9) << "dt " << dt << " t " << t;
      EXPECT_EQ(p.reference(), ref);
      EXPECT_EQ(p.target_reached(), t >= 2 * kS) << "dt " << dt << " t " << t;
      if (t >= 2 * kS) {
        EXPECT_EQ(ref, 100.0) << "dt " << dt;
      }
    }
  }
}

TEST(canopen_VelocityProfile, ReversalDeceleratesToZeroThenAccelerates) {
  // 50 → −50 with deceleration 100 and acceleration 25: 50 − 100 t to zero at 0.5 s, then
  // −25 (t − 0.5) to −50 at 0.5 + 2 = 2.5 s. A step across zero turns there (0.3 s steps: 20,
  // then −25·0.1 = −2.5 at 0.6 s). The mirror, −50 → 50, is the same with signs swapped.
  auto closed = [](double t) {
    if (t <= 0.5) return 50.0 - 100.0 * t;
    if (t <= 2.5) return -25.0 * (t - 0.5);
    return -50.0;
  };
  for (const double sign : {1.0, -1.0}) {
    for (const std::int64_t dt : {1 * kMs, 7 * kMs, 300 * kMs, 1100 * kMs}) {
      VelocityProfile p({25.0, 100.0});
      p.reset(sign * 50.0);
      EXPECT_TRUE(p.target_reached());
      ASSERT_TRUE(p.set_target(-sign * 50.0));
      for (std::int64_t t = dt; t <= 4 * kS; t += dt) {
        const double ts = static_cast<double>(t) * 1e-9;
        EXPECT_NEAR(p.step(dt), sign * closed(ts), 1e-9) << "dt " << dt << " t " << t;
        EXPECT_EQ(p.target_reached(), t >= 2500 * kMs) << "dt " << dt << " t " << t;
      }
      EXPECT_EQ(p.reference(), -sign * 50.0);
    }
  }
  VelocityProfile p({25.0, 100.0});
  p.reset(50.0);
  p.set_target(-50.0);
  EXPECT_NEAR(p.step(300 * kMs), 20.0, 1e-12);
  EXPECT_NEAR(p.step(300 * kMs), -2.5, 1e-12);
}

TEST(canopen_VelocityProfile, SlowingDownUsesTheDeceleration) {
  // 100 → 20 at deceleration 40 (acceleration 5 would take 16 s): 2 s; 100 → 0 at 40: 2.5 s.
  for (const double target : {20.0, 0.0}) {
    VelocityProfile p({5.0, 40.0});
    p.reset(100.0);
    p.set_target(target);
    const double end = (100.0 - target) / 40.0;
    for (std::int64_t t = 10 * kMs; t <= 4 * kS; t += 10 * kMs) {
      const double ts = static_cast<double>(t) * 1e-9;
      EXPECT_NEAR(p.step(10 * kMs), std::max(100.0 - 40.0 * ts, target), 1e-9) << t;
      EXPECT_EQ(p.target_reached(), ts >= end - 1e-12) << t;
    }
  }
}

TEST(canopen_VelocityProfile, TargetChangedMidRampReplansFromTheReference) {
  // acceleration 50, deceleration 25; 0 → 100, and at t = 1 s (ω_ref = 50) a new target.
  struct Row {
    double new_target;
    double (*closed)(double t);  // ω_ref for t ≥ 1 s
    double end_s;
  };
  const Row rows[] = {
      // lower, same sign: 50 − 25 (t − 1) down to 20 at t = 1 + 30/25 = 2.2 s
      {20.0, [](double t) { return std::max(50.0 - 25.0 * (t - 1.0), 20.0); }, 2.2},
      // higher: the same ramp goes on, 50 t up to 150 at 3 s
      {150.0, [](double t) { return std::min(50.0 * t, 150.0); }, 3.0},
      // reversal: 50 − 25 (t − 1) to 0 at 3 s, then −50 (t − 3) to −30 at 3.6 s
      {-30.0,
       [](double t) {
         if (t <= 3.0) return 50.0 - 25.0 * (t - 1.0);
         return std::max(-50.0 * (t - 3.0), -30.0);
       },
       3.6},
  };
  for (const Row& r : rows) {
    VelocityProfile p({50.0, 25.0});
    p.set_target(100.0);
    for (int k = 0; k < 100; ++k) p.step(10 * kMs);
    ASSERT_NEAR(p.reference(), 50.0, 1e-9);
    ASSERT_TRUE(p.set_target(r.new_target));
    EXPECT_EQ(p.target(), r.new_target);
    for (std::int64_t t = kS + 10 * kMs; t <= 5 * kS; t += 10 * kMs) {
      const double ts = static_cast<double>(t) * 1e-9;
      EXPECT_NEAR(p.step(10 * kMs), r.closed(ts), 1e-9) << r.new_target << " t " << t;
      EXPECT_EQ(p.target_reached(), ts >= r.end_s - 1e-9) << r.new_target << " t " << t;
    }
  }
}

TEST(canopen_VelocityProfile, LimitsChangedMidRampReplanFromTheReference) {
  // 0 → 100 at 50; at t = 1 s (50) the acceleration becomes 10: 50 + 10 (t − 1), 100 at 6 s.
  VelocityProfile p({50.0, 50.0});
  p.set_target(100.0);
  p.step(kS);
  ASSERT_TRUE(p.set_limits({10.0, 50.0}));
  EXPECT_EQ(p.limits().acceleration_radps2, 10.0);
  EXPECT_NEAR(p.step(2 * kS), 70.0, 1e-9);
  EXPECT_FALSE(p.target_reached());
  EXPECT_NEAR(p.step(2999 * kMs), 99.99, 1e-9);
  EXPECT_EQ(p.step(kMs), 100.0);
  EXPECT_TRUE(p.target_reached());
}

TEST(canopen_VelocityProfile, RefusesWhatIsNotAProfile) {
  EXPECT_NE(refusal([] {
              VelocityProfile p({0.0, 1.0});
            }).find("acceleration_radps2"),
            std::string::npos);
  EXPECT_NE(refusal([] {
              VelocityProfile p({1.0, -1.0});
            }).find("deceleration_radps2"),
            std::string::npos);
  EXPECT_NE(refusal([] {
              VelocityProfile p({NAN, 1.0});
            }).find("acceleration_radps2"),
            std::string::npos);
  EXPECT_NE(refusal([] {
              VelocityProfile p({1.0, INFINITY});
            }).find("deceleration_radps2"),
            std::string::npos);

  VelocityProfile p({10.0, 10.0});
  p.set_target(10.0);
  EXPECT_FALSE(p.set_target(NAN));
  EXPECT_FALSE(p.set_target(-INFINITY));
  EXPECT_EQ(p.target(), 10.0);
  EXPECT_FALSE(p.set_limits({0.0, 10.0}));
  EXPECT_FALSE(p.set_limits({10.0, NAN}));
  EXPECT_EQ(p.limits().acceleration_radps2, 10.0);
  // No time, or negative time: no progress.
  EXPECT_EQ(p.step(0), 0.0);
  EXPECT_EQ(p.step(-kS), 0.0);
  EXPECT_NEAR(p.step(500 * kMs), 5.0, 1e-12);
  // reset: at ω_now, reached; a non-finite ω_now is 0.
  p.reset(3.0);
  EXPECT_EQ(p.reference(), 3.0);
  EXPECT_EQ(p.target(), 3.0);
  EXPECT_TRUE(p.target_reached());
  EXPECT_EQ(p.step(kS), 3.0);
  p.reset(NAN);
  EXPECT_EQ(p.reference(), 0.0);
  // The same target as the reference: reached at once.
  p.set_target(0.0);
  EXPECT_TRUE(p.target_reached());
  // A step of (almost) the int64 range does not wrap.
  p.set_target(1.0);
  p.step(kS / 100);
  EXPECT_EQ(p.step(INT64_MAX), 1.0);
}

TEST(canopen_CsvReference, HoldsTheLastValueReceived) {
  CsvReference c;
  EXPECT_FALSE(c.received());
  EXPECT_EQ(c.reference(), 0.0);
  EXPECT_TRUE(c.set(12.5));
  EXPECT_TRUE(c.received());
  EXPECT_EQ(c.reference(), 12.5);
  EXPECT_FALSE(c.set(NAN));
  EXPECT_FALSE(c.set(INFINITY));
  EXPECT_EQ(c.reference(), 12.5);
  c.reset(-4.0);
  EXPECT_FALSE(c.received());
  EXPECT_EQ(c.reference(), -4.0);
}

// ---- SpeedLoop ----

// The shaft J dω/dt = T − b ω under a torque held over h, integrated exactly (the exponential;
// b = 0: the straight line), apart from the loop's code.
struct LoopShaft {
  double j;
  double b;
  double omega = 0.0;
  void advance(double torque, std::int64_t h_ns) {
    const double h = static_cast<double>(h_ns) * 1e-9;
    if (b == 0.0) {
      omega += torque * h / j;
    } else {
      const double w_inf = torque / b;
      omega = w_inf + (omega - w_inf) * std::exp(-b * h / j);
    }
  }
};

constexpr double kJ = 0.05;  // kg·m²
constexpr double kBandwidthHz = 20.0;
const double kWc = 2.0 * std::numbers::pi * kBandwidthHz;

SpeedLoopConfig loop_config(std::int64_t period_ns, double damping = 1.0, double tmax = 1000.0) {
  SpeedLoopConfig c;
  c.inertia_kgm2 = kJ;
  c.bandwidth_hz = kBandwidthHz;
  c.damping = damping;
  c.torque_limit_nm = tmax;
  c.period_ns = period_ns;
  return c;
}

// The continuous PI loop's step response (Kp s + Ki)/(J s² + Kp s + Ki), zero included:
//   ζ = 1: 1 − (1 − ω_c t) e^{−ω_c t};  ζ < 1: 1 − e^{−σt}(cos ω_d t − (σ/ω_d) sin ω_d t),
//   σ = ζω_c, ω_d = ω_c √(1 − ζ²)  (the step response of ω_c²/D plus 2ζω_c times the impulse
//   response of 1/D).
double pi_step_response(double zeta, double t) {
  if (zeta == 1.0) return 1.0 - (1.0 - kWc * t) * std::exp(-kWc * t);
  const double s = zeta * kWc;
  const double wd = kWc * std::sqrt(1.0 - zeta * zeta);
  return 1.0 - std::exp(-s * t) * (std::cos(wd * t) - s / wd * std::sin(wd * t));
}

// The largest |ω(t_k) − r·y(t_k)| over 0.5 s (63 time constants) of a step r from rest.
double step_deviation(double zeta, std::int64_t dt, double r) {
  SpeedLoop loop(loop_config(dt, zeta));
  LoopShaft shaft{kJ, 0.0};
  double worst = 0.0;
  for (std::int64_t t = 0; t < kS / 2; t += dt) {
    const double torque = loop.step(r, shaft.omega, dt);
    EXPECT_FALSE(loop.limited());
    shaft.advance(torque, dt);
    const double ts = static_cast<double>(t + dt) * 1e-9;
    worst = std::max(worst, std::fabs(shaft.omega - r * pi_step_response(zeta, ts)));
  }
  return worst;
}

TEST(canopen_SpeedLoop, SmallStepFollowsTheContinuousClosedForm) {
  // On J dω/dt = T with the torque held, the sampled loop is the forward Euler step of the
  // continuous closed loop (see the header): its deviation from the closed form is first order
  // in x = ω_c·dt. Bounded here by 0.5·x·r, and halving dt halves it (ratio 2 ± 10 %): the
  // sampled loop converges to the closed form, not to something near it.
  const double r = 1.0;  // rad/s: Kp·r = 12.6 N·m, far below the limit
  for (const double zeta : {1.0, 0.7}) {
    const std::int64_t dt = 80 * kUs;  // x = 0.010
    const double x = kWc * static_cast<double>(dt) * 1e-9;
    const double d1 = step_deviation(zeta, dt, r);
    const double d2 = step_deviation(zeta, dt / 2, r);
    EXPECT_LT(d1, 0.5 * x * r) << zeta;
    EXPECT_LT(d2, 0.5 * (x / 2) * r) << zeta;
    EXPECT_GT(d1 / d2, 1.8) << zeta;
    EXPECT_LT(d1 / d2, 2.2) << zeta;
  }
  // The PI's zero: at ζ = 1 the response overshoots to 1 + e^{−2} at t = 2/ω_c (a loop without
  // it would not overshoot at all).
  SpeedLoop loop(loop_config(40 * kUs));
  LoopShaft shaft{kJ, 0.0};
  double peak = 0.0;
  for (std::int64_t t = 0; t < kS / 2; t += 40 * kUs) {
    shaft.advance(loop.step(r, shaft.omega, 40 * kUs), 40 * kUs);
    peak = std::max(peak, shaft.omega);
  }
  EXPECT_NEAR(peak, r * (1.0 + std::exp(-2.0)), 0.5 * kWc * 40e-6 * r);
}

TEST(canopen_SpeedLoop, IntegralActionRemovesTheStepErrorUnderFriction) {
  // b = 0.5 N·m·s/rad (b/J = 10/s). Steady state: e = 0 and the torque is the friction's, b·r.
  const std::int64_t dt = 100 * kUs;
  SpeedLoop loop(loop_config(dt));
  LoopShaft shaft{kJ, 0.5};
  const double r = 30.0;
  double torque = 0.0;
  for (std::int64_t t = 0; t < 2 * kS; t += dt) {
    torque = loop.step(r, shaft.omega, dt);
    shaft.advance(torque, dt);
  }
  EXPECT_NEAR(shaft.omega, r, 1e-9 * r);
  EXPECT_NEAR(torque, 0.5 * r, 1e-9 * 0.5 * r);
}

TEST(canopen_SpeedLoop, RampErrorIsZeroOnAnInertiaAndAlphaBOverKiWithFriction) {
  // ω_ref = α t. The loop is type 2 on a pure inertia: e → 0. With friction it is type 1: the
  // integrator's torque must grow at b·α, so Ki·e = b·α, e = α·b/Ki (exactly, for the sampled
  // loop too: the growth of I_k per step is Ki·e·dt, that of the friction torque b·α·dt).
  const double alpha = 10.0;
  const std::int64_t dt = 100 * kUs;
  for (const double b : {0.0, 0.5}) {
    SpeedLoop loop(loop_config(dt));
    LoopShaft shaft{kJ, b};
    for (std::int64_t t = 0; t < 2 * kS; t += dt) {
      const double ref = alpha * static_cast<double>(t) * 1e-9;
      shaft.advance(loop.step(ref, shaft.omega, dt), dt);
    }
    const double ki = kWc * kWc * kJ;
    EXPECT_NEAR(loop.error(), alpha * b / ki, 1e-9) << b;
    if (b > 0.0) {
      EXPECT_GT(loop.error(), 1e-4);  // 6.3e-3 rad/s: not zero
    }
  }
}

TEST(canopen_SpeedLoop, TorqueStaysWithinTheLimitAndAntiWindupBoundsTheOvershoot) {
  // T_max = 10 N·m, ζ = 1, a pure inertia, from rest: steps far beyond T_max/Kp = 0.80 rad/s
  // saturate for up to a second (200 rad/s at T_max/J = 200 rad/s²). The integrator is held
  // (conditional integration), the loop leaves the limit at e = T_max/Kp with dω/dt = T_max/J
  // and the integrator at 0, and from there J ë + Kp ė + Ki e = 0 gives
  //   e(t) = (T_max/J)(1/(2ω_c) − t/2) e^{−ω_c t},  minimal at t = 2/ω_c:
  //   overshoot = T_max/(2Jω_c)·e^{−2} = (T_max/Kp)·e^{−2} = 0.108 rad/s,
  // whatever the step (a wound-up integrator would overshoot by ∫e/(...), growing with it), and
  // the torque then stays within (1 − ω_c t/2) e^{−ω_c t}·T_max, above −0.03 T_max: no second
  // saturation. Tolerance: the exit is known to one step (e within T_max·dt/J of T_max/Kp, i.e.
  // 2ζx relative) plus the Euler deviation of the linear phase (0.5x): 3x relative.
  const double tmax = 10.0;
  const std::int64_t dt = 80 * kUs;
  const double x = kWc * static_cast<double>(dt) * 1e-9;
  const double kp = 2.0 * kWc * kJ;
  const double bound = tmax / kp * std::exp(-2.0);
  for (const double r : {20.0, 200.0, -200.0}) {
    SpeedLoop loop(loop_config(dt, 1.0, tmax));
    LoopShaft shaft{kJ, 0.0};
    double overshoot = -1e9;
    double worst_torque = 0.0;
    int limited_steps = 0;
    for (std::int64_t t = 0; t < 3 * kS; t += dt) {
      const double torque = loop.step(r, shaft.omega, dt);
      worst_torque = std::max(worst_torque, std::fabs(torque));
      limited_steps += loop.limited() ? 1 : 0;
      EXPECT_LE(std::fabs(loop.integrator()), tmax);
      shaft.advance(torque, dt);
      overshoot = std::max(overshoot, r > 0 ? shaft.omega - r : r - shaft.omega);
    }
    EXPECT_LE(worst_torque, tmax) << r;
    EXPECT_EQ(worst_torque, tmax) << r;  // it did saturate
    // Saturated while the shaft accelerated at T_max/J to within T_max/Kp of r.
    const double saturated_s = (std::fabs(r) - tmax / kp) / (tmax / kJ);
    EXPECT_NEAR(limited_steps * 80e-6, saturated_s, 2 * 80e-6) << r;
    EXPECT_NEAR(overshoot, bound, 3.0 * x * bound) << r;
    EXPECT_NEAR(shaft.omega, r, 1e-6) << r;
  }
}

TEST(canopen_SpeedLoop, ResetIsBumpless) {
  const std::int64_t dt = 100 * kUs;
  SpeedLoop loop(loop_config(dt, 1.0, 20.0));
  // Run it somewhere first, then switch over at ω = 30 rad/s, T = 3.7 N·m.
  LoopShaft shaft{kJ, 0.2};
  for (int k = 0; k < 1000; ++k) shaft.advance(loop.step(50.0, shaft.omega, dt), dt);
  loop.reset(30.0, 3.7);
  EXPECT_EQ(loop.speed(), 30.0);
  EXPECT_EQ(loop.torque(), 3.7);
  for (int k = 0; k < 5; ++k) EXPECT_EQ(loop.step(30.0, 30.0, dt), 3.7) << k;
  EXPECT_FALSE(loop.limited());
  // Beyond the limit: the integrator is preset to the limit.
  loop.reset(0.0, 25.0);
  EXPECT_EQ(loop.step(0.0, 0.0, dt), 20.0);
  loop.reset(0.0, -25.0);
  EXPECT_EQ(loop.step(0.0, 0.0, dt), -20.0);
  loop.reset(0.0, NAN);
  EXPECT_EQ(loop.step(0.0, 0.0, dt), 0.0);
}

TEST(canopen_SpeedLoop, IntegratesAtMostOnePeriodAndNotForNoTime) {
  const std::int64_t dt = 100 * kUs;
  const double ki = kWc * kWc * kJ;
  SpeedLoop a(loop_config(dt));
  SpeedLoop b(loop_config(dt));
  a.step(1.0, 0.0, dt);
  b.step(1.0, 0.0, dt);
  a.step(1.0, 0.0, dt);
  b.step(1.0, 0.0, 10 * dt);  // an overrun: one period
  EXPECT_EQ(a.integrator(), b.integrator());
  EXPECT_NEAR(a.integrator(), ki * 1.0 * 100e-6, 1e-12);
  b.step(1.0, 0.0, 0);  // the same instant again: the output is recomputed, no integration
  b.step(1.0, 0.0, -dt);
  EXPECT_EQ(b.integrator(), a.integrator());
  b.step(1.0, 0.0, dt / 2);  // a shorter step integrates its own length
  EXPECT_NEAR(b.integrator(), ki * 1.5 * 100e-6, 1e-12);
}

TEST(canopen_SpeedLoop, TorqueLimitAndNonFiniteInputs) {
  const std::int64_t dt = 100 * kUs;
  SpeedLoop loop(loop_config(dt, 1.0, 20.0));
  loop.reset(0.0, 15.0);
  EXPECT_TRUE(loop.set_torque_limit(5.0));
  EXPECT_EQ(loop.integrator(), 5.0);
  EXPECT_EQ(loop.step(0.0, 0.0, dt), 5.0);
  EXPECT_EQ(loop.step(100.0, 0.0, dt), 5.0);
  EXPECT_TRUE(loop.limited());
  EXPECT_FALSE(loop.set_torque_limit(-1.0));
  EXPECT_FALSE(loop.set_torque_limit(NAN));
  EXPECT_EQ(loop.config().torque_limit_nm, 5.0);
  EXPECT_TRUE(loop.set_torque_limit(0.0));  // 0x6072 = 0: no torque at all
  EXPECT_EQ(loop.step(100.0, 0.0, dt), 0.0);
  EXPECT_TRUE(loop.set_torque_limit(5.0));
  loop.reset(0.0, 2.0);
  const double before = loop.step(1.0, 0.5, dt);
  EXPECT_EQ(loop.step(NAN, 0.5, dt), before);
  EXPECT_EQ(loop.step(1.0, INFINITY, dt), before);
  EXPECT_EQ(loop.error(), 0.5);
  // Speeds whose difference overflows: the limit, never NaN.
  EXPECT_EQ(loop.step(1e308, -1e308, dt), 5.0);
  EXPECT_EQ(loop.step(1e308, -1e308, dt), 5.0);
  EXPECT_EQ(loop.step(-1e308, 1e308, dt), -5.0);
}

// The sampled loop as the header writes it, on J dω/dt = T with the torque held over dt and
// ω_ref = 0: state (ω_k, I_k), ω_{k+1} = ω_k + dt/J·(−Kp ω_k + I_k), I_{k+1} = I_k − Ki dt ω_k.
// Its spectral radius from the 2×2 matrix's trace and determinant.
double sampled_spectral_radius(double zeta, double x) {
  const double dt = x / kWc;
  const double kp = 2.0 * zeta * kWc * kJ;
  const double ki = kWc * kWc * kJ;
  const double m00 = 1.0 - kp * dt / kJ, m01 = dt / kJ, m10 = -ki * dt, m11 = 1.0;
  const double tr = m00 + m11;
  const double det = m00 * m11 - m01 * m10;
  const std::complex<double> root = std::sqrt(std::complex<double>(tr * tr / 4.0 - det));
  return std::max(std::abs(tr / 2.0 + root), std::abs(tr / 2.0 - root));
}

TEST(canopen_SpeedLoop, StabilityBoundIsWhereTheSampledLoopsPolesLeaveTheUnitCircle) {
  for (const double zeta : {0.3, 0.7, 1.0, 1.5, 3.0}) {
    const double bound = speed_loop_stability_bound(zeta);
    EXPECT_LT(sampled_spectral_radius(zeta, bound * (1.0 - 1e-4)), 1.0) << zeta;
    EXPECT_GT(sampled_spectral_radius(zeta, bound * (1.0 + 1e-4)), 1.0) << zeta;
    EXPECT_DOUBLE_EQ(speed_loop_safe_bound(zeta), bound / 4.0);
  }
  EXPECT_DOUBLE_EQ(speed_loop_stability_bound(1.0), 2.0);
  EXPECT_EQ(speed_loop_stability_bound(0.0), 0.0);
  EXPECT_EQ(speed_loop_stability_bound(NAN), 0.0);
}

TEST(canopen_SpeedLoop, StepsAsTheSampledLoopOfTheHeader) {
  // At the safe bound (x = 0.5, ζ = 1) the loop on the exact shaft is the recurrence of the
  // header step for step (so the bound above is the loop's), and it settles.
  const double x = speed_loop_safe_bound(1.0);
  const std::int64_t dt = static_cast<std::int64_t>(x / kWc * 1e9);  // just below: ns floor
  const double h = static_cast<double>(dt) * 1e-9;
  SpeedLoop loop(loop_config(dt));
  LoopShaft shaft{kJ, 0.0};
  const double kp = 2.0 * kWc * kJ;
  const double ki = kWc * kWc * kJ;
  double w = 0.0, integ = 0.0;  // the recurrence, with ω_ref = 1
  for (int k = 0; k < 400; ++k) {
    shaft.advance(loop.step(1.0, shaft.omega, dt), dt);
    const double e = 1.0 - w;
    const double torque = kp * e + integ;
    integ += ki * e * h;
    w += torque * h / kJ;
    ASSERT_NEAR(shaft.omega, w, 1e-12) << k;
  }
  EXPECT_NEAR(shaft.omega, 1.0, 1e-9);
}

TEST(canopen_SpeedLoop, RefusesConfigurationsBeyondTheSafeBound) {
  // ω_c·period at 1 % above / below the safe bound, for two dampings.
  for (const double zeta : {1.0, 2.0}) {
    const std::int64_t period = 250 * kUs;
    const double f_safe = speed_loop_safe_bound(zeta) / (2.0 * std::numbers::pi * 250e-6);
    SpeedLoopConfig c = loop_config(period, zeta);
    c.bandwidth_hz = 0.99 * f_safe;
    EXPECT_EQ(refusal([&] { SpeedLoop l(c); }), "") << zeta;
    c.bandwidth_hz = 1.01 * f_safe;
    const std::string m = refusal([&] { SpeedLoop l(c); });
    EXPECT_NE(m.find("bandwidth_hz"), std::string::npos) << m;
    EXPECT_NE(m.find("period_ns"), std::string::npos) << m;
  }
  struct Row {
    void (*edit)(SpeedLoopConfig&);
    const char* field;
  };
  const Row rows[] = {
      {[](SpeedLoopConfig& c) { c.inertia_kgm2 = 0.0; }, "inertia_kgm2"},
      {[](SpeedLoopConfig& c) { c.inertia_kgm2 = NAN; }, "inertia_kgm2"},
      {[](SpeedLoopConfig& c) { c.bandwidth_hz = -1.0; }, "bandwidth_hz"},
      {[](SpeedLoopConfig& c) { c.damping = 0.0; }, "damping"},
      {[](SpeedLoopConfig& c) { c.torque_limit_nm = -1.0; }, "torque_limit_nm"},
      {[](SpeedLoopConfig& c) { c.torque_limit_nm = INFINITY; }, "torque_limit_nm"},
      {[](SpeedLoopConfig& c) { c.period_ns = 0; }, "period_ns"},
  };
  for (const Row& r : rows) {
    SpeedLoopConfig c = loop_config(100 * kUs);
    r.edit(c);
    EXPECT_NE(refusal([&] { validate(c); }).find(r.field), std::string::npos) << r.field;
  }
  // configure() refusing leaves the loop as it was.
  SpeedLoop loop(loop_config(100 * kUs));
  SpeedLoopConfig bad = loop_config(100 * kUs);
  bad.bandwidth_hz = 1e4;
  EXPECT_THROW(loop.configure(bad), std::invalid_argument);
  EXPECT_EQ(loop.config().bandwidth_hz, kBandwidthHz);
  EXPECT_DOUBLE_EQ(loop.kp(), 2.0 * kWc * kJ);
  EXPECT_DOUBLE_EQ(loop.ki(), kWc * kWc * kJ);
}

// ---- SpeedStatus ----

TEST(canopen_SpeedStatus, TargetReachedOnlyAfterTheWindowTime) {
  // Window 0.5 rad/s for 10 ms, samples every 1 ms: the bit is set on the sample 10 ms after the
  // first one inside, cleared by the first one outside; a new target restarts the time.
  SpeedStatus s({0.5, 10 * kMs, 0.0, 0});
  const double target = 100.0;
  for (int k = 0; k < 5; ++k) {
    s.update(98.0 + 0.1 * k, target, kMs);  // 98.0 .. 98.4: outside
    EXPECT_FALSE(s.target_reached());
  }
  for (int k = 0; k <= 20; ++k) {
    s.update(k % 2 ? 100.5 : 99.5, target, kMs);  // on the window's edges: inside
    EXPECT_EQ(s.target_reached(), k >= 10) << k;
    EXPECT_EQ(s.bits() & kStatusTargetReached, k >= 10 ? kStatusTargetReached : 0) << k;
  }
  s.update(100.6, target, kMs);
  EXPECT_FALSE(s.target_reached());
  for (int k = 0; k <= 10; ++k) {
    s.update(100.0, target, kMs);
    EXPECT_EQ(s.target_reached(), k >= 10) << k;
  }
  // A new target, the speed still inside the window: the time starts again.
  s.update(100.0, 100.2, kMs);
  EXPECT_FALSE(s.target_reached());
  for (int k = 1; k <= 10; ++k) {
    s.update(100.0, 100.2, kMs);
    EXPECT_EQ(s.target_reached(), k >= 10) << k;
  }
  // The time adds up over irregular steps (3 + 4 + 3 ms = 10 ms).
  s.reset();
  EXPECT_FALSE(s.target_reached());
  s.update(100.0, 100.0, 50 * kMs);
  s.update(100.0, 100.0, 3 * kMs);
  s.update(100.0, 100.0, 4 * kMs);
  EXPECT_FALSE(s.target_reached());
  s.update(100.0, 100.0, 3 * kMs);
  EXPECT_TRUE(s.target_reached());
  s.update(NAN, 100.0, kMs);
  EXPECT_FALSE(s.target_reached());
  // Window time 0: at once.
  SpeedStatus now({0.5, 0, 0.0, 0});
  now.update(100.4, 100.0, kMs);
  EXPECT_TRUE(now.target_reached());
}

TEST(canopen_SpeedStatus, SpeedZeroBelowTheThresholdForTheThresholdTime) {
  SpeedStatus at_once({0.1, 0, 0.2, 0});
  at_once.update(0.25, 10.0, kMs);
  EXPECT_FALSE(at_once.speed_zero());
  at_once.update(-0.2, 10.0, kMs);
  EXPECT_TRUE(at_once.speed_zero());
  EXPECT_EQ(at_once.bits(), kStatusSpeedZero);
  at_once.update(0.2, 0.2, kMs);  // both bits
  EXPECT_EQ(at_once.bits(), kStatusSpeedZero | kStatusTargetReached);

  SpeedStatus timed({0.1, 0, 0.2, 5 * kMs});
  for (int k = 0; k <= 8; ++k) {
    timed.update(0.1, 10.0, kMs);
    EXPECT_EQ(timed.speed_zero(), k >= 5) << k;
  }
  timed.update(0.3, 10.0, kMs);
  EXPECT_FALSE(timed.speed_zero());
}

TEST(canopen_SpeedStatus, RefusesNegativeOrNonFiniteValues) {
  EXPECT_NE(refusal([] {
              SpeedStatus s({-0.1, 0, 0.1, 0});
            }).find("velocity_window_radps"),
            std::string::npos);
  EXPECT_NE(refusal([] {
              SpeedStatus s({0.1, -1, 0.1, 0});
            }).find("window_time_ns"),
            std::string::npos);
  EXPECT_NE(refusal([] {
              SpeedStatus s({0.1, 0, NAN, 0});
            }).find("velocity_threshold_radps"),
            std::string::npos);
  EXPECT_NE(refusal([] {
              SpeedStatus s({0.1, 0, 0.1, -1});
            }).find("threshold_time_ns"),
            std::string::npos);
}

// ---- real-time safety ----

TEST(canopen_SpeedLoop, CyclicCallsDoNotAllocate) {
  VelocityProfile profile({50.0, 100.0});
  CsvReference csv;
  SpeedLoop loop(loop_config(250 * kUs, 1.0, 10.0));
  SpeedStatus status({0.5, 10 * kMs, 0.2, 5 * kMs});
  LoopShaft shaft{kJ, 0.1};
  double sum = 0.0;
  const test::AllocationGuard guard;
  for (int k = 0; k < 20'000; ++k) {
    if (k % 4000 == 0) profile.set_target(k % 8000 == 0 ? 80.0 : -40.0);
    if (k == 10'000) profile.set_limits({20.0, 40.0});
    if (k == 15'000) loop.set_torque_limit(5.0);
    const double ref = profile.step(250 * kUs);
    csv.set(ref);
    const double torque = loop.step(csv.reference(), shaft.omega, 250 * kUs);
    shaft.advance(torque, 250 * kUs);
    status.update(shaft.omega, profile.target(), 250 * kUs);
    sum += torque + status.bits() + (loop.limited() ? 1.0 : 0.0);
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(std::isfinite(sum));
  loop.reset(shaft.omega, loop.torque());
  profile.reset(shaft.omega);
  status.reset();
  EXPECT_EQ(guard.count(), 0u);
}

}  // namespace
}  // namespace wtsim::canopen
