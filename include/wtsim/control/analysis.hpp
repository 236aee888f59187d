#pragma once
// Stability and deviation analysis of the strategies, as `wtsim analyze` reports it.
// Not real-time code.

#include <complex>
#include <span>
#include <vector>

#include "wtsim/control/strategy.hpp"

namespace wtsim::control {

struct StrategyReport {
  StrategyKind kind;
  double multiple;
  std::vector<std::complex<double>> poles;  // of the closed loop a/Delta T
  double max_pole_modulus;
  bool stable;
  double dc_gain;         // of a/Delta T
  double dc_gain_target;  // 1/J_t
};

StrategyReport analyze_strategy(StrategyKind kind, const model::CompensationDesign& d);

// M*(k0, lambda0): the multiple at which the conventional strategy's closed loop first puts a
// pole on the unit circle, found by scanning M upward and bisecting on the largest pole modulus
// of z^n + (M-1)((1-lambda0) z + lambda0). Relative accuracy ~1e-12.
double conventional_stability_limit(int k0, double lambda0);

// The bench's acceleration under `strategy` when the unbalanced torque sequence is
// delta_torque[k] (k = 0, 1, ...), from rest, the shaft integrated in continuous time
// (ContinuousPlant, sub-steps of at most substep_s) with the command delayed by (k0+lambda0)T
// and held. Element k is a_k = (omega_k - omega_{k-1})/T as the strategy measured it.
// Stops early (shorter result) if the speed stops being finite or exceeds divergence_radps.
std::vector<double> closed_loop_acceleration(const Strategy& strategy,
                                             std::span<const double> delta_torque, double substep_s,
                                             double divergence_radps = 1e12);

// The target of the same input computed directly from its difference equation:
// a_k = ((1-lambda0) dT_{k-k0-1} + lambda0 dT_{k-k0-2}) / J_t.
std::vector<double> delayed_turbine_acceleration(const model::CompensationDesign& d,
                                                 std::span<const double> delta_torque);

// Deviation of the bench's acceleration from the delayed turbine's under a unit sinusoid
// Delta T = sin(2 pi f t) (the paper's Fig. 4), two independent ways.
struct DeviationPoint {
  double multiple;
  double target_amplitude;      // |P(e^jwT)| / J_t
  double corrector_amplitude;   // |H_corrector(e^jwT) - P/J_t|, closed form
  double corrector_peak_time;   // max |a - a_target| in steady state, time-domain run
  double suppressor_amplitude;  // same for the suppressor
  double suppressor_peak_time;
};

DeviationPoint deviation_at(const model::CompensationDesign& d, double frequency_hz,
                            int cycles = 2000);

}  // namespace wtsim::control
