// EmulatorCore: the delay line, the zero-order hold and the shaft, against closed forms; the two
// machines' channels; the direct changes; the injected faults; the configuration's checks.

#include "wtsim/emulator/emulator_core.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace wtsim::emulator {
namespace {

constexpr double kT = 0.04;  // period
constexpr double kJ = 0.72;  // J_s
constexpr double kD = 0.18;  // (k0 + lambda0) T = 4.5 T
constexpr double kEps = 1e-12;

EmulatorConfig config() {
  EmulatorConfig c;
  c.period_s = kT;
  c.inertia_kgm2 = kJ;
  c.viscous_friction_nms = 0.0;
  c.delay_s = kD;
  c.substep_s = 1e-3;
  return c;
}

// SYNC k at k T, then the drives' actuation at that SYNC (the RPDOs of cycle k - 1).
void sync_and_actuate(EmulatorCore& e, int k, double drive_nm, double generator_nm = 0.0,
                      unsigned mask = kDrive) {
  const double t = k * kT;
  (void)e.on_sync(t);
  e.on_actuated(drive_nm, generator_nm, mask, t);
}

TEST(EmulatorCore, AppliesAtThePreviousSyncPlusTheDelayAndHolds) {
  EmulatorCore e(config());
  (void)e.on_sync(0.0);  // SYNC of cycle 0, which computes 7.2 N m
  (void)e.on_sync(kT);   // SYNC 1: the drive actuates cycle 0's RPDO
  e.on_actuated(7.2, 0.0, kDrive, kT);
  // In effect at SYNC 0 + d, not at SYNC 1 + d.
  e.advance_to(kD - 1e-6);
  EXPECT_EQ(e.drive_torque(), 0.0);
  EXPECT_EQ(e.applied_torque(), 0.0);
  EXPECT_EQ(e.speed(), 0.0);
  e.advance_to(kD);
  EXPECT_EQ(e.drive_torque(), 7.2);
  EXPECT_EQ(e.applied_torque(), 7.2);
  // Held: w(t) = tau/J (t - d) for as long as nothing else acts.
  for (const double t : {0.2, 0.5, 1.0, 3.0}) {
    e.advance_to(t);
    EXPECT_EQ(e.applied_torque(), 7.2);
    EXPECT_NEAR(e.speed(), 7.2 / kJ * (t - kD), 1e-10) << t;  // rounding over the sub-steps
  }
  EXPECT_EQ(e.applied_delay().count(), 1u);
  EXPECT_NEAR(e.applied_delay().min(), kD, kEps);
  EXPECT_NEAR(e.applied_delay().max(), kD, kEps);
  EXPECT_EQ(e.stats().commands_late, 0u);
  EXPECT_EQ(e.stats().actuations, 1u);
  EXPECT_EQ(e.stats().syncs, 2u);
}

TEST(EmulatorCore, FirstActuationCountsFromOnePeriodBack) {
  // At the first SYNC there is no SYNC before: the cycle that computed the torque is taken to be
  // one period earlier.
  EmulatorCore e(config());
  (void)e.on_sync(0.0);
  e.on_actuated(1.0, 0.0, kDrive, 0.0);
  e.advance_to(kD - kT - 1e-6);
  EXPECT_EQ(e.drive_torque(), 0.0);
  e.advance_to(kD - kT);
  EXPECT_EQ(e.drive_torque(), 1.0);
  EXPECT_NEAR(e.applied_delay().max(), kD, kEps);
}

TEST(EmulatorCore, ShaftFollowsThePiecewiseConstantTorqueExactly) {
  // A torque sequence u_k actuated at SYNC k + 1 acts on [k T + d, (k + 1) T + d), the initial
  // torque before d: w(t) = w0 + (1/J) integral of the held torque, segment by segment.
  EmulatorConfig c = config();
  c.initial_speed_radps = 3.0;
  c.initial_torque_nm = -1.5;  // held until the first actuated torque acts
  EmulatorCore e(c);
  const int n = 50;
  std::vector<double> u(n);
  for (int k = 0; k < n; ++k) u[k] = 10.0 * std::sin(0.3 * k) + 0.25 * k;
  // The held torque at time t and its integral, in closed form.
  auto torque_integral = [&](double t) {
    double integral = 0.0, from = 0.0, tau = c.initial_torque_nm;
    for (int k = 0; k < n - 1; ++k) {  // u_k acts from k T + d (actuated at SYNC k + 1)
      const double at = k * kT + kD;
      if (at >= t) break;
      integral += tau * (at - from);
      from = at;
      tau = u[k];
    }
    return integral + tau * (t - from);
  };
  for (int k = 0; k < n; ++k) {
    const double t = k * kT;
    const auto s = e.on_sync(t);
    ASSERT_TRUE(s);
    EXPECT_NEAR(s->speed_radps, c.initial_speed_radps + torque_integral(t) / kJ, 1e-10) << k;
    if (k > 0) e.on_actuated(u[k - 1], 0.0, kDrive, t);
    // Between SYNCs too.
    e.advance_to(t + 0.0137);
    EXPECT_NEAR(e.speed(), c.initial_speed_radps + torque_integral(t + 0.0137) / kJ, 1e-10) << k;
  }
  EXPECT_NEAR(e.applied_delay().min(), kD, kEps);
  EXPECT_NEAR(e.applied_delay().max(), kD, kEps);
}

TEST(EmulatorCore, ViscousFrictionFollowsTheExponentialClosedForm) {
  // J w' = tau - b w:  w(t) = tau/b + (w(t0) - tau/b) exp(-b (t - t0)/J) for tau constant.
  EmulatorConfig c = config();
  c.viscous_friction_nms = 0.36;  // J/b = 2 s
  c.initial_speed_radps = 10.0;
  EmulatorCore e(c);
  const double b = c.viscous_friction_nms;
  (void)e.on_sync(0.0);
  (void)e.on_sync(kT);
  e.on_actuated(18.0, 0.0, kDrive, kT);  // in effect at d
  auto closed = [&](double t) {
    if (t <= kD) return 10.0 * std::exp(-b / kJ * t);
    const double w_d = 10.0 * std::exp(-b / kJ * kD);
    const double w_inf = 18.0 / b;
    return w_inf + (w_d - w_inf) * std::exp(-b / kJ * (t - kD));
  };
  for (const double t : {0.1, kD, 0.25, 1.0, 4.0, 20.0}) {
    e.advance_to(t);
    EXPECT_NEAR(e.speed(), closed(t), 1e-11 * std::abs(closed(t))) << t;
  }
  EXPECT_NEAR(e.speed(), 18.0 / b, 0.01);  // ~10 time constants: at the final value
}

TEST(EmulatorCore, LateActuationIsAppliedAtOnceAndCounted) {
  EmulatorCore e(config());
  (void)e.on_sync(0.0);
  (void)e.on_sync(1.0);  // SYNCs 1 s apart: SYNC 0 + d has passed
  e.on_actuated(5.0, 0.0, kDrive, 1.0);
  EXPECT_EQ(e.drive_torque(), 5.0);  // at once, not later
  EXPECT_EQ(e.stats().commands_late, 1u);
  EXPECT_NEAR(e.applied_delay().max(), 1.0, kEps);  // from SYNC 0 to when it took effect
  e.advance_to(1.5);
  EXPECT_NEAR(e.speed(), 5.0 / kJ * 0.5, 1e-12);

  // delay = one period with jitter: every torque whose instant comes before its SYNC is late,
  // and takes effect at that SYNC.
  EmulatorConfig c = config();
  c.delay_s = kT;
  c.faults.delay_jitter_s = 0.004;
  c.faults.seed = 11;
  EmulatorCore j(c);
  int late = 0;
  for (int k = 0; k < 2000; ++k) {
    const std::uint64_t before = j.stats().commands_late;
    const double tau = static_cast<double>(k + 1);
    sync_and_actuate(j, k, tau);
    if (j.stats().commands_late > before) {
      ++late;
      EXPECT_EQ(j.drive_torque(), tau) << k;  // in effect at its SYNC
    }
  }
  EXPECT_EQ(j.stats().commands_late, static_cast<std::uint64_t>(late));
  // Half of a symmetric jitter falls before the SYNC: Binomial(1999, 0.5), sd 22.
  EXPECT_GT(late, 1000 - 150);
  EXPECT_LT(late, 1000 + 150);
  EXPECT_GE(j.applied_delay().min(), kT - 1e-12);  // a late torque waits for its SYNC
}

TEST(EmulatorCore, MaskSelectsTheChannelsAndTheNetIsDriveMinusGenerator) {
  EmulatorCore e(config());
  (void)e.on_sync(0.0);
  (void)e.on_sync(kT);
  e.on_actuated(10.0, 4.0, kDrive | kGenerator, kT);  // at d
  (void)e.on_sync(2 * kT);
  e.on_actuated(20.0, 99.0, kDrive, 2 * kT);  // at d + T: drive only
  (void)e.on_sync(3 * kT);
  e.on_actuated(99.0, 1.0, kGenerator, 3 * kT);  // at d + 2T: generator only
  (void)e.on_sync(4 * kT);
  e.on_actuated(50.0, 50.0, 0u, 4 * kT);  // nothing
  e.on_actuated(50.0, 50.0, 4u, 4 * kT);  // no such machine: nothing
  EXPECT_EQ(e.stats().actuations, 3u);

  struct Expect {
    double t, drive, generator;
  };
  for (const Expect x :
       {Expect{kD - 1e-6, 0.0, 0.0}, Expect{kD, 10.0, 4.0}, Expect{kD + kT, 20.0, 4.0},
        Expect{kD + 2 * kT, 20.0, 1.0}, Expect{kD + 3 * kT, 20.0, 1.0}, Expect{2.0, 20.0, 1.0}}) {
    e.advance_to(x.t);
    EXPECT_EQ(e.drive_torque(), x.drive) << x.t;
    EXPECT_EQ(e.generator_torque(), x.generator) << x.t;
    EXPECT_EQ(e.applied_torque(), x.drive - x.generator) << x.t;
  }
  // The shaft integrates the net: 6 N m for T, 16 N m for T, then 19 N m.
  EXPECT_NEAR(e.speed(), (6.0 * kT + 16.0 * kT + 19.0 * (2.0 - kD - 2 * kT)) / kJ, 1e-11);
  // The sample reports each machine's torque in effect.
  const auto s = e.on_sync(2.0);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->drive_torque_nm, 20.0);
  EXPECT_EQ(s->generator_torque_nm, 1.0);
}

