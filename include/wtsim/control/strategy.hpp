#pragma once
// Inertia-compensation strategies (theory note, "The strategies").
//
// Every strategy is a feedforward F on the unbalanced torque and a feedback K on the measured
// acceleration:
//
//   u_k = F(Delta T)_k - K(a)_k,   a_k = (omega_k - omega_{k-1}) / T
//
//   strategy      F      K                closed loop a/Delta T (plant G_a = P/J_s)
//   none          1      0                P/J_s
//   conventional  1      (J_t - J_s)      (P/J_s) / (1 + (M-1) P)            eq. 4
//   corrector     1      (J_t - J_s) D    (P/J_s) (1 - c P)                  ref. [10], eq. 6
//   suppressor    D      (J_t - J_s) D    P/J_t                              eq. 8-10
//
//   D(z) = J_s z^n / (J_t z^n - (J_t - J_s)((1 - lambda0) z + lambda0)) = (1/M) / (1 - c P(z))
//
// with n = k0 + 2 and c = 1 - 1/M. F and K are designed in closed form (design_filters) and run as
// fixed-capacity IirFilters, so that a redesign in the loop (self-tuning) is real-time safe.

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "wtsim/dsp/iir_filter.hpp"
#include "wtsim/dsp/transfer_function.hpp"
#include "wtsim/model/design.hpp"

namespace wtsim::control {

enum class StrategyKind { kNone, kConventional, kCorrector, kSuppressor };

inline constexpr StrategyKind kAllStrategies[] = {StrategyKind::kNone, StrategyKind::kConventional,
                                                  StrategyKind::kCorrector,
                                                  StrategyKind::kSuppressor};

std::string_view to_string(StrategyKind kind);
// "none", "conventional", "corrector", "suppressor"; nullopt otherwise.
std::optional<StrategyKind> parse_strategy(std::string_view name);

// D(z) of eq. 6 (any lambda0) and, in its consistent form, eq. 10.
dsp::TransferFunction deviation_filter(const model::CompensationDesign& d);

// The coefficients of F and K by the table above, in z^-1 (F = f_num/f_den, K = k_num/k_den):
// the one place the strategies are designed, at configuration and, real-time safe, when the
// loop is redesigned (Strategy::redesign). False for a design model::check refuses.
struct StrategyFilters {
  static constexpr std::size_t kCapacity = dsp::IirFilter::kMaxOrder + 1;
  std::array<double, kCapacity> f_num{}, f_den{}, k_num{}, k_den{};
  std::size_t f_num_len = 1, f_den_len = 1, k_num_len = 1, k_den_len = 1;
};
bool design_filters(StrategyKind kind, const model::CompensationDesign& d,
                    StrategyFilters& out) noexcept;

class Strategy {
 public:
  // Validates d (throws model::ParameterError) and builds F and K.
  Strategy(StrategyKind kind, const model::CompensationDesign& d);
  // The same compensation loop with explicit F and K (used to study variants, e.g. the
  // paper's printed eq. 10).
  Strategy(StrategyKind kind, const model::CompensationDesign& d, const dsp::TransferFunction& f,
           const dsp::TransferFunction& k);

  // Real-time safe. One control cycle: the unbalanced torque Delta T_k and the measured speed
  // omega_k in, the net torque command u_k out.
  double step(double delta_torque_nm, double speed_radps) noexcept {
    const double a = primed_ ? (speed_radps - last_speed_) * inv_period_ : 0.0;
    last_speed_ = speed_radps;
    primed_ = true;
    acceleration_ = a;
    return f_.step(delta_torque_nm) - k_.step(a);
  }

  // The steady state of the compensated loop under a constant Delta T (P(1) = 1, so the bench
  // accelerates at u/J_s): a = F(1) Delta T - K(1) a over J_s, i.e.
  //   a = F(1) Delta T / (J_s + K(1)),   u = J_s a.
  // For conventional, corrector and suppressor F(1) = 1 and K(1) = J_t - J_s: a = Delta T/J_t and
  // u = Delta T/M; for none a = Delta T/J_s and u = Delta T.
  struct SteadyState {
    double accel_radps2;
    double command_nm;
  };
  SteadyState steady_state(double delta_torque_nm) const noexcept;

  // Real-time safe. Primes the loop in that steady state at speed_radps: F with its input Delta T,
  // K with its input a, and the speed history so that the next step, at speed_radps, measures a
  // (the previous sample one period earlier, a T lower). Then a step at (Delta T, speed_radps)
  // returns u, and the plant holding u since before it keeps it there.
  void reset(double delta_torque_nm, double speed_radps) noexcept;

  // Real-time safe. Redesigns F and K for d (the same kind; its period) and primes them in the
  // steady state under delta_torque_nm, as reset() does, but keeps the measured speed history:
  // the next step measures the shaft's true acceleration. False, and nothing changed, for a
  // design model::check refuses, another period, or a strategy built from explicit F and K.
  bool redesign(const model::CompensationDesign& d, double delta_torque_nm) noexcept;

  // The acceleration measured by the last step.
  double acceleration() const noexcept { return acceleration_; }

  StrategyKind kind() const { return kind_; }
  // The design in effect (the last redesign's).
  const model::CompensationDesign& design() const { return design_; }
  // F and K in effect, as transfer functions (allocate: not real-time code).
  dsp::TransferFunction feedforward() const { return f_.transfer_function(); }
  dsp::TransferFunction feedback() const { return k_.transfer_function(); }
  // a/Delta T of the bench under this strategy, composed with the transfer-function algebra
  // from G_a, F and K (unreduced: the poles include those of F).
  dsp::TransferFunction closed_loop() const;

 private:
  void prime(double delta_torque_nm) noexcept;  // F and K in their steady state

  StrategyKind kind_;
  model::CompensationDesign design_;
  bool designed_ = false;  // F and K by design_filters: redesign allowed
  dsp::IirFilter f_;
  dsp::IirFilter k_;
  double inv_period_;
  double last_speed_ = 0.0;
  double acceleration_ = 0.0;
  bool primed_ = false;
};

// The target a/Delta T: a turbine of inertia J_t behind the same delay and hold, P/J_t (eq. 9).
dsp::TransferFunction delayed_turbine(const model::CompensationDesign& d);

}  // namespace wtsim::control
