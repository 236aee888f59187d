#include "wtsim/ident/identify.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "../support/prbs.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/model/plant.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim::ident {
namespace {

using ::testing::HasSubstr;

struct TruePlant {
  int k0 = 3;
  double lambda = 0.7;
  double inertia = 0.8;
  double friction = 0.0;
  double period = 0.04;
};

using test::prbs;  // tests/support/prbs.hpp

// The plant at the sampling instants, in closed form (the theory note's cycle, J omega' =
// tau - b omega integrated exactly over the two pieces of each period), plus a white equation
// error of standard deviation sigma on each increment. Commands before the first: u_before.
// The drive applies the commands rounded to quantum (0: as they are) and reports the torque in
// effect at each sample, u_{k-k0-1} as applied.
std::vector<CycleSample> run_plant(const TruePlant& p, const std::vector<double>& u, double w0,
                                   double sigma = 0.0, std::uint64_t seed = 1,
                                   double u_before = 0.0, double quantum = 0.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double t = p.period, j = p.inertia, b = p.friction, l = p.lambda;
  auto piece = [&](double w, double tau, double dt) {
    if (b == 0.0) return w + tau / j * dt;
    const double phi = std::exp(-b * dt / j);
    return phi * w + (1.0 - phi) * tau / b;
  };
  auto cmd = [&](std::ptrdiff_t i) {
    const double x = i < 0 ? u_before : u[static_cast<std::size_t>(i)];
    return quantum > 0.0 ? quantum * std::round(x / quantum) : x;
  };
  std::vector<CycleSample> s(u.size());
  double w = w0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    s[k].time_s = static_cast<double>(k) * t;
    s[k].speed_radps = w;
    s[k].command_nm = u[k];
    const auto kk = static_cast<std::ptrdiff_t>(k);
    const double u1 = cmd(kk - p.k0 - 1), u0 = cmd(kk - p.k0);
    s[k].applied_nm = u1;
    w = piece(piece(w, u1, l * t), u0, (1.0 - l) * t);
    if (sigma > 0.0) w += sigma * noise(rng);
  }
  return s;
}

void expect_exact(const Result& r, const TruePlant& p, double tol = 1e-9) {
  ASSERT_TRUE(r.ok()) << r.reason;
  const Estimate& e = *r.estimate;
  EXPECT_EQ(e.k0, p.k0);
  EXPECT_NEAR(e.lambda, p.lambda, tol);
  EXPECT_NEAR(e.inertia_kgm2 / p.inertia, 1.0, tol);
  EXPECT_NEAR(e.viscous_friction_nms, p.friction, tol);
  EXPECT_GT(e.k0_margin, 1e3);
  EXPECT_LT(e.residual_rms, 1e-10);
}

TEST(Quantiles, NormalAndStudentT) {
  EXPECT_NEAR(normal_quantile(0.5), 0.0, 1e-15);
  EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 1e-12);
  EXPECT_NEAR(normal_quantile(0.025), -1.959963984540054, 1e-12);
  EXPECT_NEAR(normal_quantile(1e-10), -6.361340902404056, 1e-9);
  EXPECT_TRUE(std::isnan(normal_quantile(1.0)));
  // Student-t, 97.5 %: published values.
  EXPECT_NEAR(student_t_quantile(0.975, 10), 2.228138851986274, 2e-4);
  EXPECT_NEAR(student_t_quantile(0.975, 30), 2.042272456301238, 1e-5);
  EXPECT_NEAR(student_t_quantile(0.975, 100), 1.983971518523552, 1e-7);
  EXPECT_NEAR(student_t_quantile(0.975, 1000), 1.962339, 1e-6);
  EXPECT_NEAR(student_t_quantile(0.995, 60), 2.660283, 2e-5);
}

TEST(Identify, NoiselessTwoTapPlantExactly) {
  const TruePlant p;
  const auto s = run_plant(p, prbs(1500, 0.0, 2.0, 7), 100.0);
  expect_exact(identify(s), p);
}