TEST(EmulatorCore, SetNowActsAtOnceAndDropsOnlyThatMachinesPendingTorques) {
  EmulatorConfig c = config();
  c.initial_torque_nm = 3.0;
  EmulatorCore e(c);
  (void)e.on_sync(0.0);
  (void)e.on_sync(kT);
  e.on_actuated(10.0, 4.0, kDrive | kGenerator, kT);  // both at d
  (void)e.on_sync(2 * kT);
  e.on_actuated(0.0, 6.0, kGenerator, 2 * kT);  // generator at d + T
  (void)e.on_sync(3 * kT);
  e.on_actuated(12.0, 0.0, kDrive, 3 * kT);  // drive at d + 2T
  // The generator's own controller at 0.13 s: in effect at once; its pending torques are gone,
  // the drive's stay.
  e.set_now(kGenerator, 2.0, 0.13);
  EXPECT_EQ(e.generator_torque(), 2.0);
  EXPECT_EQ(e.drive_torque(), 3.0);
  EXPECT_EQ(e.applied_torque(), 1.0);
  EXPECT_EQ(e.stats().direct_changes, 1u);
  e.advance_to(kD);
  EXPECT_EQ(e.drive_torque(), 10.0);
  EXPECT_EQ(e.generator_torque(), 2.0);  // its 4 N m was dropped
  e.advance_to(kD + kT);
  EXPECT_EQ(e.generator_torque(), 2.0);  // its 6 N m too
  e.advance_to(kD + 2 * kT);
  EXPECT_EQ(e.drive_torque(), 12.0);
  // Speed: 3 - 0 until 0.13 s, 3 - 2 until d, 10 - 2 for 2T, then 12 - 2.
  e.advance_to(1.0);
  EXPECT_NEAR(e.speed(),
              (3.0 * 0.13 + 1.0 * (kD - 0.13) + 8.0 * 2 * kT + 10.0 * (1.0 - kD - 2 * kT)) / kJ,
              1e-10);

  // The drive's stop ramp: its pending torques dropped, the generator's kept.
  EmulatorCore f(config());
  (void)f.on_sync(0.0);
  (void)f.on_sync(kT);
  f.on_actuated(10.0, 4.0, kDrive | kGenerator, kT);
  f.set_now(kDrive, 0.0, 0.05);  // unchanged (0 already): not counted
  EXPECT_EQ(f.stats().direct_changes, 0u);
  f.advance_to(1.0);
  EXPECT_EQ(f.drive_torque(), 0.0);
  EXPECT_EQ(f.generator_torque(), 4.0);
  EXPECT_EQ(f.applied_torque(), -4.0);
}

