#include "wtsim/dsp/iir_filter.hpp"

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
  order_ = tf.order();
  for (std::size_t i = 0; i < tf.num().size(); ++i) b_[i] = tf.num()[i];
  for (std::size_t i = 0; i < tf.den().size(); ++i) a_[i] = tf.den()[i];  // a_[0] == 1
  const double g = tf.dc_gain();
  dc_finite_ = std::isfinite(g);
  dc_gain_ = dc_finite_ ? g : 0.0;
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
