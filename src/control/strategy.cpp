#include "wtsim/control/strategy.hpp"

#include <span>
#include <stdexcept>
#include <utility>

#include "wtsim/model/plant.hpp"

namespace wtsim::control {

using dsp::Poly;
using dsp::TransferFunction;

std::string_view to_string(StrategyKind kind) {
  switch (kind) {
    case StrategyKind::kNone:
      return "none";
    case StrategyKind::kConventional:
      return "conventional";
    case StrategyKind::kCorrector:
      return "corrector";
    case StrategyKind::kSuppressor:
      return "suppressor";
  }
  return "?";
}

std::optional<StrategyKind> parse_strategy(std::string_view name) {
  for (StrategyKind k : kAllStrategies) {
    if (to_string(k) == name) return k;
  }
  return std::nullopt;
}

namespace {

// D = (1/M) / (1 - c P): eq. 6's numerator and denominator divided by J_t z^n.
bool deviation_coefficients(const model::CompensationDesign& d, std::span<double> num,
                            std::size_t& num_len, std::span<double> den,
                            std::size_t& den_len) noexcept {
  const auto n = static_cast<std::size_t>(d.delay_cycles) + 3;
  if (!model::delay_polynomial(d.delay_cycles, d.delay_fraction, den)) return false;
  const double c = d.c();
  for (std::size_t i = 0; i < n; ++i) den[i] = (i == 0 ? 1.0 : 0.0) - c * den[i];
  den_len = n;
  num[0] = 1.0 / d.multiple;
  num_len = 1;
  return true;
}

}  // namespace

bool design_filters(StrategyKind kind, const model::CompensationDesign& d,
                    StrategyFilters& out) noexcept {
  if (!model::check(d)) return false;
  const double gain = d.target_inertia_kgm2() - d.shaft_inertia_kgm2;  // J_t - J_s
  out.f_num[0] = out.f_den[0] = out.k_den[0] = 1.0;
  out.k_num[0] = 0.0;
  out.f_num_len = out.f_den_len = out.k_num_len = out.k_den_len = 1;
  switch (kind) {
    case StrategyKind::kNone:
      return true;
    case StrategyKind::kConventional:
      out.k_num[0] = gain;
      return true;
    case StrategyKind::kCorrector:
    case StrategyKind::kSuppressor:
      if (!deviation_coefficients(d, out.k_num, out.k_num_len, out.k_den, out.k_den_len)) {
        return false;
      }
      if (kind == StrategyKind::kSuppressor) {  // F = D
        out.f_num = out.k_num;
        out.f_den = out.k_den;
        out.f_num_len = out.k_num_len;
        out.f_den_len = out.k_den_len;
      }
      out.k_num[0] = gain * out.k_num[0];  // K = (J_t - J_s) D
      return true;
  }
  return false;
}

TransferFunction deviation_filter(const model::CompensationDesign& d) {
  model::validate(d);
  StrategyFilters f;
  deviation_coefficients(d, f.f_num, f.f_num_len, f.f_den, f.f_den_len);
  return {Poly(f.f_num.begin(), f.f_num.begin() + static_cast<std::ptrdiff_t>(f.f_num_len)),
          Poly(f.f_den.begin(), f.f_den.begin() + static_cast<std::ptrdiff_t>(f.f_den_len))};
}

namespace {

std::span<const double> head(const std::array<double, StrategyFilters::kCapacity>& a,
                             std::size_t n) {
  return {a.data(), n};
}

}  // namespace

Strategy::Strategy(StrategyKind kind, const model::CompensationDesign& d)
    : kind_(kind), design_(d), designed_(true), inv_period_(1.0 / d.period_s) {
  model::validate(d);
  StrategyFilters c;
  design_filters(kind, d, c);
  if (!f_.assign(head(c.f_num, c.f_num_len), head(c.f_den, c.f_den_len)) ||
      !k_.assign(head(c.k_num, c.k_num_len), head(c.k_den, c.k_den_len))) {
    throw std::invalid_argument("the strategy's filters exceed the run-time capacity");
  }
}

Strategy::Strategy(StrategyKind kind, const model::CompensationDesign& d, const TransferFunction& f,
                   const TransferFunction& k)
    : kind_(kind), design_(d), f_(f), k_(k), inv_period_(1.0 / d.period_s) {
  model::validate(d);
}

bool Strategy::redesign(const model::CompensationDesign& d, double delta_torque_nm) noexcept {
  if (!designed_ || d.period_s != design_.period_s) return false;
  StrategyFilters c;
  if (!design_filters(kind_, d, c)) return false;
  dsp::IirFilter f, k;
  if (!f.assign(head(c.f_num, c.f_num_len), head(c.f_den, c.f_den_len)) ||
      !k.assign(head(c.k_num, c.k_num_len), head(c.k_den, c.k_den_len))) {
    return false;
  }
  f_ = f;
  k_ = k;
  design_ = d;
  prime(delta_torque_nm);
  return true;
}

Strategy::SteadyState Strategy::steady_state(double delta_torque_nm) const noexcept {
  const double js = design_.shaft_inertia_kgm2;
  const double a = f_.dc_gain() * delta_torque_nm / (js + k_.dc_gain());
  return {a, js * a};
}

void Strategy::prime(double delta_torque_nm) noexcept {
  f_.reset_to_steady_state(delta_torque_nm);
  k_.reset_to_steady_state(steady_state(delta_torque_nm).accel_radps2);
}

void Strategy::reset(double delta_torque_nm, double speed_radps) noexcept {
  const SteadyState ss = steady_state(delta_torque_nm);
  prime(delta_torque_nm);
  last_speed_ = speed_radps - ss.accel_radps2 * design_.period_s;
  acceleration_ = ss.accel_radps2;
  primed_ = true;
}

TransferFunction Strategy::closed_loop() const {
  // a = G_a (F dT - K a)  =>  a/dT = F G_a / (1 + G_a K)
  return dsp::series(dsp::feedback(model::acceleration_plant(design_), feedback()), feedforward());
}

TransferFunction delayed_turbine(const model::CompensationDesign& d) {
  return model::delayed_acceleration(d, d.target_inertia_kgm2());
}

}  // namespace wtsim::control