TEST(EmulatorCore, FullDelayLineDropsAndCounts) {
  EmulatorConfig c = config();
  c.delay_s = 100.0;  // nothing takes effect for 100 s: every actuation waits
  EmulatorCore e(c);
  for (int k = 0; k < 200; ++k) sync_and_actuate(e, k, 1.0);
  EXPECT_EQ(e.stats().commands_dropped, 200u - EmulatorCore::kMaxPending);
}

TEST(EmulatorCore, DropsTheInjectedFractionOfFeedbacks) {
  for (const double f : {0.0, 0.1, 1.0}) {
    EmulatorConfig c = config();
    c.faults.drop_feedback_fraction = f;
    c.faults.seed = 5;
    EmulatorCore e(c);
    const int n = 20000;
    int dropped = 0;
    for (int k = 0; k < n; ++k) dropped += e.on_sync(k * kT).has_value() ? 0 : 1;
    EXPECT_EQ(e.stats().feedback_dropped, static_cast<std::uint64_t>(dropped));
    EXPECT_EQ(e.stats().syncs, static_cast<std::uint64_t>(n));
    // Binomial(n, f): within 5 standard deviations.
    const double sd = std::sqrt(n * f * (1.0 - f));
    EXPECT_NEAR(dropped, n * f, 5.0 * sd + 1e-9) << f;
  }
  // Seeded: the same seed drops the same cycles.
  EmulatorConfig c = config();
  c.faults.drop_feedback_fraction = 0.3;
  c.faults.seed = 42;
  EmulatorCore a(c), b(c);
  for (int k = 0; k < 500; ++k) {
    ASSERT_EQ(a.on_sync(k * kT).has_value(), b.on_sync(k * kT).has_value()) << k;
  }
}

