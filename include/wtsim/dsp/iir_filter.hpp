#pragma once
// The run-time form of a TransferFunction: a direct-form-II-transposed IIR filter with a fixed
// capacity, so that step() never allocates.
//
//   y_k    = b0 x_k + s0
//   s_i    = b_{i+1} x_k - a_{i+1} y_k + s_{i+1}     (i = 0 .. N-1, s_N = 0)
//
// Built once at configuration (may throw); step() and reset_*() are real-time safe.

#include <array>
#include <cstddef>
#include <span>

#include "wtsim/dsp/transfer_function.hpp"

namespace wtsim::dsp {

class IirFilter {
 public:
  // Largest order a filter can hold: the suppressor for k0 delay cycles has order k0 + 2.
  static constexpr std::size_t kMaxOrder = 64;

  IirFilter();  // the identity
  // Throws std::invalid_argument when tf.order() > kMaxOrder.
  explicit IirFilter(const TransferFunction& tf);

  // Real-time safe.
  double step(double x) noexcept {
    const double y = b_[0] * x + s_[0];
    for (std::size_t i = 0; i < order_; ++i) {
      s_[i] = b_[i + 1] * x - a_[i + 1] * y + s_[i + 1];
    }
    return y;
  }

  // Real-time safe: new coefficients num(z^-1)/den(z^-1) (den[0] != 0; normalised to 1), all
  // states zero. False, the filter unchanged, when the order exceeds kMaxOrder, den is empty or
  // den[0] is zero, or a coefficient is not finite.
  bool assign(std::span<const double> num, std::span<const double> den) noexcept;
  // The filter's transfer function (allocates: not real-time code).
  TransferFunction transfer_function() const;

  // Real-time safe: all states zero (the response to a zero input history).
  void reset() noexcept;
  // Real-time safe: the states of the steady state under the constant input x (output H(1) x).
  // Returns false, and leaves the filter zeroed, when H has a pole at z = 1 and x != 0.
  bool reset_to_steady_state(double x) noexcept;

  std::size_t order() const noexcept { return order_; }
  double dc_gain() const noexcept { return dc_gain_; }
  // The output the filter would give now for a zero input (its free response).
  double state0() const noexcept { return s_[0]; }

 private:
  std::size_t order_ = 0;
  double dc_gain_ = 1.0;
  bool dc_finite_ = true;
  std::array<double, kMaxOrder + 1> b_{};
  std::array<double, kMaxOrder + 1> a_{};
  std::array<double, kMaxOrder + 1> s_{};  // s_[order_] stays 0
};

}  // namespace wtsim::dsp
