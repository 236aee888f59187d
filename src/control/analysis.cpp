#include "wtsim/control/analysis.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "wtsim/model/plant.hpp"

namespace wtsim::control {

StrategyReport analyze_strategy(StrategyKind kind, const model::CompensationDesign& d) {
  const Strategy s(kind, d);
  const dsp::TransferFunction h = s.closed_loop();
  StrategyReport r{
      kind, d.multiple, h.poles(), 0.0, false, h.dc_gain(), 1.0 / d.target_inertia_kgm2()};
  for (const auto& p : r.poles) r.max_pole_modulus = std::max(r.max_pole_modulus, std::abs(p));
  r.stable = r.max_pole_modulus < 1.0;
  return r;
}

double conventional_stability_limit(int k0, double lambda0) {
  model::CompensationDesign d;
  d.delay_cycles = k0;
  d.delay_fraction = lambda0;
  auto modulus = [&](double m) {
    d.multiple = m;
    return Strategy(StrategyKind::kConventional, d).closed_loop().max_pole_modulus();
  };
  // At M = 1 the loop is open (poles at 0). Scan in small geometric steps so that the first
  // crossing is bracketed, then bisect.
  double lo = 1.0;
  double hi = 1.0;
  while (true) {
    hi = lo * 1.01 + 1e-3;
    if (hi > 1e9) throw std::runtime_error("conventional strategy stable for every M scanned");
    if (modulus(hi) >= 1.0) break;
    lo = hi;
  }
  for (int i = 0; i < 200 && hi - lo > 1e-13 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (modulus(mid) < 1.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::vector<double> closed_loop_acceleration(const Strategy& strategy,
                                             std::span<const double> delta_torque, double substep_s,
                                             double divergence_radps) {
  const model::CompensationDesign& d = strategy.design();
  Strategy s = strategy;
  s.reset(0.0, 0.0);
  model::ContinuousPlant plant(d.shaft_inertia_kgm2, 0.0, substep_s);
  std::vector<double> acc;
  acc.reserve(delta_torque.size());
  for (std::size_t k = 0; k < delta_torque.size(); ++k) {
    const double t_k = static_cast<double>(k) * d.period_s;
    plant.advance_to(t_k);
    const double w = plant.speed();
    if (!std::isfinite(w) || std::abs(w) > divergence_radps) break;
    const double u = s.step(delta_torque[k], w);
    acc.push_back(s.acceleration());
    plant.schedule(t_k + d.delay_s(), u);
  }
  return acc;
}

std::vector<double> delayed_turbine_acceleration(const model::CompensationDesign& d,
                                                 std::span<const double> delta_torque) {
  const auto k0 = static_cast<std::ptrdiff_t>(d.delay_cycles);
  const double lambda0 = d.delay_fraction;
  auto input = [&](std::ptrdiff_t i) {
    return i >= 0 ? delta_torque[static_cast<std::size_t>(i)] : 0.0;
  };
  std::vector<double> a(delta_torque.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    const auto ks = static_cast<std::ptrdiff_t>(k);
    a[k] = ((1.0 - lambda0) * input(ks - k0 - 1) + lambda0 * input(ks - k0 - 2)) /
           d.target_inertia_kgm2();
  }
  return a;
}

DeviationPoint deviation_at(const model::CompensationDesign& d, double frequency_hz, int cycles) {
  const double wt = 2.0 * std::numbers::pi * frequency_hz * d.period_s;
  const dsp::TransferFunction target = delayed_turbine(d);
  std::vector<double> input(static_cast<std::size_t>(cycles));
  for (std::size_t k = 0; k < input.size(); ++k) input[k] = std::sin(wt * static_cast<double>(k));
  const std::vector<double> ref = delayed_turbine_acceleration(d, input);

  auto measure = [&](StrategyKind kind, double& amplitude, double& peak) {
    const Strategy s(kind, d);
    amplitude = std::abs(s.closed_loop().frequency_response(wt) - target.frequency_response(wt));
    const std::vector<double> a = closed_loop_acceleration(s, input, d.period_s / 40.0);
    peak = 0.0;
    for (std::size_t k = a.size() / 2; k < a.size(); ++k) {
      peak = std::max(peak, std::abs(a[k] - ref[k]));
    }
  };
  DeviationPoint p{d.multiple, std::abs(target.frequency_response(wt)), 0, 0, 0, 0};
  measure(StrategyKind::kCorrector, p.corrector_amplitude, p.corrector_peak_time);
  measure(StrategyKind::kSuppressor, p.suppressor_amplitude, p.suppressor_peak_time);
  return p;
}

}  // namespace wtsim::control
