#pragma once
// The bench plant: command delay (k0 + lambda0) T, zero-order hold, shaft inertia J_s.
//
// At the sampling instants (theory note, eq. 5):
//   omega_{k+1} = omega_k + (T/J_s) (lambda0 u_{k-k0-1} + (1 - lambda0) u_{k-k0})
//   G_omega(z)  = z^-k0 ((1 - lambda0) T z^-1 + T z^-1/(z - 1)) / J_s
// and the backward-difference acceleration a_k = (omega_k - omega_{k-1})/T is
//   G_a(z) = P(z)/J_s,  P(z) = (1 - lambda0) z^-(k0+1) + lambda0 z^-(k0+2).

#include <array>
#include <cstddef>
#include <span>

#include "wtsim/dsp/iir_filter.hpp"
#include "wtsim/dsp/transfer_function.hpp"
#include "wtsim/model/design.hpp"

namespace wtsim::model {

// P(z), the delay-and-hold polynomial; P(1) = 1.
dsp::Poly delay_polynomial(int k0, double lambda0);
// Real-time safe: the same coefficients into out (k0 + 3 of them: z^0 .. z^-(k0+2), the last
// two the taps). False, out untouched, when out is shorter.
bool delay_polynomial(int k0, double lambda0, std::span<double> out) noexcept;
// P(z)/J: the acceleration of inertia J fed through the bench's delay and hold.
dsp::TransferFunction delayed_acceleration(const CompensationDesign& d, double inertia_kgm2);
// G_a = P/J_s, the bench's acceleration response to its net torque command.
dsp::TransferFunction acceleration_plant(const CompensationDesign& d);
// G_omega in the form of eq. 5, speed response to the torque command.
dsp::TransferFunction speed_plant(const CompensationDesign& d);

// The bench at the sampling instants, the eq. 5 difference equation run as a filter.
// Real-time safe after construction.
class SampledPlant {
 public:
  SampledPlant(const CompensationDesign& d, double initial_speed_radps);
  // Takes u_k, returns omega_{k+1}. G_omega is strictly proper (its leading coefficient is
  // zero), so after u_k is in, the filter's free response state0() is already omega_{k+1}.
  double step(double torque_command) noexcept {
    g_.step(torque_command);
    return speed_ = omega0_ + g_.state0();
  }
  double speed() const noexcept { return speed_; }

 private:
  dsp::IirFilter g_;
  double omega0_;
  double speed_;
};

// The shaft in continuous time: J omega' = tau - b omega, tau the held (zero-order hold) torque.
// Commands are scheduled for the instant they take effect; advance_to() integrates in sub-steps
// no longer than max_substep_s and splits exactly at every instant a command takes effect, so a
// piecewise-constant torque is integrated exactly (closed form of the linear ODE).
// Real-time safe after construction.
class ContinuousPlant {
 public:
  static constexpr std::size_t kMaxPending = 128;

  ContinuousPlant(double inertia_kgm2, double viscous_friction_nms, double max_substep_s,
                  double initial_speed_radps = 0.0, double initial_torque_nm = 0.0);

  // The command takes effect at apply_time_s and holds until the next one does. Commands may
  // be scheduled in any order; one scheduled in the past takes effect at once. Returns false
  // (and drops the command) when kMaxPending commands are already waiting.
  bool schedule(double apply_time_s, double torque_nm) noexcept;
  // Drops every command not yet in effect.
  void clear_pending() noexcept { count_ = 0; }
  // Drops the commands that would take effect after time_s (superseded by a newer command that
  // takes effect at time_s).
  void drop_after(double time_s) noexcept;
  // Integrates up to time_s (no-op when time_s <= time()).
  void advance_to(double time_s) noexcept;

  double time() const noexcept { return time_; }
  double speed() const noexcept { return speed_; }
  double applied_torque() const noexcept { return torque_; }
  // Time at which the held torque last changed.
  double last_apply_time() const noexcept { return last_apply_; }
  std::size_t pending() const noexcept { return count_; }
  std::size_t substeps() const noexcept { return substeps_; }
  double inertia() const noexcept { return inertia_; }

 private:
  struct Pending {
    double time;
    double torque;
  };
  void integrate(double dt) noexcept;
  void apply_due() noexcept;

  double inertia_;
  double friction_;
  double max_substep_;
  double time_ = 0.0;
  double speed_;
  double torque_;
  double last_apply_ = 0.0;
  std::size_t substeps_ = 0;
  std::array<Pending, kMaxPending> queue_{};  // sorted by time, queue_[0] earliest
  std::size_t count_ = 0;
};

}  // namespace wtsim::model