TEST(Identify, NoiselessWithFrictionExactly) {
  // b T / J = 0.0025 a cycle; the equilibrium of the mean command, 5 N m, is 100 rad/s.
  TruePlant p;
  p.friction = 0.05;
  const auto s = run_plant(p, prbs(1500, 5.0, 2.0, 8), 100.0);
  expect_exact(identify(s), p);
  // Other delays, the candidates' edges and lambda0 near its ends.
  for (const auto& [k0, l] :
       std::vector<std::pair<int, double>>{{1, 0.3}, {8, 0.5}, {4, 0.05}, {2, 0.93}}) {
    p.k0 = k0;
    p.lambda = l;
    SCOPED_TRACE("k0 " + std::to_string(k0) + " lambda " + std::to_string(l));
    expect_exact(identify(run_plant(p, prbs(1500, 5.0, 2.0, 9), 100.0)), p);
  }
}

TEST(Identify, TheEmulatorsContinuousShaftFollowsTheModel) {
  // model::ContinuousPlant (the emulator's shaft, sub-steps split at each command's instant):
  // commands applied (k0 + lambda0) T after their cycle's instant, sampled at t_k.
  TruePlant p;
  p.friction = 0.08;
  const std::vector<double> u = prbs(1200, 8.0, 3.0, 11);
  model::ContinuousPlant shaft(p.inertia, p.friction, 1e-3, 100.0, 0.0);
  std::vector<CycleSample> s(u.size());
  for (std::size_t k = 0; k < u.size(); ++k) {
    const double t = static_cast<double>(k) * p.period;
    shaft.advance_to(t);
    s[k] = {t, shaft.speed(), u[k]};
    shaft.schedule(t + (p.k0 + p.lambda) * p.period, u[k]);
  }
  expect_exact(identify(s), p, 1e-8);
}

TEST(Identify, LeavesOutHeldLimitedFaultedAndMissingCycles) {
  TruePlant p;
  p.friction = 0.05;
  auto s = run_plant(p, prbs(2000, 5.0, 2.0, 12), 100.0);
  // Held feedback: the controller has the previous speed.
  for (std::size_t j : {100u, 101u, 400u, 1234u}) {
    s[j].feedback_held = true;
    s[j].speed_radps = s[j - 1].speed_radps;
  }
  // Limited: the drive did not apply what the record says.
  for (std::size_t j : {300u, 800u, 801u}) {
    s[j].limited = true;
    s[j].command_nm = 400.0;
  }
  // Faulted: nothing in the record means anything.
  for (std::size_t j = 1500; j < 1520; ++j) {
    s[j].faulted = true;
    s[j].command_nm = -50.0;
    s[j].speed_radps = 0.0;
  }
  // Missing records (gaps in time).
  s.erase(s.begin() + 1700, s.begin() + 1705);
  s.erase(s.begin() + 600);
  const Result r = identify(s);
  expect_exact(r, p);
  EXPECT_GT(r.excluded.gaps, 0u);
  EXPECT_GT(r.excluded.held, 0u);
  EXPECT_GT(r.excluded.limited, 0u);
  EXPECT_GT(r.excluded.faulted, 0u);
}

TEST(Identify, LeavesOutLateCyclesAndTheCommandBeforeAMissingOne) {
  // Late cycles (CycleSample::late) with their speed spoilt, and records missing (a skipped
  // slot: the drive held its target, so the plant saw the command before it twice).
  TruePlant p;
  std::vector<double> u = prbs(600, 0.0, 2.0, 21);
  for (std::size_t m : {200u, 400u}) u[m] = u[m - 1];
  auto s = run_plant(p, u, 100.0);
  for (std::size_t l : {100u, 300u, 500u}) {
    s[l].late = true;
    s[l].speed_radps += 0.05;
  }
  s.erase(s.begin() + 400);
  s.erase(s.begin() + 200);
  IdentifyOptions o;
  o.estimate_friction = false;
  const Result r = identify(s, o);
  expect_exact(r, p);
  // Common rows: each late cycle and each missing one takes the rows from one before it to
  // k0_max + 1 after it (11 with k0 up to 8).
  EXPECT_EQ(r.excluded.late + r.excluded.gaps, 5u * 11u);
  // The winner's (k0 = 3): a late cycle 4 rows (its speed's two, its command's two), a missing
  // one 5 (the same 4, and the row with the command before it as its only such tap).
  const std::size_t candidates = 600 - static_cast<std::size_t>(p.k0) - 2;
  EXPECT_EQ(r.estimate->cycles, candidates - 3 * 4 - 2 * 5);
}

