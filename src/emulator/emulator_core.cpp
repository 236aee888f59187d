#include "wtsim/emulator/emulator_core.hpp"

namespace wtsim::emulator {

EmulatorCore::EmulatorCore(const EmulatorConfig& c)
    : c_(c),
      plant_(c.inertia_kgm2, c.viscous_friction_nms, c.substep_s, c.initial_speed_radps,
             c.initial_torque_nm) {}

can::FeedbackMsg EmulatorCore::on_sync(const can::SyncMsg& s, double t) noexcept {
  plant_.advance_to(t);
  last_sync_t_ = t;
  ++stats_.syncs;
  return {plant_.speed(), plant_.applied_torque(), can::kStatusEnabled, s.counter};
}

void EmulatorCore::on_command(const can::CommandMsg& c, double /*t*/) noexcept {
  ++stats_.commands;
  if (!plant_.schedule(last_sync_t_ + c_.delay_s, c.drive_torque_nm - c.generator_torque_nm)) {
    ++stats_.commands_dropped;
  }
}

}  // namespace wtsim::emulator
