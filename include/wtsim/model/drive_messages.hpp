#pragma once
// What the controller core and the drives say to each other each cycle, independent of the wire:
// a feedback from the drives, a command to them. The controller core speaks these; the bench's
// CANopen side (bench::ControllerNode) maps them to the drives' PDOs, in their units, and the
// offline bench's ideal bus passes them as they are.

#include <cstdint>

namespace wtsim::model {

// Control bits of the command.
inline constexpr std::uint8_t kControlEnable = 0x01;      // torque wanted (0: zero torque)
inline constexpr std::uint8_t kControlResetFault = 0x02;  // the drives' latched faults: reset

struct CommandMsg {
  double drive_torque_nm = 0.0;      // motor (drive) torque on the bench shaft
  double generator_torque_nm = 0.0;  // load (generator) torque on the bench shaft
  std::uint8_t control = 0;
};

// Status bits of the feedback.
inline constexpr std::uint8_t kStatusEnabled = 0x01;  // the drive makes torque (Operation enabled)
inline constexpr std::uint8_t kStatusFault = 0x02;    // a drive reports a fault
// The drive does not apply the commanded torque: it limits it (CiA 402 statusword bit 11,
// internal limit active), or refused it.
inline constexpr std::uint8_t kStatusCommandRefused = 0x08;

struct FeedbackMsg {
  double speed_radps = 0.0;
  double applied_torque_nm = 0.0;  // net torque on the shaft now (drive - generator)
  // The generator's torque as it reports it (a load on the shaft): used for Delta T when the
  // generator is measured (ControllerConfig::generator_measured).
  double generator_torque_nm = 0.0;
  std::uint8_t status = 0;
};

}  // namespace wtsim::model