TEST(Identify, RefusesWhenTheWinnerHasTooFewRows) {
  // A late cycle every 25 (9 of them): each takes 4 of the winner's 245 rows and 11 of the 240
  // common ones. The winner keeps 209, fewer than min_rows = 220 here; 141 common ones are enough
  // for the k0 choice (min_common_rows: 110).
  auto s = run_plant({}, prbs(250, 0.0, 2.0, 22), 100.0);
  for (std::size_t l = 20; l <= 220; l += 25) s[l].late = true;
  IdentifyOptions o;
  o.min_rows = 220;
  o.estimate_friction = false;
  const Result r = identify(s, o);
  EXPECT_EQ(r.refusal, Refusal::kGaps);
  EXPECT_THAT(r.reason, HasSubstr("rows usable for k0 = 3, at least 220 needed"));
  EXPECT_THAT(r.reason, HasSubstr("209 of 245 rows usable for k0 = 3"));
  EXPECT_THAT(r.reason, HasSubstr("late 36"));
}

TEST(Identify, DelayOnAnIntegerIsOnePlantInTwoForms) {
  // lambda0 = 0: (3, 0) and (2, 1) are the same plant and fit alike; the answer is (3, ~0).
  TruePlant p;
  p.lambda = 0.0;
  const Result r = identify(run_plant(p, prbs(1500, 0.0, 2.0, 13), 100.0, 1e-4, 3));
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_EQ(r.estimate->k0, 3);
  EXPECT_NEAR(r.estimate->lambda, 0.0, 0.01);
  EXPECT_EQ(r.estimate->k0_next, 2);
  EXPECT_NEAR(r.estimate->k0_margin, 1.0, 5e-3);
}

// Coverage of the intervals under a white equation error: the true values inside the 95 %
// intervals in about 95 % of the seeds, with either covariance.
void check_coverage(Covariance kind) {
  TruePlant p;
  p.friction = 0.05;
  const int seeds = 400;
  int in_l = 0, in_j = 0, in_b = 0;
  IdentifyOptions o;
  o.covariance = kind;
  for (int seed = 1; seed <= seeds; ++seed) {
    const auto s = run_plant(p, prbs(600, 5.0, 2.0, 1000 + seed), 100.0, 0.01, seed);
    const Result r = identify(s, o);
    ASSERT_TRUE(r.ok()) << r.reason;
    const Estimate& e = *r.estimate;
    ASSERT_EQ(e.k0, 3);
    in_l += e.lambda_ci.low <= p.lambda && p.lambda <= e.lambda_ci.high;
    in_j += e.inertia_ci.low <= p.inertia && p.inertia <= e.inertia_ci.high;
    in_b += e.friction_ci.low <= p.friction && p.friction <= e.friction_ci.high;
  }
  // Binomial standard deviation at 400 draws: 1.1 %; +- 3 of them.
  for (int in : {in_l, in_j, in_b}) {
    const double c = static_cast<double>(in) / seeds;
    EXPECT_GT(c, 0.917);
    EXPECT_LT(c, 0.983);
  }
}

TEST(Identify, IntervalsCoverTheTruthUnderWhiteNoiseOls) {
  check_coverage(Covariance::kOls);
}
TEST(Identify, IntervalsCoverTheTruthUnderWhiteNoiseNeweyWest) {
  check_coverage(Covariance::kNeweyWest);
}

TEST(Identify, IntervalsScaleWithTheNoise) {
  TruePlant p;
  const auto u = prbs(1500, 0.0, 2.0, 21);
  const Result lo = identify(run_plant(p, u, 100.0, 1e-3, 5));
  const Result hi = identify(run_plant(p, u, 100.0, 1e-2, 5));
  ASSERT_TRUE(lo.ok() && hi.ok());
  EXPECT_NEAR(hi.estimate->lambda_se / lo.estimate->lambda_se, 10.0, 1.0);
  EXPECT_NEAR(hi.estimate->residual_rms / lo.estimate->residual_rms, 10.0, 0.5);
  EXPECT_NEAR(lo.estimate->residual_rms, 1e-3, 1e-4);
  // As a torque: sigma J / T.
  EXPECT_NEAR(lo.estimate->residual_torque_rms_nm, 1e-3 * 0.8 / 0.04, 2e-3);
}