TEST(EmulatorCore, BurstsDropExactlyTheirCycles) {
  EmulatorConfig c = config();
  c.faults.burst_start_s = 1.0;  // cycle 25
  c.faults.burst_cycles = 3;
  c.faults.burst_every_s = 2.0;  // cycles 25-27, 75-77, 125-127, 175-177
  EmulatorCore e(c);
  for (int k = 0; k < 200; ++k) {
    const bool dropped = !e.on_sync(k * kT).has_value();
    ASSERT_EQ(dropped, k >= 25 && (k - 25) % 50 < 3) << k;
  }
  EXPECT_EQ(e.stats().feedback_dropped, 12u);
  c.faults.burst_every_s = 0.0;  // once: cycles 25-27
  EmulatorCore once(c);
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(!once.on_sync(k * kT).has_value(), k >= 25 && k < 28) << k;
  }
  EXPECT_EQ(once.stats().feedback_dropped, 3u);
}

TEST(EmulatorCore, JitterStaysWithinItsBounds) {
  EmulatorConfig c = config();
  c.faults.delay_jitter_s = 0.004;
  c.faults.seed = 3;
  EmulatorCore e(c);
  const int n = 5000;
  for (int k = 0; k < n; ++k) sync_and_actuate(e, k, 1.0 + (k % 7));
  const dsp::Histogram& h = e.applied_delay();
  EXPECT_EQ(h.count(), static_cast<std::uint64_t>(n));
  EXPECT_GE(h.min(), kD - 0.004 - 1e-12);
  EXPECT_LE(h.max(), kD + 0.004 + 1e-12);
  EXPECT_GT(h.max() - h.min(), 0.0075);  // spread over the whole +-4 ms
  // Uniform: mean d, standard error 0.004/sqrt(3 n) = 3.3e-5 s.
  EXPECT_NEAR(h.mean(), kD, 2e-4);
  EXPECT_EQ(e.stats().commands_late, 0u);  // d - 4 ms is still after the actuation
}

