#include "wtsim/dsp/transfer_function.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>

namespace wtsim::dsp {
namespace {

std::vector<double> sorted_moduli(const std::vector<std::complex<double>>& r) {
  std::vector<double> m;
  for (auto z : r) m.push_back(std::abs(z));
  std::sort(m.begin(), m.end());
  return m;
}

TEST(Polynomial, MultiplyAndAdd) {
  // (1 + 2x)(3 - x) = 3 + 5x - 2x^2
  EXPECT_EQ(poly_mul({1, 2}, {3, -1}), (Poly{3, 5, -2}));
  EXPECT_EQ(poly_add({1, 2}, {0, -2}), (Poly{1}));  // exact cancellation trims
  EXPECT_EQ(poly_sub({1, 2, 3}, {1}), (Poly{0, 2, 3}));
}

TEST(Polynomial, CancellationAtRoundingLevelIsZero) {
  const double c = 1.0 - 1.0 / 3.0;
  const double g = (3.0 - 1.0) / 3.0;  // equal to c up to rounding
  const Poly r = poly_add({1.0, -c}, {0.0, g});
  EXPECT_EQ(r, (Poly{1.0}));
}

TEST(Polynomial, RootsOfKnownPolynomial) {
  // z^2 - 0.25 -> +-0.5 ; written in z^-1: 1 - 0.25 z^-2
  const auto r = poly_roots_in_z({1.0, 0.0, -0.25}, 2);
  ASSERT_EQ(r.size(), 2u);
  for (auto z : r) {
    EXPECT_NEAR(std::abs(z), 0.5, 1e-14);
    EXPECT_NEAR(z.imag(), 0.0, 1e-14);
  }
  // Order above degree adds roots at the origin.
  const auto r4 = poly_roots_in_z({1.0, 0.0, -0.25}, 4);
  EXPECT_EQ(sorted_moduli(r4)[0], 0.0);
  EXPECT_EQ(sorted_moduli(r4)[1], 0.0);
  // z^2 + 1 -> +-j
  const auto rj = poly_roots_in_z({1.0, 0.0, 1.0}, 2);
  for (auto z : rj) EXPECT_NEAR(std::abs(z.imag()), 1.0, 1e-14);
}

TEST(TransferFunction, NormalisesAndRefusesBadInput) {
  const TransferFunction h({2.0, 4.0}, {2.0, -1.0});
  EXPECT_EQ(h.num(), (Poly{1.0, 2.0}));
  EXPECT_EQ(h.den(), (Poly{1.0, -0.5}));
  EXPECT_THROW(TransferFunction({1.0}, {0.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(TransferFunction({NAN}, {1.0}), std::invalid_argument);
  EXPECT_THROW(TransferFunction({1.0}, {}), std::invalid_argument);
}

TEST(TransferFunction, FirstOrderLag) {
  // H = 0.5 / (1 - 0.5 z^-1): pole 0.5, DC gain 1
  const TransferFunction h({0.5}, {1.0, -0.5});
  EXPECT_NEAR(h.max_pole_modulus(), 0.5, 1e-15);
  EXPECT_TRUE(h.is_stable());
  EXPECT_NEAR(h.dc_gain(), 1.0, 1e-15);
  // At Nyquist: 0.5/(1+0.5) = 1/3
  EXPECT_NEAR(std::abs(h.frequency_response(M_PI)), 1.0 / 3.0, 1e-15);
  EXPECT_NEAR(std::abs(h.evaluate_at_z(-1.0)), 1.0 / 3.0, 1e-15);
  const TransferFunction integrator({1.0}, {1.0, -1.0});
  EXPECT_FALSE(integrator.is_stable());
  EXPECT_TRUE(std::isinf(integrator.dc_gain()));
}

TEST(TransferFunction, SeriesParallelFeedbackClosedForms) {
  const TransferFunction g({0.0, 1.0}, {1.0});  // z^-1
  const TransferFunction k(0.5);                // gain
  // z^-1/(1 + 0.5 z^-1): pole -0.5
  const TransferFunction cl = feedback(g, k);
  EXPECT_LT(relative_mismatch(cl, TransferFunction({0.0, 1.0}, {1.0, 0.5})), 1e-15);
  EXPECT_NEAR(cl.poles()[0].real(), -0.5, 1e-15);
  // (z^-1)(0.5) = 0.5 z^-1
  EXPECT_LT(relative_mismatch(series(g, k), TransferFunction({0.0, 0.5}, {1.0})), 1e-15);
  // z^-1 + 0.5
  EXPECT_LT(relative_mismatch(parallel(g, k), TransferFunction({0.5, 1.0}, {1.0})), 1e-15);
  // mismatch sees a real difference
  EXPECT_GT(relative_mismatch(cl, TransferFunction({0.0, 1.0}, {1.0, 0.6})), 0.01);
  // and ignores common factors: (1 - 0.3 z^-1) z^-1 / ((1 - 0.3 z^-1)(1 + 0.5 z^-1))
  const TransferFunction common({0.0, 1.0, -0.3}, poly_mul({1.0, -0.3}, {1.0, 0.5}));
  EXPECT_LT(relative_mismatch(common, cl), 1e-15);
}

}  // namespace
}  // namespace wtsim::dsp
