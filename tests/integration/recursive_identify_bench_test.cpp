// The recursive estimate (ident::RecursiveIdentifier) on the offline bench's telemetry: the
// Table 1 acceptance case of the batch estimate (tests/unit/identify_test.cpp), the plant at
// (3, 0.7, 0.80) against a design left at (4, 0.5, 0.72), on the CANopen bus, 1 % of the
// feedback frames lost, under turbulent wind.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "common.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/ident/identify.hpp"
#include "wtsim/ident/recursive.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim {
namespace {

using test::kTable1;

std::vector<ident::CycleSample> bench_samples(double duration_s) {
  const config::Scenario sc = config::load_scenario(
      kTable1,
      {"duration_s=" + std::to_string(duration_s), "plant.inertia_kgm2=0.8", "plant.delay.k0=3",
       "plant.delay.lambda=0.7", "emulator.faults.drop_feedback_fraction=0.01"});
  const sim::RunResult run = sim::run_offline(sc);
  EXPECT_EQ(run.metrics.outcome, sim::Outcome::kCompleted);
  std::vector<ident::CycleSample> s;
  for (const control::ControlRecord& rec : run.telemetry.records) {
    ident::CycleSample c;
    c.time_s = rec.time_s;
    c.speed_radps = rec.speed_radps;
    c.command_nm = rec.command_nm;
    c.feedback_held = (rec.flags & control::kRecordFeedbackHeld) != 0;
    c.limited = (rec.flags & control::kRecordLimited) != 0;
    c.faulted = (rec.flags & control::kRecordFaulted) != 0;
    s.push_back(c);
  }
  return s;
}

TEST(RecursiveIdentifyBench, Table1MismatchedPlantWithoutForgetting) {
  const auto s = bench_samples(60.0);
  for (const bool friction : {true, false}) {
    SCOPED_TRACE(friction ? "with friction" : "without friction");
    ident::RecursiveOptions o;
    o.estimate_friction = friction;
    ident::RecursiveIdentifier id(o);
    for (const ident::CycleSample& c : s) id.add(c);
    const ident::RecursiveEstimate e = id.estimate();
    ASSERT_TRUE(e.valid);
    EXPECT_EQ(e.k0, 3);
    EXPECT_LE(std::abs(e.lambda - 0.7), 0.02);
    EXPECT_LE(std::abs(e.inertia_kgm2 / 0.8 - 1.0), 0.01);
    EXPECT_GT(e.k0_margin, 2.0);
    EXPECT_GT(e.rows, 1300u);
    // The intervals of this run hold the truth.
    EXPECT_LE(std::abs(e.lambda - 0.7), e.lambda_half_width);
    EXPECT_LE(std::abs(e.inertia_kgm2 - 0.8), e.inertia_half_width);
    std::printf(
        "recursive, rho 1, friction %d: k0 %d (margin %.4g), lambda %.5f +- %.5f, J %.5f +- "
        "%.5f, b %.4g +- %.4g, residual %.4g rad/s, %llu rows\n",
        friction, e.k0, e.k0_margin, e.lambda, e.lambda_half_width, e.inertia_kgm2,
        e.inertia_half_width, e.viscous_friction_nms, e.friction_half_width, e.residual_rms,
        static_cast<unsigned long long>(e.rows));
  }
}

// With forgetting: the spread of the estimate over the second half of the run, every cycle (the
// figures for the choice of a default forgetting factor; printed).
struct Spread {
  double lambda_min = std::numeric_limits<double>::infinity(), lambda_max = -lambda_min;
  double j_min = lambda_min, j_max = -lambda_min;
  double hw_lambda_max = 0.0, hw_j_max = 0.0;
  std::size_t estimates = 0, wrong_k0 = 0, invalid = 0;
};

Spread spread(const std::vector<ident::CycleSample>& s, double rho, bool friction) {
  ident::RecursiveOptions o;
  o.forgetting = rho;
  o.estimate_friction = friction;
  ident::RecursiveIdentifier id(o);
  Spread r;
  for (std::size_t k = 0; k < s.size(); ++k) {
    id.add(s[k]);
    if (2 * k < s.size()) continue;
    const ident::RecursiveEstimate e = id.estimate();
    ++r.estimates;
    if (!e.valid) {
      ++r.invalid;
      continue;
    }
    if (e.k0 != 3) {
      ++r.wrong_k0;
      continue;
    }
    r.lambda_min = std::min(r.lambda_min, e.lambda);
    r.lambda_max = std::max(r.lambda_max, e.lambda);
    r.j_min = std::min(r.j_min, e.inertia_kgm2);
    r.j_max = std::max(r.j_max, e.inertia_kgm2);
    r.hw_lambda_max = std::max(r.hw_lambda_max, e.lambda_half_width);
    r.hw_j_max = std::max(r.hw_j_max, e.inertia_half_width);
  }
  std::printf(
      "rho %.3f, friction %d, %zu cycles: second half lambda [%.4f, %.4f], J [%.4f, %.4f] "
      "(half-widths up to %.4f, %.4f), k0 != 3 in %zu of %zu, invalid %zu\n",
      rho, friction, s.size(), r.lambda_min, r.lambda_max, r.j_min, r.j_max, r.hw_lambda_max,
      r.hw_j_max, r.wrong_k0, r.estimates, r.invalid);
  return r;
}

TEST(RecursiveIdentifyBench, Table1WithForgettingSecondHalfSpread) {
  for (const double duration : {60.0, 300.0}) {
    const auto s = bench_samples(duration);
    for (const double rho : {0.998, 0.995}) {
      for (const bool friction : {false, true}) {
        const Spread r = spread(s, rho, friction);
        EXPECT_EQ(r.invalid, 0u);
        EXPECT_EQ(r.wrong_k0, 0u);
        // Throughout, within the batch acceptance's bounds (measured: lambda within 0.011,
        // J within 0.3 %).
        EXPECT_LE(std::max(0.7 - r.lambda_min, r.lambda_max - 0.7), 0.02);
        EXPECT_LE(std::max(0.8 - r.j_min, r.j_max - 0.8), 0.01 * 0.8);
      }
    }
  }
}

}  // namespace
}  // namespace wtsim