TEST(EmulatorCore, FrozenSensorHoldsItsReadingWhileTheShaftMoves) {
  EmulatorConfig c = config();
  c.faults.freeze_speed_at_s = 1.98;  // between SYNC 49 (1.96 s) and SYNC 50 (2 s)
  c.initial_torque_nm = 7.2;          // 10 rad/s^2
  EmulatorCore e(c);
  double frozen = NAN;
  for (int k = 0; k < 100; ++k) {
    const double t = k * kT;
    const auto s = e.on_sync(t);
    ASSERT_TRUE(s);
    if (k < 50) {
      EXPECT_NEAR(s->speed_radps, 10.0 * t, 1e-10) << k;
    } else {
      if (k == 50) frozen = s->speed_radps;
      EXPECT_EQ(s->speed_radps, frozen) << k;
      EXPECT_EQ(s->drive_torque_nm, 7.2);
    }
  }
  EXPECT_NEAR(frozen, 10.0 * 2.0, 1e-10);         // the reading at the first SYNC from then on
  EXPECT_NEAR(e.speed(), 10.0 * 99 * kT, 1e-10);  // the shaft went on
}

// The scenario's time of a SYNC is the master's: whole periods from the epoch. A SYNC handled
// late (the epoch's by 5 ms, SYNC 50's by 1 ms, the others by up to 15 ms: all under T/2) is
// still the cycle it is: a freeze at 2 s is first seen at SYNC 50, not at 51.
TEST(EmulatorCore, ScheduleCountsWholePeriodsFromTheEpochWhateverTheSyncsLatency) {
  EmulatorConfig c = config();
  c.faults.freeze_speed_at_s = 2.0;
  c.initial_torque_nm = 7.2;  // 10 rad/s^2: every reading differs
  EmulatorCore e(c);
  e.set_schedule_epoch(1.0 + 0.005);  // SYNC 0 of the run, on the core's axis, 5 ms late
  std::vector<double> w;
  for (int k = 0; k <= 52; ++k) {
    const double late = k == 0 ? 0.005 : k == 50 ? 0.001 : 0.001 * (k % 16);
    const auto s = e.on_sync(1.0 + k * kT + late);
    ASSERT_TRUE(s);
    w.push_back(s->speed_radps);
  }
  EXPECT_GT(w[50], w[49]) << "SYNC 50 reads the shaft";
  EXPECT_EQ(w[51], w[50]) << "and the reading is frozen from SYNC 50 on";
  EXPECT_EQ(w[52], w[50]);
}

// A delay change: the torque of a cycle whose SYNC is before at_s acts d_old after it, that of
// a cycle at or after at_s d_new after it; the newest cycle's torque due is the one in effect.
// Independently of the core: the torque in effect at t is u_k of the largest k actuated with
// k T + d(k T) <= t, the shaft's speed the integral of that.
struct DelayChangeRun {
  double at_s, d_new;
  std::vector<double> u;  // the torque computed in cycle k, actuated at SYNC k + 1
  double delay_of_cycle(int k) const { return k * kT >= at_s - 1e-9 ? d_new : kD; }
  double torque_at(double t, int actuated) const {  // cycles 0..actuated-1 actuated
    double tau = 0.0;
    for (int k = 0; k < actuated; ++k) {
      if (k * kT + delay_of_cycle(k) <= t) tau = u[k];  // k increasing: the newest due
    }
    return tau;
  }
  double speed_at(double t, int actuated) const {  // integral of torque_at, kinks included
    std::vector<double> kinks{0.0, t};
    for (int k = 0; k < actuated; ++k) {
      const double a = k * kT + delay_of_cycle(k);
      if (a < t) kinks.push_back(a);
    }
    std::sort(kinks.begin(), kinks.end());
    double w = 0.0;
    for (std::size_t i = 0; i + 1 < kinks.size(); ++i) {
      w += torque_at(0.5 * (kinks[i] + kinks[i + 1]), actuated) * (kinks[i + 1] - kinks[i]);
    }
    return w / kJ;
  }
};

