#pragma once
// The converter and motor: what a drive on the bus does, with no clock or socket inside.
//
//   on_sync(t):     advance the shaft to t, sample omega(t), answer with a feedback
//   on_command(t):  the net torque (drive - generator) takes effect at the last SYNC's arrival
//                   + (k0 + lambda0) T and is held (zero-order hold) until the next one does
//   advance_to(t):  integrate J_s omega' = tau - b omega in sub-steps (ContinuousPlant)
//
// Real-time safe after construction.

#include <cstdint>

#include "wtsim/can/messages.hpp"
#include "wtsim/model/plant.hpp"

namespace wtsim::emulator {

struct EmulatorConfig {
  double inertia_kgm2 = 0.72;
  double viscous_friction_nms = 0.0;
  double delay_s = 0.18;  // (k0 + lambda0) T
  double substep_s = 1e-3;
  double initial_speed_radps = 0.0;
  double initial_torque_nm = 0.0;
};

struct EmulatorStats {
  std::uint64_t syncs = 0;
  std::uint64_t commands = 0;
  std::uint64_t commands_dropped = 0;  // delay line full
};

class EmulatorCore {
 public:
  explicit EmulatorCore(const EmulatorConfig& c);

  can::FeedbackMsg on_sync(const can::SyncMsg& s, double t) noexcept;
  void on_command(const can::CommandMsg& c, double t) noexcept;
  void advance_to(double t) noexcept { plant_.advance_to(t); }

  double speed() const noexcept { return plant_.speed(); }
  double applied_torque() const noexcept { return plant_.applied_torque(); }
  const EmulatorStats& stats() const noexcept { return stats_; }

 private:
  EmulatorConfig c_;
  model::ContinuousPlant plant_;
  double last_sync_t_ = 0.0;
  EmulatorStats stats_;
};

}  // namespace wtsim::emulator
