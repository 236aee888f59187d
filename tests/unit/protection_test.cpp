// The controller core's protective logic (protection.hpp), cycle by cycle against what it
// documents: limits, trips, the latched fault's ramp, the explicit reset.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "../support/alloc_counter.hpp"
#include "wtsim/control/controller_core.hpp"

namespace wtsim::control {
namespace {

constexpr double kT = 0.04;
constexpr double kJs = 0.72;

// Strategy none (u = Delta T) under the linear input Delta T = A sin(2 pi f t): the command is
// known in closed form, so every limit can be checked against it.
ControllerConfig linear(double amplitude, double frequency_hz,
                        StrategyKind k = StrategyKind::kNone) {
  ControllerConfig c;
  c.design.period_s = kT;
  c.design.shaft_inertia_kgm2 = kJs;
  c.design.delay_cycles = 4;
  c.design.delay_fraction = 0.5;
  c.design.multiple = 10.0;
  c.strategy = k;
  c.input = ControllerConfig::Input::kTorqueSine;
  c.sine_amplitude_nm = amplitude;
  c.sine_frequency_hz = frequency_hz;
  ProtectionConfig& p = c.protection;
  p.torque_limit_nm = 1e6;
  p.torque_rate_limit_nmps = 1e9;
  p.max_saturated_cycles = 0;
  p.overspeed_radps = 1e4;
  p.underspeed_radps = -1e4;
  p.frozen_sensor_cycles = 0;
  p.fault_ramp_s = 0.2;
  return c;
}

double sine(double a, double f, int k) {
  return a * std::sin(2.0 * std::numbers::pi * f * k * kT);
}

model::FeedbackMsg feedback(double speed, double applied = 0.0, std::uint8_t status = 0) {
  return {speed, applied, 0.0, status};
}

struct Runner {
  explicit Runner(const ControllerConfig& c) : core(c, nullptr, nullptr) { core.reset(0.0, 0.0); }
  model::CommandMsg cycle(int k, const model::FeedbackMsg& fb, bool fresh = true) {
    return core.step(fb, fresh, k * kT, rec);
  }
  ControllerCore core;
  ControlRecord rec;
};

TEST(Protection, TorqueLimitClampsBothTorques) {
  ControllerConfig c = linear(100.0, 1.0);
  c.protection.torque_limit_nm = 60.0;
  Runner r(c);
  int limited = 0;
  for (int k = 0; k < 100; ++k) {
    const model::CommandMsg m = r.cycle(k, feedback(10.0));
    const double want = std::clamp(sine(100.0, 1.0, k), -60.0, 60.0);
    ASSERT_NEAR(m.drive_torque_nm, want, 1e-12 * 100.0) << k;
    if (std::abs(want) == 60.0) {
      ASSERT_EQ(std::abs(m.drive_torque_nm), 60.0) << k;
    }
    ASSERT_EQ(bool(r.rec.flags & kRecordLimited), std::abs(sine(100.0, 1.0, k)) > 60.0) << k;
    limited += std::abs(sine(100.0, 1.0, k)) > 60.0;
  }
  EXPECT_EQ(r.core.protection_stats().limited_cycles, static_cast<std::uint64_t>(limited));
  EXPECT_GT(limited, 0);
  EXPECT_FALSE(r.core.faulted());  // max_saturated_cycles 0: limiting alone never trips
}

TEST(Protection, RateLimitBoundsEveryChange) {
  ControllerConfig c = linear(100.0, 2.0);      // up to 2 pi f A T = 50 N m a cycle
  c.protection.torque_rate_limit_nmps = 500.0;  // 20 N m a cycle
  Runner r(c);
  double last = 0.0;
  int limited = 0;
  for (int k = 0; k < 200; ++k) {
    const model::CommandMsg m = r.cycle(k, feedback(10.0));
    if (k > 0) {
      ASSERT_LE(std::abs(m.drive_torque_nm - last), 20.0 + 1e-9) << k;
    }
    limited += (r.rec.flags & kRecordLimited) != 0;
    last = m.drive_torque_nm;
  }
  EXPECT_GT(limited, 20);
}

TEST(Protection, SaturationTripsOnTheLeakyCount) {
  {  // limited in every cycle from the second (the sine stays positive until k = 41): the fault
     // latches on the 25th limited cycle
    ControllerConfig c = linear(100.0, 0.3);
    c.protection.torque_rate_limit_nmps = 1e-3;
    c.protection.max_saturated_cycles = 25;
    Runner r(c);
    for (int k = 0; k <= 25; ++k) {
      r.cycle(k, feedback(10.0));
      ASSERT_EQ(r.core.faulted(), k == 25) << k;
    }
    EXPECT_EQ(r.core.fault(), FaultCause::kTorqueSaturated);
    EXPECT_DOUBLE_EQ(r.core.fault_time(), 25 * kT);
  }
  // f = 1/(12 T): |sin| over a period is 0, .5, .87, 1, .87, .5, ... A limit of 0.9 A limits two
  // cycles in twelve (never trips); 0.6 A limits six in twelve (trips).
  for (const auto& [fraction_of_a, trips] : {std::pair{0.9, false}, std::pair{0.6, true}}) {
    ControllerConfig c = linear(100.0, 1.0 / (12 * kT));
    c.protection.torque_limit_nm = 100.0 * fraction_of_a;
    c.protection.max_saturated_cycles = 25;
    Runner r(c);
    for (int k = 0; k < 1200 && !r.core.faulted(); ++k) r.cycle(k, feedback(10.0));
    EXPECT_EQ(r.core.faulted(), trips) << fraction_of_a;
    if (!trips) {
      EXPECT_EQ(r.core.protection_stats().limited_cycles, 200u);
    }
  }
}

TEST(Protection, OverspeedLatchesAndRampsLinearlyToZero) {
  ControllerConfig c = linear(50.0, 0.5);
  c.protection.overspeed_radps = 100.0;
  Runner r(c);
  for (int k = 0; k < 10; ++k) r.cycle(k, feedback(99.0));
  const double d0 = r.rec.drive_torque_nm;
  ASSERT_NE(d0, 0.0);
  ASSERT_FALSE(r.core.faulted());
  // Over the limit at k = 10: the ramp's first step goes out in the same cycle.
  for (int n = 1; n <= 8; ++n) {
    const model::CommandMsg m = r.cycle(9 + n, feedback(n == 1 ? 100.5 : 50.0));
    ASSERT_EQ(r.core.fault(), FaultCause::kOverspeed);
    ASSERT_TRUE(r.rec.flags & kRecordFaulted);
    const double x = std::max(0.0, 1.0 - n * kT / 0.2);
    ASSERT_NEAR(m.drive_torque_nm, d0 * x, 1e-12) << n;
    ASSERT_EQ(m.control, x > 0.0 ? model::kControlEnable : 0) << n;
    ASSERT_EQ(r.core.stopped(), n >= 5) << n;
  }
  EXPECT_DOUBLE_EQ(r.core.fault_time(), 10 * kT);
  // Latched: back in range, nothing changes without a reset.
  for (int k = 18; k < 40; ++k) {
    const model::CommandMsg m = r.cycle(k, feedback(50.0));
    ASSERT_EQ(m.drive_torque_nm, 0.0);
    ASSERT_EQ(m.control, 0);
  }
  EXPECT_EQ(r.core.protection_stats().faults, 1u);
}

TEST(Protection, UnderspeedWithoutRampIsZeroAtOnce) {
  ControllerConfig c = linear(50.0, 0.5);
  c.protection.underspeed_radps = 5.0;
  c.protection.fault_ramp_s = 0.0;
  Runner r(c);
  for (int k = 0; k < 5; ++k) r.cycle(k, feedback(6.0));
  const model::CommandMsg m = r.cycle(5, feedback(4.9));
  EXPECT_EQ(r.core.fault(), FaultCause::kUnderspeed);
  EXPECT_EQ(m.drive_torque_nm, 0.0);
  EXPECT_EQ(m.generator_torque_nm, 0.0);
  EXPECT_EQ(m.control, 0);
  EXPECT_TRUE(r.core.stopped());
}

// The unit on its own: its phase walks running -> ramping -> stopped, and only clear_fault()
// brings it back; the speed trips are armed only when speed_trips says so.
TEST(Protection, PhaseRunningRampingStoppedAndBack) {
  ProtectionConfig pc;
  pc.overspeed_radps = 100.0;
  pc.fault_ramp_s = 3 * kT;
  Protection p(pc, kT, kJs);
  p.reset(50.0);
  EXPECT_EQ(p.phase(), ProtectionPhase::kRunning);
  bool limited = true;
  const model::CommandMsg m = p.limit(30.0, 10.0, 0.0, &limited);
  EXPECT_FALSE(limited);
  EXPECT_EQ(m.drive_torque_nm, 30.0);
  EXPECT_TRUE(p.check_feedback(feedback(101.0), true, kT));
  EXPECT_EQ(p.phase(), ProtectionPhase::kRamping);
  EXPECT_EQ(p.fault(), FaultCause::kOverspeed);
  EXPECT_EQ(to_string(p.phase()), "ramping");
  EXPECT_NEAR(p.ramp_down().drive_torque_nm, 20.0, 1e-12);  // 30 (1 - 1/3)
  EXPECT_NEAR(p.ramp_down().drive_torque_nm, 10.0, 1e-12);
  EXPECT_EQ(p.phase(), ProtectionPhase::kRamping);
  EXPECT_EQ(p.ramp_down().control, 0);
  EXPECT_EQ(p.phase(), ProtectionPhase::kStopped);
  p.raise(FaultCause::kDriveFault, 1.0);  // the first cause is kept
  EXPECT_EQ(p.fault(), FaultCause::kOverspeed);
  EXPECT_TRUE(p.clear_fault());
  EXPECT_EQ(p.phase(), ProtectionPhase::kRunning);
  EXPECT_FALSE(p.clear_fault());
  EXPECT_EQ(p.stats().faults, 1u);
  EXPECT_EQ(p.stats().resets, 1u);

  pc.speed_trips = false;
  Protection q(pc, kT, kJs);
  q.reset(0.0);
  EXPECT_TRUE(q.check_feedback(feedback(5000.0), true, 0.0));
  EXPECT_TRUE(q.check_feedback(feedback(-5000.0), true, kT));
  EXPECT_EQ(q.phase(), ProtectionPhase::kRunning);
}

TEST(Protection, FaultCauseNamesRoundTrip) {
  for (FaultCause c : kAllFaultCauses) EXPECT_EQ(parse_fault_cause(to_string(c)), c);
  EXPECT_FALSE(parse_fault_cause("none").has_value());
  EXPECT_FALSE(parse_fault_cause("overspeeed").has_value());
}

TEST(Protection, MissingFeedbackHeldThenLatched) {
  ControllerConfig c = linear(10.0, 1.0, StrategyKind::kSuppressor);
  c.protection.max_missing_feedback = 5;
  Runner r(c);
  r.cycle(0, feedback(12.5, 1.0));
  // Four missing: the last good speed is held, counted; a good one resets the count.
  for (int round = 0; round < 3; ++round) {
    for (int k = 1; k <= 4; ++k) {
      r.cycle(round * 5 + k, feedback(999.0), false);
      ASSERT_EQ(r.rec.speed_radps, 12.5);
      ASSERT_TRUE(r.rec.flags & kRecordFeedbackHeld);
      ASSERT_FALSE(r.core.faulted());
    }
    r.cycle(round * 5 + 5, feedback(12.5, 1.0));
    ASSERT_FALSE(r.rec.flags & kRecordFeedbackHeld);
  }
  EXPECT_EQ(r.core.protection_stats().feedback_held, 12u);
  for (int k = 16; k <= 20; ++k) r.cycle(k, feedback(0.0), false);
  EXPECT_EQ(r.core.fault(), FaultCause::kFeedbackMissing);
  EXPECT_DOUBLE_EQ(r.core.fault_time(), 20 * kT);
}

TEST(Protection, NonFiniteFeedbackIsRejectedAndHeld) {
  Runner r(linear(10.0, 1.0, StrategyKind::kSuppressor));
  r.cycle(0, feedback(20.0));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const auto& fb :
       {feedback(nan), feedback(20.0, nan), feedback(std::numeric_limits<double>::infinity())}) {
    const model::CommandMsg m = r.cycle(1, fb);
    EXPECT_EQ(r.rec.speed_radps, 20.0);
    EXPECT_TRUE(std::isfinite(m.drive_torque_nm));
    EXPECT_TRUE(r.rec.flags & kRecordFeedbackHeld);
  }
  EXPECT_EQ(r.core.protection_stats().feedback_invalid, 3u);
  EXPECT_FALSE(r.core.faulted());
}

TEST(Protection, NonFiniteInTheLoopNeverReachesTheBus) {
  // Two finite speeds whose difference overflows: the acceleration estimate is -inf.
  ControllerConfig c = linear(10.0, 1.0, StrategyKind::kSuppressor);
  c.protection.overspeed_radps = std::numeric_limits<double>::max();
  c.protection.underspeed_radps = -std::numeric_limits<double>::max();
  Runner r(c);
  r.cycle(0, feedback(1e308));
  const double before = r.rec.drive_torque_nm;
  const model::CommandMsg m = r.cycle(1, feedback(-1e308));
  EXPECT_EQ(r.core.fault(), FaultCause::kNonFinite);
  EXPECT_TRUE(std::isfinite(m.drive_torque_nm));
  EXPECT_NEAR(m.drive_torque_nm, before * (1.0 - kT / 0.2), 1e-12);  // the ramp from before
  for (int k = 2; k < 10; ++k)
    ASSERT_TRUE(std::isfinite(r.cycle(k, feedback(1.0)).drive_torque_nm));
}

TEST(Protection, DriveFaultLatchesAtOnce) {
  Runner r(linear(10.0, 1.0));
  r.cycle(0, feedback(1.0, 0.0, model::kStatusEnabled));
  EXPECT_FALSE(r.core.faulted());
  r.cycle(1, feedback(1.0, 0.0, model::kStatusFault));
  EXPECT_EQ(r.core.fault(), FaultCause::kDriveFault);
}

TEST(Protection, FrozenSensorNeedsTorqueThatShouldMoveIt) {
  for (const double applied : {10.0, 0.0}) {
    ControllerConfig c = linear(10.0, 1.0);
    c.protection.frozen_sensor_cycles = 25;
    c.protection.frozen_min_change_radps = 0.01;  // 10 N m moves it 0.56 rad/s a cycle
    Runner r(c);
    r.cycle(0, feedback(30.0, applied));
    for (int k = 1; k <= 30; ++k) {
      r.cycle(k, feedback(30.0, applied));
      if (applied > 0.0) {
        ASSERT_EQ(r.core.faulted(), k >= 25) << k;
      }
    }
    if (applied > 0.0) {
      EXPECT_EQ(r.core.fault(), FaultCause::kSensorFrozen);
      EXPECT_DOUBLE_EQ(r.core.fault_time(), 25 * kT);
    } else {
      EXPECT_FALSE(r.core.faulted());  // a shaft at rest under no torque may read constant
    }
  }
}

TEST(Protection, FirstCauseIsKept) {
  ControllerConfig c = linear(10.0, 1.0);
  c.protection.overspeed_radps = 100.0;
  Runner r(c);
  r.cycle(0, feedback(101.0, 0.0, model::kStatusFault));  // drive fault, then overspeed
  EXPECT_EQ(r.core.fault(), FaultCause::kDriveFault);
  r.core.raise_fault(FaultCause::kOverruns, 0.04);
  EXPECT_EQ(r.core.fault(), FaultCause::kDriveFault);
  EXPECT_EQ(r.core.protection_stats().faults, 1u);
}

TEST(Protection, ResetReinitialisesFiltersAndClearsTheDrive) {
  // A suppressor driven by feedback, faulted by a non-finite estimate (its filters poisoned),
  // reset at t_r: from there its commands are those of a new core started in the steady state
  // at (t_r, the last good speed), to the bit; the first carries the drive's reset bit.
  ControllerConfig c = linear(10.0, 0.7, StrategyKind::kSuppressor);
  c.protection.overspeed_radps = std::numeric_limits<double>::max();
  c.protection.underspeed_radps = -std::numeric_limits<double>::max();
  Runner r(c);
  auto speed = [](int k) { return 20.0 + 0.3 * std::sin(0.21 * k); };
  for (int k = 0; k < 50; ++k) r.cycle(k, feedback(speed(k)));
  r.cycle(50, feedback(1e308));
  r.cycle(51, feedback(-1e308));
  ASSERT_EQ(r.core.fault(), FaultCause::kNonFinite);
  for (int k = 52; k < 60; ++k) r.cycle(k, feedback(speed(k)));
  ASSERT_TRUE(r.core.stopped());

  EXPECT_FALSE(Runner(c).core.reset_fault(0.0));  // nothing to leave
  ASSERT_TRUE(r.core.reset_fault(60 * kT));
  ControllerCore fresh(c, nullptr, nullptr);
  fresh.reset(60 * kT, speed(59));
  ControlRecord rec;
  for (int k = 60; k < 160; ++k) {
    const model::CommandMsg a = r.cycle(k, feedback(speed(k)));
    const model::CommandMsg b = fresh.step(feedback(speed(k)), true, k * kT, rec);
    ASSERT_EQ(a.drive_torque_nm, b.drive_torque_nm) << k;
    ASSERT_EQ(a.control,
              k == 60 ? (model::kControlEnable | model::kControlResetFault) : model::kControlEnable)
        << k;
  }
  EXPECT_FALSE(r.core.faulted());
  EXPECT_EQ(r.core.protection_stats().resets, 1u);
}

TEST(Protection, DriveResetBitGoesOutOnceWithoutAFault) {
  // wtsim-controller --reset-drive-fault: the first command asks the drive to clear its latched
  // fault; the controller itself was not faulted and runs on.
  Runner r(linear(10.0, 1.0));
  r.core.request_drive_reset();
  EXPECT_EQ(r.cycle(0, feedback(1.0)).control, model::kControlEnable | model::kControlResetFault);
  EXPECT_EQ(r.cycle(1, feedback(1.0)).control, model::kControlEnable);
  EXPECT_FALSE(r.core.faulted());
  EXPECT_EQ(r.core.protection_stats().resets, 0u);
}

TEST(Protection, CycleAllocatesNothing) {
  ControllerConfig c = linear(100.0, 1.0, StrategyKind::kSuppressor);
  c.protection.torque_limit_nm = 50.0;
  c.protection.max_missing_feedback = 3;
  Runner r(c);
  r.cycle(0, feedback(1.0));
  test::AllocationGuard guard;
  for (int k = 1; k < 500; ++k) {
    r.cycle(k, feedback(1.0 + 1e-3 * k), k % 7 != 0);
    if (k == 300) r.core.raise_fault(FaultCause::kOverruns, k * kT);
    if (k == 400) r.core.reset_fault(k * kT);
  }
  EXPECT_EQ(guard.count(), 0u);
}

TEST(Protection, InvalidConfigurationIsRefused) {
  ControllerConfig c = linear(1.0, 1.0);
  c.protection.underspeed_radps = 10.0;
  c.protection.overspeed_radps = 5.0;
  EXPECT_THROW(ControllerCore(c, nullptr, nullptr), std::invalid_argument);
  c = linear(1.0, 1.0);
  c.protection.torque_limit_nm = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ControllerCore(c, nullptr, nullptr), std::invalid_argument);
  c = linear(1.0, 1.0);
  c.protection.max_missing_feedback = 0;
  EXPECT_THROW(ControllerCore(c, nullptr, nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace wtsim::control