EmulatorConfig with_change(double at_s, double d_new) {
  EmulatorConfig c = config();
  c.delay_change = model::DelayChange{at_s, d_new};
  return c;
}

TEST(EmulatorCore, DelayChangeActsFromTheCycleAtItsTimeOn) {
  // d = 4.5 T until the cycle at 1 s (SYNC 25), 6.5 T from it on. Steps computed in cycles 10
  // and 24 (old delay) and 25 and 40 (new): the shaft's slope changes at
  // 10 T + 4.5 T = 0.58 s, 24 T + 4.5 T = 1.14 s, 25 T + 6.5 T = 1.26 s, 40 T + 6.5 T = 1.86 s.
  const double d_new = 6.5 * kT;
  const int n = 80;
  DelayChangeRun run{1.0, d_new, std::vector<double>(n, 0.0)};
  for (int k = 0; k < n; ++k)
    run.u[k] = k < 10 ? 0.0 : k < 24 ? 5.0 : k < 25 ? -3.0 : k < 40 ? 8.0 : 2.0;
  EmulatorCore e(with_change(1.0, d_new));
  std::vector<double> ts, ws;
  for (int k = 0; k < n; ++k) {
    const double t = k * kT;
    const auto s = e.on_sync(t);
    ASSERT_TRUE(s);
    EXPECT_NEAR(s->speed_radps, run.speed_at(t, std::max(k - 1, 0)), 1e-10) << k;
    if (k > 0) e.on_actuated(run.u[k - 1], 0.0, kDrive, t);
    for (const double f : {0.25, 0.5, 0.75}) {  // between the SYNCs
      e.advance_to(t + f * kT);
      EXPECT_EQ(e.drive_torque(), run.torque_at(t + f * kT, k)) << k << " " << f;
      ts.push_back(t + f * kT);
      ws.push_back(e.speed());
    }
  }
  // Where the slope changes: the intersection of the lines through the samples on either side.
  auto line_at = [&](double t0) {  // slope and intercept through the two samples from t0 on
    std::size_t i = 0;
    while (ts[i] < t0) ++i;
    const double slope = (ws[i + 1] - ws[i]) / (ts[i + 1] - ts[i]);
    return std::pair<double, double>{slope, ws[i] - slope * ts[i]};
  };
  struct Kink {
    double expected, before, after;  // the kink, and sample windows inside its two segments
  };
  for (const Kink x : {Kink{0.58, 0.45, 0.7}, Kink{1.14, 1.0, 1.16}, Kink{1.26, 1.16, 1.4},
                       Kink{1.86, 1.7, 2.0}}) {
    const auto [a1, b1] = line_at(x.before);
    const auto [a2, b2] = line_at(x.after);
    ASSERT_NE(a1, a2) << x.expected;
    EXPECT_NEAR((b1 - b2) / (a2 - a1), x.expected, 1e-9) << x.expected;
  }
  // The applied delays, by cycle: cycles 0..24 before the change, 25..78 from it on.
  EXPECT_EQ(e.applied_delay().count(), 25u);
  EXPECT_NEAR(e.applied_delay().min(), kD, kEps);
  EXPECT_NEAR(e.applied_delay().max(), kD, kEps);
  EXPECT_EQ(e.applied_delay_after_change().count(), static_cast<std::uint64_t>(n - 1 - 25));
  EXPECT_NEAR(e.applied_delay_after_change().min(), d_new, kEps);
  EXPECT_NEAR(e.applied_delay_after_change().max(), d_new, kEps);
  EXPECT_EQ(e.stats().commands_superseded, 0u);  // a longer delay: a gap, the old torque held
}