TEST(Identify, RefusesTooShort) {
  const auto s = run_plant({}, prbs(150, 0.0, 2.0, 1), 100.0);
  const Result r = identify(s);
  EXPECT_EQ(r.refusal, Refusal::kTooShort);
  EXPECT_THAT(r.reason, HasSubstr("150 cycles; at least 210 needed"));
  EXPECT_FALSE(r.estimate);
}

TEST(Identify, RefusesAConstantCommand) {
  auto s = run_plant({}, std::vector<double>(1000, 1.5), 100.0, 0.0, 1, 1.5);
  Result r = identify(s);
  EXPECT_EQ(r.refusal, Refusal::kNoExcitation);
  EXPECT_THAT(r.reason, HasSubstr("the command is constant (1.5 N m)"));
  // A command that moves by one part in 10^9: the taps cannot be told apart.
  for (std::size_t k = 0; k < s.size(); ++k) s[k].command_nm = 1.5 + 1e-9 * (k % 2);
  r = identify(s);
  EXPECT_EQ(r.refusal, Refusal::kNoExcitation) << r.reason;
}

TEST(Identify, RefusesAllFaulted) {
  auto s = run_plant({}, prbs(1000, 0.0, 2.0, 1), 100.0);
  for (std::size_t k = 20; k < s.size(); ++k) s[k].faulted = true;
  const Result r = identify(s);
  EXPECT_EQ(r.refusal, Refusal::kFaulted);
  EXPECT_THAT(r.reason, HasSubstr("most excluded for a latched fault"));
}

TEST(Identify, RefusesSaturatedThroughout) {
  auto s = run_plant({}, prbs(1000, 0.0, 2.0, 1), 100.0);
  for (std::size_t k = 0; k < s.size(); k += 3) s[k].limited = true;
  const Result r = identify(s);
  EXPECT_EQ(r.refusal, Refusal::kSaturated);
  EXPECT_THAT(r.reason, HasSubstr("limited commands"));
}

TEST(Identify, RefusesGaps) {
  // Every fourth record missing: no row has its ten cycles.
  auto s = run_plant({}, prbs(2000, 0.0, 2.0, 1), 100.0);
  std::vector<CycleSample> holes;
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (k % 4 != 3) holes.push_back(s[k]);
  }
  Result r = identify(holes);
  EXPECT_EQ(r.refusal, Refusal::kGaps);
  EXPECT_THAT(r.reason, HasSubstr("missing cycles or held feedback"));
  // Held feedback every second cycle: every increment touches one.
  for (std::size_t k = 0; k < s.size(); k += 2) s[k].feedback_held = true;
  r = identify(s);
  EXPECT_EQ(r.refusal, Refusal::kGaps);
}

TEST(Identify, RefusesBadTimes) {
  auto s = run_plant({}, prbs(1000, 0.0, 2.0, 1), 100.0);
  auto back = s;
  back[500].time_s = back[499].time_s;
  EXPECT_EQ(identify(back).refusal, Refusal::kBadInput);
  auto off = s;
  off[500].time_s += 0.4 * 0.04;
  const Result r = identify(off);
  EXPECT_EQ(r.refusal, Refusal::kBadInput);
  EXPECT_THAT(r.reason, HasSubstr("not on the period grid"));
  IdentifyOptions o;
  o.k0_min = 5;
  o.k0_max = 4;
  EXPECT_EQ(identify(s, o).refusal, Refusal::kBadInput);
}

