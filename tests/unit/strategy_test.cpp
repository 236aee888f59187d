#include "wtsim/control/strategy.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "../support/alloc_counter.hpp"
#include "../support/reference.hpp"
#include "wtsim/control/analysis.hpp"

namespace wtsim::control {
namespace {

using dsp::Poly;
using dsp::TransferFunction;
using model::CompensationDesign;

struct Case {
  int k0;
  double lambda0;
  double multiple;
};
void PrintTo(const Case& c, std::ostream* os) {
  *os << "k0=" << c.k0 << " lambda0=" << c.lambda0 << " M=" << c.multiple;
}

CompensationDesign design_of(const Case& c) {
  CompensationDesign d;
  d.delay_cycles = c.k0;
  d.delay_fraction = c.lambda0;
  d.multiple = c.multiple;
  return d;
}

// P/J, from the reference P.
TransferFunction reference_delayed(const Case& c, double j) {
  return {dsp::poly_scale(test::reference_p(c.k0, c.lambda0), 1.0 / j), {1.0}};
}

// Eq. 10 as printed, J_s z^n / (J_t z^n + (J_s - J_t + J_t l - J_s l) z + sign (J_t l - J_s l)),
// written in z^-1; sign = +1 is the printed form, -1 the consistent one.
TransferFunction eq10(const CompensationDesign& d, double sign) {
  const double js = d.shaft_inertia_kgm2, jt = d.target_inertia_kgm2(), l = d.delay_fraction;
  const auto n = static_cast<std::size_t>(d.delay_cycles) + 2;
  Poly den(n + 1, 0.0);
  den[0] = jt;
  den[n - 1] = js - jt + jt * l - js * l;
  den[n] = sign * (jt * l - js * l);
  return {Poly{js}, den};
}

// A sum of sines with no common period, ending in a quiet tail.
std::vector<double> test_input(std::size_t n, double period_s) {
  std::vector<double> x(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * period_s;
    x[k] = 40.0 * std::sin(2 * std::numbers::pi * 0.37 * t) +
           15.0 * std::sin(2 * std::numbers::pi * 2.3 * t + 1.0) +
           5.0 * std::sin(2 * std::numbers::pi * 7.1 * t);
  }
  return x;
}

class StrategyCase : public ::testing::TestWithParam<Case> {};

TEST_P(StrategyCase, SuppressorClosedLoopIsTheDelayedTurbine) {
  const Case c = GetParam();
  const CompensationDesign d = design_of(c);
  const Strategy s(StrategyKind::kSuppressor, d);
  const TransferFunction target = reference_delayed(c, d.target_inertia_kgm2());
  EXPECT_LT(dsp::relative_mismatch(s.closed_loop(), target), 1e-12);
  EXPECT_NEAR(s.closed_loop().dc_gain() * d.target_inertia_kgm2(), 1.0, 1e-10);
  EXPECT_TRUE(s.closed_loop().is_stable());
}

TEST_P(StrategyCase, SuppressorTimeDomainMatchesDelayedTurbine) {
  const Case c = GetParam();
  const CompensationDesign d = design_of(c);
  const Strategy s(StrategyKind::kSuppressor, d);
  const auto input = test_input(1500, d.period_s);
  const auto a = closed_loop_acceleration(s, input, d.period_s / 40.0);
  ASSERT_EQ(a.size(), input.size());
  // Reference written out here: a_k = ((1-l) dT_{k-k0-1} + l dT_{k-k0-2}) / J_t
  double err = 0.0, scale = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    auto in = [&](long i) { return i >= 0 ? input[static_cast<std::size_t>(i)] : 0.0; };
    const long kk = static_cast<long>(k);
    const double ref = ((1 - c.lambda0) * in(kk - c.k0 - 1) + c.lambda0 * in(kk - c.k0 - 2)) /
                       d.target_inertia_kgm2();
    err = std::max(err, std::abs(a[k] - ref));
    scale = std::max(scale, std::abs(ref));
  }
  EXPECT_GT(scale, 1.0);
  EXPECT_LT(err / scale, 1e-9);
}

TEST_P(StrategyCase, PrintedEq10FailsTheIdentity) {
  const Case c = GetParam();
  const CompensationDesign d = design_of(c);
  if (c.lambda0 == 0.0) {
    // The sign only multiplies lambda0: the two forms coincide.
    EXPECT_LT(dsp::relative_mismatch(eq10(d, +1.0), eq10(d, -1.0)), 1e-15);
    return;
  }
  const double gain = d.target_inertia_kgm2() - d.shaft_inertia_kgm2;
  // Consistent form of eq. 10 written from the paper equals the library's D ...
  EXPECT_LT(dsp::relative_mismatch(eq10(d, -1.0), deviation_filter(d)), 1e-14);
  // ... and the printed sign breaks eq. 9.
  const TransferFunction h = eq10(d, +1.0);
  const Strategy printed(StrategyKind::kSuppressor, d, h, dsp::series(TransferFunction(gain), h));
  const TransferFunction target = reference_delayed(c, d.target_inertia_kgm2());
  EXPECT_GT(dsp::relative_mismatch(printed.closed_loop(), target), 1e-3);
  EXPECT_GT(std::abs(h.dc_gain() - 1.0), 1e-3);
}

TEST_P(StrategyCase, CorrectorClosedLoopIsFir) {
  const Case c = GetParam();
  const CompensationDesign d = design_of(c);
  const Strategy s(StrategyKind::kCorrector, d);
  // (P/J_s)(1 - cP) with c = 1 - 1/M
  const Poly p = test::reference_p(c.k0, c.lambda0);
  const double cc = 1.0 - 1.0 / c.multiple;
  Poly one_minus_cp = dsp::poly_scale(p, -cc);
  one_minus_cp[0] += 1.0;
  const TransferFunction expected(
      dsp::poly_scale(dsp::poly_mul(p, one_minus_cp), 1.0 / d.shaft_inertia_kgm2), {1.0});
  EXPECT_LT(dsp::relative_mismatch(s.closed_loop(), expected), 1e-12);
  EXPECT_NEAR(s.closed_loop().dc_gain() * d.target_inertia_kgm2(), 1.0, 1e-10);
  // Its loop poles are all at the origin (FIR); realized with K's poles cancelled exactly.
  EXPECT_LT(s.closed_loop().max_pole_modulus(), 1e-6);
}

TEST_P(StrategyCase, ConventionalAndNoneClosedForms) {
  const Case c = GetParam();
  const CompensationDesign d = design_of(c);
  const Poly p = test::reference_p(c.k0, c.lambda0);
  Poly den = dsp::poly_scale(p, c.multiple - 1.0);
  den[0] += 1.0;
  const TransferFunction conv({dsp::poly_scale(p, 1.0 / d.shaft_inertia_kgm2)}, den);
  EXPECT_LT(dsp::relative_mismatch(Strategy(StrategyKind::kConventional, d).closed_loop(), conv),
            1e-12);
  EXPECT_LT(dsp::relative_mismatch(Strategy(StrategyKind::kNone, d).closed_loop(),
                                   reference_delayed(c, d.shaft_inertia_kgm2)),
            1e-15);
}

TEST_P(StrategyCase, DeviationFilterHasUnitDcGainAndMatchesEq6) {
  const Case c = GetParam();
  const CompensationDesign d = design_of(c);
  const TransferFunction dz = deviation_filter(d);
  EXPECT_NEAR(dz.dc_gain(), 1.0, 1e-12);
  if (c.lambda0 == 0.5) {
    // Eq. 6: z^n / (M z^n - 0.5(M-1) z - 0.5(M-1)), in z^-1
    const auto n = static_cast<std::size_t>(c.k0) + 2;
    Poly den(n + 1, 0.0);
    den[0] = c.multiple;
    den[n - 1] = -0.5 * (c.multiple - 1.0);
    den[n] = -0.5 * (c.multiple - 1.0);
    EXPECT_LT(dsp::relative_mismatch(dz, TransferFunction({1.0}, den)), 1e-14);
  }
}

INSTANTIATE_TEST_SUITE_P(Delays, StrategyCase,
                         ::testing::Values(Case{4, 0.5, 2.5}, Case{4, 0.5, 10.0},
                                           Case{4, 0.5, 20.0}, Case{0, 0.0, 3.0},
                                           Case{1, 0.3, 20.0}, Case{2, 0.8, 7.0},
                                           Case{6, 0.1, 20.0}));

TEST(DeviationFilter, StableForMultiplesUpTo100) {
  for (auto [k0, l] : {std::pair{4, 0.5}, {0, 0.0}, {0, 0.9}, {3, 0.2}, {10, 0.99}}) {
    for (double m = 1.0; m <= 100.0; m += 0.5) {
      CompensationDesign d;
      d.delay_cycles = k0;
      d.delay_fraction = l;
      d.multiple = m;
      const TransferFunction dz = deviation_filter(d);
      EXPECT_LT(dz.max_pole_modulus(), 1.0) << k0 << ", " << l << ", M = " << m;
      EXPECT_NEAR(dz.dc_gain(), 1.0, 1e-9);
    }
  }
}

TEST(DeviationFilter, SlowestPoleApproachesOneAsTheNoteSays) {
  CompensationDesign d;
  d.multiple = 10.0;
  EXPECT_NEAR(deviation_filter(d).max_pole_modulus(), 0.98, 0.005);
  d.multiple = 20.0;
  EXPECT_NEAR(deviation_filter(d).max_pole_modulus(), 0.99, 0.005);
}

TEST(Strategy, NamesRoundTrip) {
  for (StrategyKind k : kAllStrategies) EXPECT_EQ(parse_strategy(to_string(k)), k);
  EXPECT_FALSE(parse_strategy("suppresor").has_value());
}

// reset() primes the compensated loop's steady state under a constant Delta T: fed the speed of a
// shaft that accelerates at that state's a (what the plant does while it holds u), every
// strategy commands u from the first step on, with no kick.
TEST(Strategy, ResetStartsInTheSteadyStateOfTheCompensatedLoop) {
  CompensationDesign d;
  d.multiple = 10.0;
  const double dt = 25.0, w0 = 100.0;
  for (StrategyKind kind : kAllStrategies) {
    Strategy s(kind, d);
    const Strategy::SteadyState ss = s.steady_state(dt);
    // The closed forms: Delta T/J_t and Delta T/M, or for none Delta T/J_s and Delta T.
    const bool none = kind == StrategyKind::kNone;
    const double a = none ? dt / d.shaft_inertia_kgm2 : dt / d.target_inertia_kgm2();
    EXPECT_NEAR(ss.accel_radps2, a, 1e-12 * a) << to_string(kind);
    EXPECT_NEAR(ss.command_nm, none ? dt : dt / d.multiple, 1e-12 * dt) << to_string(kind);
    s.reset(dt, w0);
    for (int k = 0; k < 200; ++k) {
      const double w = w0 + k * d.period_s * a;
      ASSERT_NEAR(s.step(dt, w), ss.command_nm, 1e-9) << to_string(kind) << " k " << k;
      ASSERT_NEAR(s.acceleration(), a, 1e-9) << to_string(kind) << " k " << k;
    }
  }
}

// The steady state closes the loop: the plant P(1) = 1 accelerates at u/J_s, which is the a the
// strategy assumed, and the suppressor's is the target's a = Delta T/J_t (eq. 9 at z = 1).
TEST(Strategy, SteadyStateIsAFixedPointOfTheClosedLoop) {
  for (double m : {1.5, 2.5, 10.0, 20.0}) {
    CompensationDesign d;
    d.multiple = m;
    for (StrategyKind kind : kAllStrategies) {
      const Strategy s(kind, d);
      const Strategy::SteadyState ss = s.steady_state(7.0);
      EXPECT_NEAR(ss.command_nm / d.shaft_inertia_kgm2, ss.accel_radps2, 1e-12);
      // The closed loop's DC gain a/Delta T, from the transfer-function algebra.
      EXPECT_NEAR(ss.accel_radps2 / 7.0, s.closed_loop().dc_gain(), 1e-9) << to_string(kind);
    }
  }
}

TEST(Strategy, StepDoesNotAllocate) {
  CompensationDesign d;
  d.multiple = 10.0;
  std::vector<Strategy> all;
  for (StrategyKind k : kAllStrategies) all.emplace_back(k, d);
  double sink = 0.0;
  test::AllocationGuard guard;
  for (auto& s : all) {
    s.reset(1.0, 0.0);
    for (int k = 0; k < 5000; ++k) sink += s.step(std::sin(0.01 * k), 0.001 * k);
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(std::isfinite(sink));
}

// D = J_s z^n / (J_t z^n - (J_t - J_s)((1 - l) z + l)), n = k0 + 2, written in z^-1 from the
// header's formula: den = J_t - (J_t - J_s)(1 - l) z^-(n-1) - (J_t - J_s) l z^-n.
TransferFunction reference_d(const CompensationDesign& d) {
  const double js = d.shaft_inertia_kgm2, jt = d.target_inertia_kgm2(), l = d.delay_fraction;
  const auto n = static_cast<std::size_t>(d.delay_cycles) + 2;
  Poly den(n + 1, 0.0);
  den[0] = jt;
  den[n - 1] -= (jt - js) * (1.0 - l);
  den[n] -= (jt - js) * l;
  return {Poly{js}, den};
}

// F and K of the strategies' table, from reference_d.
std::pair<TransferFunction, TransferFunction> reference_filters(StrategyKind kind,
                                                                const CompensationDesign& d) {
  const TransferFunction one(1.0), dz = reference_d(d);
  const TransferFunction gain(d.target_inertia_kgm2() - d.shaft_inertia_kgm2);
  switch (kind) {
    case StrategyKind::kNone:
      return {one, TransferFunction(0.0)};
    case StrategyKind::kConventional:
      return {one, gain};
    case StrategyKind::kCorrector:
      return {one, dsp::series(gain, dz)};
    case StrategyKind::kSuppressor:
      return {dz, dsp::series(gain, dz)};
  }
  return {one, one};
}

TransferFunction tf_of(const std::array<double, StrategyFilters::kCapacity>& num,
                       std::size_t num_len,
                       const std::array<double, StrategyFilters::kCapacity>& den,
                       std::size_t den_len) {
  return {Poly(num.begin(), num.begin() + static_cast<std::ptrdiff_t>(num_len)),
          Poly(den.begin(), den.begin() + static_cast<std::ptrdiff_t>(den_len))};
}

// design_filters against the table, with D from the closed form (not from the library's
// deviation_filter), and against deviation_filter, over a grid of k0, lambda0, M, J_s.
TEST(DesignFilters, MatchTheTableOverAGrid) {
  for (int k0 : {0, 1, 3, 4, 8, 20, 62}) {
    for (double l : {0.0, 0.2, 0.5, 0.7, 0.999}) {
      for (double m : {1.0, 1.1, 2.5, 10.0, 100.0}) {
        for (double js : {0.72, 3.0}) {
          CompensationDesign d;
          d.delay_cycles = k0;
          d.delay_fraction = l;
          d.multiple = m;
          d.shaft_inertia_kgm2 = js;
          SCOPED_TRACE("k0 " + std::to_string(k0) + " lambda " + std::to_string(l) + " M " +
                       std::to_string(m) + " J_s " + std::to_string(js));
          ASSERT_LT(dsp::relative_mismatch(deviation_filter(d), reference_d(d)), 1e-14);
          for (StrategyKind kind : kAllStrategies) {
            StrategyFilters c;
            ASSERT_TRUE(design_filters(kind, d, c)) << to_string(kind);
            const auto [f, k] = reference_filters(kind, d);
            const TransferFunction fc = tf_of(c.f_num, c.f_num_len, c.f_den, c.f_den_len);
            const TransferFunction kc = tf_of(c.k_num, c.k_num_len, c.k_den, c.k_den_len);
            // (K = 0 for none, and for every strategy at M = 1: both zero compare as 0.)
            EXPECT_LT(dsp::relative_mismatch(fc, f), 1e-14) << to_string(kind);
            EXPECT_LT(dsp::relative_mismatch(kc, k), 1e-14) << to_string(kind);
            // F(1) = 1 and K(1) = J_t - J_s for every strategy but none.
            EXPECT_NEAR(fc.dc_gain(), 1.0, 1e-9 * m) << to_string(kind);
            if (kind != StrategyKind::kNone) {
              EXPECT_NEAR(kc.dc_gain(), (m - 1.0) * js, 1e-9 * m * js) << to_string(kind);
            }
            // The filters a Strategy runs are these.
            const Strategy s(kind, d);
            EXPECT_LT(dsp::relative_mismatch(s.feedforward(), fc), 1e-15) << to_string(kind);
            EXPECT_LT(dsp::relative_mismatch(s.feedback(), kc), 1e-15) << to_string(kind);
          }
        }
      }
    }
  }
}

TEST(DesignFilters, RefuseWhatCheckRefuses) {
  CompensationDesign ok;
  ok.multiple = 10.0;
  StrategyFilters c;
  ASSERT_TRUE(design_filters(StrategyKind::kSuppressor, ok, c));
  const StrategyFilters before = c;
  auto refused = [&](CompensationDesign d) {
    StrategyFilters out = before;
    const bool r = design_filters(StrategyKind::kSuppressor, d, out);
    return !r && !model::check(d);
  };
  CompensationDesign d = ok;
  d.multiple = 0.99;
  EXPECT_TRUE(refused(d));
  d = ok;
  d.delay_fraction = 1.0;
  EXPECT_TRUE(refused(d));
  d = ok;
  d.delay_cycles = model::kMaxDelayCycles + 1;
  EXPECT_TRUE(refused(d));
  d = ok;
  d.shaft_inertia_kgm2 = 0.0;
  EXPECT_TRUE(refused(d));
  d = ok;
  d.period_s = std::nan("");
  EXPECT_TRUE(refused(d));
}

struct RedesignCase {
  StrategyKind kind;
  CompensationDesign d1, d2;
};

std::vector<RedesignCase> redesign_cases() {
  CompensationDesign a;  // Table 1: (4, 0.5), J_s 0.72, M 10
  a.multiple = 10.0;
  CompensationDesign b = a;  // the plant identified: (3, 0.7), J_s 0.8, J_t kept
  b.delay_cycles = 3;
  b.delay_fraction = 0.7;
  b.shaft_inertia_kgm2 = 0.8;
  b.multiple = 7.2 / 0.8;
  CompensationDesign c = a;  // a longer delay: a higher order
  c.delay_cycles = 9;
  c.delay_fraction = 0.05;
  c.multiple = 3.0;
  std::vector<RedesignCase> v;
  for (StrategyKind k : kAllStrategies) {
    v.push_back({k, a, b});
    v.push_back({k, a, c});
    v.push_back({k, c, b});
  }
  return v;
}

// After redesign(d2, Delta T) the strategy runs d2's filters: the same F, K and closed loop as a
// fresh Strategy(kind, d2), primed in d2's steady state under Delta T, with the speed history it
// had (the next step measures the shaft's true acceleration).
TEST(StrategyRedesign, RunsTheNewDesignFromItsSteadyState) {
  for (const RedesignCase& rc : redesign_cases()) {
    SCOPED_TRACE(std::string(to_string(rc.kind)) + " k0 " + std::to_string(rc.d1.delay_cycles) +
                 " -> " + std::to_string(rc.d2.delay_cycles));
    const double dt = 12.0, w0 = 90.0;
    Strategy s(rc.kind, rc.d1);
    // Some history under d1: a shaft on a sine.
    s.reset(dt, w0);
    double w = w0;
    for (int k = 0; k < 300; ++k) {
      w += 0.01 * std::sin(0.05 * k);
      s.step(dt + std::sin(0.1 * k), w);
    }
    const double w_prev = w;
    ASSERT_TRUE(s.redesign(rc.d2, dt));
    const Strategy fresh(rc.kind, rc.d2);
    EXPECT_EQ(s.design(), rc.d2);
    EXPECT_EQ(s.kind(), rc.kind);
    EXPECT_LT(dsp::relative_mismatch(s.feedforward(), fresh.feedforward()), 1e-15);
    EXPECT_LT(dsp::relative_mismatch(s.feedback(), fresh.feedback()), 1e-15);
    EXPECT_LT(dsp::relative_mismatch(s.closed_loop(), fresh.closed_loop()), 1e-15);
    // The steady state under d2 (closed forms: Delta T/J_t', Delta T/M'; none Delta T/J_s').
    const Strategy::SteadyState ss = s.steady_state(dt);
    const bool none = rc.kind == StrategyKind::kNone;
    const double a2 = dt / (none ? rc.d2.shaft_inertia_kgm2 : rc.d2.target_inertia_kgm2());
    EXPECT_NEAR(ss.accel_radps2, a2, 1e-12 * a2);
    EXPECT_NEAR(ss.command_nm, none ? dt : dt / rc.d2.multiple, 1e-12 * dt);
    // A copy steps on a different speed: its acceleration is measured from the kept history.
    Strategy other = s;
    other.step(dt, w_prev + 0.123);
    EXPECT_NEAR(other.acceleration(), 0.123 / rc.d2.period_s, 1e-9);
    // At the steady state's speed the command is d2's steady-state command, and stays.
    for (int k = 1; k <= 200; ++k) {
      const double u = s.step(dt, w_prev + k * rc.d2.period_s * a2);
      ASSERT_NEAR(s.acceleration(), a2, 1e-9) << "k " << k;
      ASSERT_NEAR(u, ss.command_nm, 1e-9 * (1.0 + std::abs(ss.command_nm))) << "k " << k;
    }
  }
}

// The same trajectory as a fresh Strategy(kind, d2) reset in that steady state, cycle for cycle,
// under any input after the switch (the filters' states are the primed ones).
TEST(StrategyRedesign, ThenBehavesAsAFreshStrategyResetThere) {
  for (const RedesignCase& rc : redesign_cases()) {
    SCOPED_TRACE(std::string(to_string(rc.kind)));
    const double dt = 7.0;
    Strategy s(rc.kind, rc.d1);
    s.reset(-3.0, 20.0);
    for (int k = 0; k < 50; ++k) s.step(-3.0 + 0.2 * k, 20.0 + 0.01 * k * k);
    // The redesigned one keeps its last speed; the fresh one is reset so that its last speed is
    // the same.
    const double w_last = 20.0 + 0.01 * 49 * 49;
    ASSERT_TRUE(s.redesign(rc.d2, dt));
    Strategy fresh(rc.kind, rc.d2);
    const double a2 = fresh.steady_state(dt).accel_radps2;
    fresh.reset(dt, w_last + a2 * rc.d2.period_s);  // its last speed: w_last
    double w = w_last;
    for (int k = 0; k < 400; ++k) {
      w += rc.d2.period_s * (a2 + 0.5 * std::sin(0.07 * k));
      const double x = dt + 3.0 * std::sin(0.11 * k);
      const double u1 = s.step(x, w), u2 = fresh.step(x, w);
      ASSERT_NEAR(u1, u2, 1e-9 * (1.0 + std::abs(u2))) << "k " << k;
    }
  }
}

TEST(StrategyRedesign, RefusedLeavesEverythingUnchanged) {
  CompensationDesign d;
  d.multiple = 10.0;
  auto same_after = [](Strategy s, const Strategy& untouched) {
    Strategy u = untouched;
    EXPECT_EQ(s.design(), u.design());
    EXPECT_LT(dsp::relative_mismatch(s.feedforward(), u.feedforward()), 1e-15);
    EXPECT_LT(dsp::relative_mismatch(s.closed_loop(), u.closed_loop()), 1e-15);
    for (int k = 0; k < 100; ++k) {
      const double x = 5.0 + std::sin(0.3 * k), w = 10.0 + 0.02 * k;
      ASSERT_EQ(s.step(x, w), u.step(x, w)) << "k " << k;
    }
  };
  for (StrategyKind kind : kAllStrategies) {
    SCOPED_TRACE(std::string(to_string(kind)));
    Strategy s(kind, d);
    s.reset(4.0, 10.0);
    for (int k = 0; k < 30; ++k) s.step(4.0 + 0.1 * k, 10.0 + 0.003 * k);
    const Strategy before = s;
    CompensationDesign bad = d;
    bad.multiple = 0.5;  // M < 1
    EXPECT_FALSE(s.redesign(bad, 4.0));
    same_after(s, before);
    bad = d;
    bad.delay_fraction = 1.0;
    EXPECT_FALSE(s.redesign(bad, 4.0));
    same_after(s, before);
    bad = d;
    bad.delay_cycles = -1;
    EXPECT_FALSE(s.redesign(bad, 4.0));
    same_after(s, before);
    CompensationDesign other_period = d;
    other_period.period_s = 0.02;
    EXPECT_FALSE(s.redesign(other_period, 4.0));
    same_after(s, before);
  }
  // Built from explicit F and K: never redesigned, even to its own design.
  const TransferFunction dz = deviation_filter(d);
  Strategy explicit_fk(
      StrategyKind::kSuppressor, d, dz,
      dsp::series(TransferFunction(d.target_inertia_kgm2() - d.shaft_inertia_kgm2), dz));
  explicit_fk.reset(4.0, 10.0);
  const Strategy before = explicit_fk;
  CompensationDesign d2 = d;
  d2.delay_cycles = 3;
  EXPECT_FALSE(explicit_fk.redesign(d2, 4.0));
  EXPECT_FALSE(explicit_fk.redesign(d, 4.0));
  same_after(explicit_fk, before);
}

TEST(StrategyRedesign, DoesNotAllocate) {
  CompensationDesign a;
  a.multiple = 10.0;
  CompensationDesign b = a;
  b.delay_cycles = 3;
  b.delay_fraction = 0.7;
  b.shaft_inertia_kgm2 = 0.8;
  b.multiple = 9.0;
  CompensationDesign big = a;
  big.delay_cycles = model::kMaxDelayCycles;
  std::vector<Strategy> all;
  for (StrategyKind k : kAllStrategies) all.emplace_back(k, a);
  CompensationDesign bad = a;
  bad.multiple = 0.1;
  int applied = 0;
  double sink = 0.0;
  test::AllocationGuard guard;
  for (auto& s : all) {
    s.reset(1.0, 0.0);
    for (int k = 0; k < 100; ++k) {
      const CompensationDesign& next = k % 3 == 0 ? b : (k % 3 == 1 ? big : a);
      applied += s.redesign(next, 1.0 + 0.01 * k) ? 1 : 0;
      applied += s.redesign(bad, 1.0) ? 1 : 0;
      sink += s.step(1.0, 0.001 * k);
    }
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(applied, 400);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace wtsim::control
