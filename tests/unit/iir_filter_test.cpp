#include "wtsim/dsp/iir_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "../support/alloc_counter.hpp"

namespace wtsim::dsp {
namespace {

// y_k = sum b_i x_{k-i} - sum_{i>=1} a_i y_{k-i}, the textbook difference equation.
std::vector<double> direct_form(const Poly& b, const Poly& a, const std::vector<double>& x) {
  std::vector<double> y(x.size(), 0.0);
  for (std::size_t k = 0; k < x.size(); ++k) {
    double acc = 0.0;
    for (std::size_t i = 0; i < b.size() && i <= k; ++i) acc += b[i] * x[k - i];
    for (std::size_t i = 1; i < a.size() && i <= k; ++i) acc -= a[i] * y[k - i];
    y[k] = acc / a[0];
  }
  return y;
}

TEST(IirFilter, MatchesDifferenceEquation) {
  const Poly b{0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1};
  const Poly a{1.0, 0.0, 0.0, 0.0, 0.0, -0.4, -0.4};
  IirFilter f(TransferFunction(b, a));
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<double> x(500);
  for (double& v : x) v = n(rng);
  const auto ref = direct_form(b, a, x);
  for (std::size_t k = 0; k < x.size(); ++k) EXPECT_NEAR(f.step(x[k]), ref[k], 1e-12) << k;
}

TEST(IirFilter, SteadyStateResetHoldsOutput) {
  const TransferFunction h({0.05}, {1.0, 0.0, 0.0, -0.5, -0.45});  // DC gain 1
  IirFilter f(h);
  ASSERT_TRUE(f.reset_to_steady_state(3.0));
  for (int k = 0; k < 200; ++k) EXPECT_NEAR(f.step(3.0), 3.0, 1e-12);
  // The zero state would instead start at b0 * x
  f.reset();
  EXPECT_NEAR(f.step(3.0), 0.15, 1e-15);
}

TEST(IirFilter, SteadyStateOfIntegratorRefused) {
  IirFilter f(TransferFunction({1.0}, {1.0, -1.0}));
  EXPECT_FALSE(f.reset_to_steady_state(1.0));
  EXPECT_TRUE(f.reset_to_steady_state(0.0));
}

TEST(IirFilter, CapacityIsEnforced) {
  Poly big(IirFilter::kMaxOrder + 2, 0.0);
  big[0] = 1.0;
  big.back() = 0.5;
  EXPECT_THROW(IirFilter(TransferFunction(big, {1.0})), std::invalid_argument);
}

TEST(IirFilter, StepDoesNotAllocate) {
  IirFilter f(TransferFunction({0.1, 0.2}, {1.0, 0.0, 0.0, 0.0, 0.0, -0.5, -0.4}));
  double sink = 0.0;
  test::AllocationGuard guard;
  for (int k = 0; k < 10000; ++k) sink += f.step(std::sin(0.01 * k));
  f.reset_to_steady_state(1.0);
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(std::isfinite(sink));
}

TEST(AllocationGuard, SeesAnAllocation) {
  test::AllocationGuard guard;
  static std::vector<double>* volatile sink;
  sink = new std::vector<double>(100, 1.0);
  volatile double x = (*sink)[3];
  delete sink;
  EXPECT_GE(guard.count(), 1u);
  EXPECT_EQ(x, 1.0);
}

}  // namespace
}  // namespace wtsim::dsp