TEST(Identify, SaysWhenTheCommandsAreNotWhatTheDriveApplied) {
  // A drive that rounds to 0.1 N m a command of +-0.06 N m: it applies +-0.1, and the inertia
  // regressed on the commands comes out 0.06/0.1 of the truth, with a narrow interval.
  TruePlant p;
  const auto u = prbs(1500, 0.0, 0.06, 17);
  auto s = run_plant(p, u, 100.0, 0.0, 1, 0.0, 0.1);
  Result r = identify(s);
  EXPECT_EQ(r.refusal, Refusal::kNotDetermined);
  ASSERT_TRUE(r.estimate);
  EXPECT_NEAR(r.estimate->inertia_kgm2, 0.8 * 0.06 / 0.1, 1e-6);
  EXPECT_THAT(r.reason, HasSubstr("the commands are not what the drives applied"));
  EXPECT_NEAR(*r.estimate->applied_mismatch_rms_nm, 0.04, 1e-9);
  // The same commands as the drive applied them: exact.
  for (CycleSample& c : s) c.command_nm = 0.1 * std::round(c.command_nm / 0.1);
  expect_exact(identify(s), p);
  // Without the reported torque the check cannot be made: the estimate is taken.
  s = run_plant(p, u, 100.0, 0.0, 1, 0.0, 0.1);
  for (CycleSample& c : s) c.applied_nm = std::numeric_limits<double>::quiet_NaN();
  r = identify(s);
  EXPECT_TRUE(r.ok()) << r.reason;
  EXPECT_FALSE(r.estimate->applied_mismatch_rms_nm);
}

TEST(Identify, RefusesACommandTooNarrowBandToTellTheDelaysApart) {
  // A pure sine: two taps fit it at any delay.
  std::vector<double> u(1500);
  for (std::size_t k = 0; k < u.size(); ++k) u[k] = 2.0 * std::sin(0.3 * static_cast<double>(k));
  const Result r = identify(run_plant({}, u, 100.0));
  EXPECT_EQ(r.refusal, Refusal::kNoExcitation);
  EXPECT_THAT(r.reason, HasSubstr("does not tell the delays apart"));
}

TEST(Identify, SaysWhenTheDataDoNotDetermineThePlant) {
  // A weak command under a large torque disturbance: an estimate, and the reason it is not one.
  const auto s = run_plant({}, prbs(400, 0.0, 0.05, 3), 100.0, 0.02, 4);
  const Result r = identify(s);
  EXPECT_EQ(r.refusal, Refusal::kNotDetermined);
  ASSERT_TRUE(r.estimate);
  EXPECT_THAT(r.reason, HasSubstr("the data do not determine the plant"));
  EXPECT_THAT(r.reason, HasSubstr("lambda: 95 % half-width"));
}

// The acceptance case of the issue: the Table 1 bench under Kaimal wind on the CANopen bus (the
// wire's quantisation on), 1 % of the feedback frames lost, the plant at (3, 0.7, 0.80) against
// a design left at (4, 0.5, 0.72); 60 s of normal operation, no extra excitation.
TEST(Identify, AcceptanceTable1MismatchedPlantUnderTurbulentWind) {
  const std::string table1 = std::string(WTSIM_SOURCE_DIR) + "/config/scenarios/table1.yaml";
  const config::Scenario sc = config::load_scenario(
      table1, {"plant.delay.k0=3", "plant.delay.lambda=0.7", "plant.inertia_kgm2=0.80",
               "duration_s=60", "emulator.faults.drop_feedback_fraction=0.01"});
  ASSERT_TRUE(sc.canopen_bus);
  ASSERT_EQ(sc.controller.design.delay_cycles, 4);
  ASSERT_DOUBLE_EQ(sc.controller.design.shaft_inertia_kgm2, 0.72);
  const sim::RunResult run = sim::run_offline(sc);
  ASSERT_EQ(run.metrics.outcome, sim::Outcome::kCompleted);
  std::vector<CycleSample> s;
  for (const control::ControlRecord& rec : run.telemetry.records) {
    s.push_back({rec.time_s, rec.speed_radps, rec.command_nm,
                 (rec.flags & control::kRecordFeedbackHeld) != 0,
                 (rec.flags & control::kRecordLimited) != 0,
                 (rec.flags & control::kRecordFaulted) != 0, rec.applied_torque_nm});
  }
  const Result r = identify(s);
  ASSERT_TRUE(r.ok()) << r.reason;
  const Estimate& e = *r.estimate;
  EXPECT_EQ(e.k0, 3);
  EXPECT_LE(std::abs(e.lambda - 0.7), 0.02);
  EXPECT_LE(std::abs(e.inertia_kgm2 / 0.80 - 1.0), 0.01);
  EXPECT_GT(r.excluded.held, 0u);  // the lost frames were seen and left out
  // The wire's rounding (0.1 N m) against a command of about 2 N m RMS: a Berkson error.
  ASSERT_TRUE(e.applied_mismatch_rms_nm);
  EXPECT_NEAR(*e.applied_mismatch_rms_nm, 0.1 / std::sqrt(6.0), 0.005);  // two roundings
  EXPECT_GT(e.command_sd_nm, 1.0);
  // This run's intervals of lambda0 and J_s hold the truth (a fixed seed; the friction's does not
  // here, z = -2.2: one in twenty misses, see the next test for the coverage).
  EXPECT_LE(e.lambda_ci.low, 0.7);
  EXPECT_GE(e.lambda_ci.high, 0.7);
  EXPECT_LE(e.inertia_ci.low, 0.8);
  EXPECT_GE(e.inertia_ci.high, 0.8);
  EXPECT_GT(e.k0_margin, 3.0);
  EXPECT_GT(e.cycles, 1400u);
  // The figures, for the record.
  std::printf(
      "acceptance: k0 %d (next %d, margin %.4g), lambda %.6f [%.6f, %.6f], J %.6f [%.6f, %.6f], "
      "b %.3g [%.3g, %.3g], residual %.4g rad/s (%.4g N m), %zu cycles\n",
      e.k0, e.k0_next, e.k0_margin, e.lambda, e.lambda_ci.low, e.lambda_ci.high, e.inertia_kgm2,
      e.inertia_ci.low, e.inertia_ci.high, e.viscous_friction_nms, e.friction_ci.low,
      e.friction_ci.high, e.residual_rms, e.residual_torque_rms_nm, e.cycles);
}

