#include "wtsim/dsp/iir_filter.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace wtsim::dsp {

IirFilter::IirFilter() {
  b_[0] = 1.0;
}

IirFilter::IirFilter(const TransferFunction& tf) {
  if (tf.order() > kMaxOrder) {
    throw std::invalid_argument("filter order " + std::to_string(tf.order()) +
                                " exceeds the capacity " + std::to_string(kMaxOrder));
  }
  assign(tf.num(), tf.den());  // den[0] == 1, all finite: a TransferFunction's invariants
}

bool IirFilter::assign(std::span<const double> num, std::span<const double> den) noexcept {
  if (den.empty() || num.empty() || num.size() > kMaxOrder + 1 || den.size() > kMaxOrder + 1 ||
      den[0] == 0.0 || !std::isfinite(den[0])) {
    return false;
  }
  for (double c : num) {
    if (!std::isfinite(c)) return false;
  }
  for (double c : den) {
    if (!std::isfinite(c)) return false;
  }
  b_.fill(0.0);
  a_.fill(0.0);
  const double a0 = den[0];
  double nsum = 0.0, dsum = 0.0;
  for (std::size_t i = 0; i < num.size(); ++i) nsum += b_[i] = num[i] / a0;
  for (std::size_t i = 0; i < den.size(); ++i) dsum += a_[i] = den[i] / a0;
  // The order: the highest non-zero coefficient of either.
  std::size_t n = std::max(num.size(), den.size()) - 1;
  while (n > 0 && b_[n] == 0.0 && a_[n] == 0.0) --n;
  order_ = n;
  // H(1) = sum b / sum a: finite unless the denominator vanishes there (TransferFunction's rule).
  dc_finite_ = dsum != 0.0;
  dc_gain_ = dc_finite_ ? nsum / dsum : 0.0;
  reset();
  return true;
}

TransferFunction IirFilter::transfer_function() const {
  return {Poly(b_.begin(), b_.begin() + static_cast<std::ptrdiff_t>(order_) + 1),
          Poly(a_.begin(), a_.begin() + static_cast<std::ptrdiff_t>(order_) + 1)};
}

void IirFilter::reset() noexcept {
  s_.fill(0.0);
}

bool IirFilter::reset_to_steady_state(double x) noexcept {
  reset();
  if (x == 0.0) return true;
  if (!dc_finite_) return false;
  const double y = dc_gain_ * x;
  // With x_k = x and y_k = y for all k, the state recursion is s_i = b_{i+1} x - a_{i+1} y +
  // s_{i+1}, solved from the top state down.
  for (std::size_t i = order_; i-- > 0;) s_[i] = b_[i + 1] * x - a_[i + 1] * y + s_[i + 1];
  return true;
}

}  // namespace wtsim::dsp
