#include "wtsim/control/analysis.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <vector>

namespace wtsim::control {
namespace {

using model::CompensationDesign;

// Independent of the root finder: a conventional-loop pole on the unit circle, z = e^{j th},
// solves z^n = -(M-1) q(z) with q(z) = (1-l) z + l. So (M-1) = 1/|q| and
// n th = pi + arg q (mod 2 pi). The limit is the smallest such M over th in [0, pi].
double limit_by_unit_circle_crossing(int k0, double l) {
  const int n = k0 + 2;
  auto q = [&](double th) { return (1.0 - l) * std::polar(1.0, th) + l; };
  auto phase_error = [&](double th) {
    const double e = n * th - std::numbers::pi - std::arg(q(th));
    return std::remainder(e, 2.0 * std::numbers::pi);  // in [-pi, pi]
  };
  double best = std::numeric_limits<double>::infinity();
  const int grid = 200000;
  for (int i = 0; i < grid; ++i) {
    double a = std::numbers::pi * i / grid, b = std::numbers::pi * (i + 1) / grid;
    double fa = phase_error(a), fb = phase_error(b);
    if (fa == 0.0) {
      best = std::min(best, 1.0 + 1.0 / std::abs(q(a)));
      continue;
    }
    if (fa * fb > 0.0 || std::abs(fa - fb) > 1.0) continue;  // no root, or a 2 pi wrap
    for (int it = 0; it < 100; ++it) {
      const double m = 0.5 * (a + b), fm = phase_error(m);
      if (fa * fm <= 0.0) {
        b = m;
        fb = fm;
      } else {
        a = m;
        fa = fm;
      }
    }
    best = std::min(best, 1.0 + 1.0 / std::abs(q(0.5 * (a + b))));
  }
  // th = pi exactly: z = -1, (-1)^n = -(M-1)(2l - 1)
  const double qpi = 2.0 * l - 1.0;
  if (qpi != 0.0) {
    const double m1 = -std::pow(-1.0, n) / qpi;
    if (m1 > 0.0) best = std::min(best, 1.0 + m1);
  }
  return best;
}

TEST(ConventionalLimit, ExactlyTwoWithoutDelay) {
  EXPECT_NEAR(conventional_stability_limit(0, 0.0), 2.0, 1e-10);
}

struct Delay {
  int k0;
  double lambda0;
};
void PrintTo(const Delay& d, std::ostream* os) {
  *os << "k0=" << d.k0 << " lambda0=" << d.lambda0;
}

class LimitCase : public ::testing::TestWithParam<Delay> {};

TEST_P(LimitCase, AgreesWithUnitCircleCrossing) {
  const auto [k0, l] = GetParam();
  const double m = conventional_stability_limit(k0, l);
  EXPECT_NEAR(m, limit_by_unit_circle_crossing(k0, l), 1e-8 * m);
}

TEST_P(LimitCase, StableJustBelowUnstableJustAbove) {
  const auto [k0, l] = GetParam();
  const double m = conventional_stability_limit(k0, l);
  CompensationDesign d;
  d.delay_cycles = k0;
  d.delay_fraction = l;
  d.multiple = m * (1.0 - 1e-6);
  EXPECT_TRUE(analyze_strategy(StrategyKind::kConventional, d).stable);
  d.multiple = m * (1.0 + 1e-6);
  EXPECT_FALSE(analyze_strategy(StrategyKind::kConventional, d).stable);
}

TEST_P(LimitCase, TimeDomainDivergesAboveAndSettlesBelow) {
  const auto [k0, l] = GetParam();
  const double m = conventional_stability_limit(k0, l);
  CompensationDesign d;
  d.delay_cycles = k0;
  d.delay_fraction = l;
  const std::vector<double> step(3000, 1.0);
  d.multiple = 0.9 * m;
  const Strategy below(StrategyKind::kConventional, d);
  const auto a_below = closed_loop_acceleration(below, step, d.period_s / 20.0);
  ASSERT_EQ(a_below.size(), step.size());
  EXPECT_NEAR(a_below.back() * d.target_inertia_kgm2(), 1.0, 1e-6);  // DC gain 1/J_t

  d.multiple = 1.1 * m;
  const Strategy above(StrategyKind::kConventional, d);
  const auto a_above = closed_loop_acceleration(above, step, d.period_s / 20.0, 1e6);
  // Either stopped early at the divergence bound or grew by orders of magnitude.
  double early = 0.0, late = 0.0;
  for (std::size_t k = 0; k < 50; ++k) early = std::max(early, std::abs(a_above[k]));
  for (std::size_t k = a_above.size() - 50; k < a_above.size(); ++k) {
    late = std::max(late, std::abs(a_above[k]));
  }
  EXPECT_GT(late, 1e3 * early);
}

INSTANTIATE_TEST_SUITE_P(Delays, LimitCase,
                         ::testing::Values(Delay{0, 0.0}, Delay{4, 0.5}, Delay{0, 0.5},
                                           Delay{1, 0.25}, Delay{3, 0.9}, Delay{8, 0.0}));

TEST(Analysis, ReportsAtTable1) {
  CompensationDesign d;
  d.multiple = 2.5;
  const double limit = conventional_stability_limit(4, 0.5);
  ASSERT_LT(limit, 2.5);  // the paper's conventional loop cannot reach 2.5 with (4, 0.5)
  const StrategyReport conv = analyze_strategy(StrategyKind::kConventional, d);
  EXPECT_FALSE(conv.stable);
  for (StrategyKind k : {StrategyKind::kCorrector, StrategyKind::kSuppressor}) {
    const StrategyReport r = analyze_strategy(k, d);
    EXPECT_TRUE(r.stable);
    EXPECT_NEAR(r.dc_gain, r.dc_gain_target, 1e-12);
    EXPECT_NEAR(r.dc_gain_target, 1.0 / (2.5 * 0.72), 1e-15);
  }
  const StrategyReport none = analyze_strategy(StrategyKind::kNone, d);
  EXPECT_NEAR(none.dc_gain, 1.0 / 0.72, 1e-12);
}

TEST(Deviation, CorrectorGrowsWithMultipleSuppressorAtRounding) {
  CompensationDesign d;
  double previous = -1.0;
  for (double m = 1.0; m <= 20.0; m += 1.0) {
    d.multiple = m;
    const DeviationPoint p = deviation_at(d, 1.0);
    // Closed form of the corrector deviation: (c/J_s) |P| |1 - P| at wT
    const double wt = 2.0 * std::numbers::pi * 1.0 * d.period_s;
    const std::complex<double> zi = std::polar(1.0, -wt);
    const std::complex<double> pz = 0.5 * std::pow(zi, 5) + 0.5 * std::pow(zi, 6);
    const double closed = (1.0 - 1.0 / m) / 0.72 * std::abs(pz) * std::abs(1.0 - pz);
    EXPECT_NEAR(p.corrector_amplitude, closed, 1e-12 * (1.0 + closed));
    // The sampled time-domain peak cannot exceed the amplitude and sits close to it.
    EXPECT_LE(p.corrector_peak_time, p.corrector_amplitude * (1.0 + 1e-9) + 1e-12);
    EXPECT_GE(p.corrector_peak_time, 0.95 * p.corrector_amplitude);
    EXPECT_GT(p.corrector_amplitude, previous - 1e-15);
    if (m > 1.0) {
      EXPECT_GT(p.corrector_amplitude, previous);
    }
    previous = p.corrector_amplitude;
    EXPECT_LT(p.suppressor_amplitude, 1e-12 * p.target_amplitude + 1e-15);
    EXPECT_LT(p.suppressor_peak_time, 1e-9 * p.target_amplitude);
  }
}

}  // namespace
}  // namespace wtsim::control