// The acceptance case over 40 wind and fault seeds: k0 right and the bounds met every time, and
// the 95 % intervals (Newey-West) hold the truth in about 95 % of the runs (measured over 150
// seeds: lambda0 95 %, J_s 93 %, b 95 %; the OLS intervals of J_s and b only 89 %).
TEST(Identify, AcceptanceIntervalsCoverAcrossSeeds) {
  const std::string table1 = std::string(WTSIM_SOURCE_DIR) + "/config/scenarios/table1.yaml";
  const int seeds = 40;
  int in_l = 0, in_j = 0, in_b = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const std::string sd = std::to_string(seed);
    const config::Scenario sc = config::load_scenario(
        table1, {"plant.delay.k0=3", "plant.delay.lambda=0.7", "plant.inertia_kgm2=0.80",
                 "duration_s=60", "emulator.faults.drop_feedback_fraction=0.01", "wind.seed=" + sd,
                 "emulator.faults.seed=" + sd});
    const sim::RunResult run = sim::run_offline(sc);
    std::vector<CycleSample> s;
    for (const control::ControlRecord& rec : run.telemetry.records) {
      s.push_back({rec.time_s, rec.speed_radps, rec.command_nm,
                   (rec.flags & control::kRecordFeedbackHeld) != 0,
                   (rec.flags & control::kRecordLimited) != 0,
                   (rec.flags & control::kRecordFaulted) != 0, rec.applied_torque_nm});
    }
    const Result r = identify(s);
    ASSERT_TRUE(r.ok()) << "seed " << seed << ": " << r.reason;
    const Estimate& e = *r.estimate;
    EXPECT_EQ(e.k0, 3) << seed;
    EXPECT_LE(std::abs(e.lambda - 0.7), 0.02) << seed;
    EXPECT_LE(std::abs(e.inertia_kgm2 / 0.80 - 1.0), 0.01) << seed;
    in_l += e.lambda_ci.low <= 0.7 && 0.7 <= e.lambda_ci.high;
    in_j += e.inertia_ci.low <= 0.8 && 0.8 <= e.inertia_ci.high;
    in_b += e.friction_ci.low <= 0.0 && 0.0 <= e.friction_ci.high;
  }
  // 40 draws at 95 %: a standard deviation of 3.4 %; 3 of them below.
  for (int in : {in_l, in_j, in_b}) EXPECT_GE(in, 34);
}

}  // namespace
}  // namespace wtsim::ident