TEST(EmulatorCore, AShorterDelayFromTheChangeSupersedesTheOlderTorquesStillPending) {
  // d = 4.5 T, then 2 T from the cycle at 1 s: cycle 25's torque acts at 1.08 s, before those of
  // cycles 23 and 24 (1.10 s, 1.14 s), which it supersedes; cycle 22's (1.06 s) acts first.
  const double d_new = 2.0 * kT;
  const int n = 60;
  DelayChangeRun run{1.0, d_new, std::vector<double>(n, 0.0)};
  for (int k = 0; k < n; ++k) run.u[k] = static_cast<double>(k);  // which cycle is in effect
  struct At {
    double t, cycle;
  };
  // By hand: the cycle whose torque is in effect at t.
  const std::vector<At> by_hand{{1.01, 20.0}, {1.03, 21.0}, {1.07, 22.0}, {1.09, 25.0},
                                {1.11, 25.0}, {1.13, 26.0}, {1.15, 26.0}, {1.17, 27.0}};
  EmulatorCore e(with_change(1.0, d_new));
  for (int k = 0; k < n; ++k) {
    const double t = k * kT;
    ASSERT_TRUE(e.on_sync(t));
    EXPECT_NEAR(e.speed(), run.speed_at(t, std::max(k - 1, 0)), 1e-10) << k;
    if (k > 0) e.on_actuated(run.u[k - 1], 0.0, kDrive, t);
    for (const double f : {0.1, 0.3, 0.5, 0.7, 0.9}) {
      e.advance_to(t + f * kT);
      EXPECT_EQ(e.drive_torque(), run.torque_at(t + f * kT, k)) << k << " " << f;
    }
  }
  EXPECT_EQ(e.stats().commands_superseded, 2u);
  EXPECT_EQ(e.stats().commands_late, 0u);

  EmulatorCore h(with_change(1.0, d_new));
  std::size_t next = 0;
  for (int k = 0; k < 32; ++k) {
    (void)h.on_sync(k * kT);
    if (k > 0) h.on_actuated(static_cast<double>(k - 1), 0.0, kDrive, k * kT);
    for (; next < by_hand.size() && by_hand[next].t < (k + 1) * kT; ++next) {
      h.advance_to(by_hand[next].t);
      EXPECT_EQ(h.drive_torque(), by_hand[next].cycle) << by_hand[next].t;
    }
  }
  EXPECT_EQ(next, by_hand.size());
}

TEST(EmulatorCore, ValidateRefusesADelayShorterThanOnePeriod) {
  EmulatorConfig c = config();
  c.delay_s = kT - 1e-6;
  EXPECT_THROW(validate(c), model::ParameterError);
  EXPECT_THROW(EmulatorCore{c}, model::ParameterError);
  try {
    validate(c);
  } catch (const model::ParameterError& ex) {
    EXPECT_NE(std::string(ex.what()).find("delay"), std::string::npos) << ex.what();
  }
  c.delay_s = kT;  // one period: the least a synchronous RPDO allows
  EXPECT_NO_THROW(validate(c));
  c = config();
  c.period_s = 0.0;
  EXPECT_THROW(validate(c), model::ParameterError);
  c = config();
  c.watchdog_cycles = -1;
  EXPECT_THROW(validate(c), model::ParameterError);
  c = config();
  c.torque_limit_nm = 0.0;
  EXPECT_THROW(validate(c), model::ParameterError);
  // The delay change: a delay of at least one period, from a time >= 0.
  auto refusal = [](const EmulatorConfig& x) {
    try {
      validate(x);
    } catch (const model::ParameterError& ex) {
      return std::string(ex.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(refusal(with_change(1.0, kT - 1e-6)).find("delay_change.delay_s"), std::string::npos);
  EXPECT_NE(refusal(with_change(-0.5, kD)).find("delay_change.at_s"), std::string::npos);
  EXPECT_NE(refusal(with_change(std::nan(""), kD)).find("delay_change.at_s"), std::string::npos);
  EXPECT_THROW(EmulatorCore{with_change(1.0, 0.0)}, model::ParameterError);
  EXPECT_NO_THROW(validate(with_change(0.0, kT)));
}

}  // namespace
}  // namespace wtsim::emulator
