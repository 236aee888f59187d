#pragma once
// The bench's CANopen bus: which drives are on it and what the controller's master does with
// them. The paper's bench is a drive motor dragging a generator on one shaft:
//
//   node drive       the drive motor, in CST: target torque T_s = u + T_g/n_s
//   node generator   the generator: kCommanded (default) in CST with the generator law's T_g/n_s;
//                    kMeasured: its own controller (the equipment under test) sets its torque,
//                    and the controller reads its torque actual value (0x6077) for Delta T;
//                    kNone: no generator on the bus (the drive alone makes the net torque u)
//
// Torque signs: each drive's target and actual torque are its own, in ‰ of its rated torque;
// on the shaft the generator's torque is a load (net = drive - generator).
//
// Setup code (allocates, throws std::invalid_argument naming the field).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/master.hpp"

namespace wtsim::bench {

enum class GeneratorMode : std::uint8_t { kCommanded, kMeasured, kNone };
// "commanded", "measured", "none".
const char* to_string(GeneratorMode m) noexcept;
std::optional<GeneratorMode> parse_generator_mode(std::string_view name);

struct BusNode {
  std::string name;        // a label (the drive file's name)
  canopen::NodePlan plan;  // what the master does with it; its node id and units
  // The drive's EDS (the drive file's `eds:`): its emulated drive is then that drive's twin.
  std::shared_ptr<const canopen::Eds> eds;
};

struct BusConfig {
  BusNode drive;
  std::optional<BusNode> generator;  // required unless generator_mode is kNone
  GeneratorMode generator_mode = GeneratorMode::kCommanded;
  std::uint8_t master_node = 16;            // the controller's node id (its heartbeat 0x700 + id)
  std::uint16_t master_heartbeat_ms = 100;  // the master's heartbeat (0: none)
  // The emulated drives' heartbeat consumer time for the master (0x1016): a controller that goes
  // silent this long faults them (0: not watched).
  std::uint16_t drive_consumer_ms = 300;
  // The emulator hosts the generator node (false: a real generator drive is on the bus).
  bool emulate_generator = true;
  // The spin-up and the stop of the drive motor (the scenario's startup and shutdown blocks);
  // its node is the drive motor's, its spin_up and target_radps are the run's owner's to set
  // (the real-time controller always spins up; the offline bench with bench.start: at_rest).
  canopen::SpeedPhasesConfig speed = default_speed_phases();
  static canopen::SpeedPhasesConfig default_speed_phases() {
    canopen::SpeedPhasesConfig v;
    v.ramp_stop = true;  // shutdown.mode: ramp
    return v;
  }
};
void validate(const BusConfig& b);

// The master's configuration: node 0 the drive motor, node 1 the generator (when there is one;
// not commanded when it is measured).
canopen::MasterConfig master_config(const BusConfig& b);
inline constexpr std::size_t kDriveIndex = 0;
inline constexpr std::size_t kGeneratorIndex = 1;

// The emulated CiA 402 drive that answers a node plan exactly as a real one would have to:
// node id, 0x6076 = round(1000 rated torque) mN·m, 0x6072 = max_torque_permille (or
// torque_limit_nm as ‰ of the rated torque, when given), the 0x606C unit (a power of ten of
// min⁻¹, in 0x60A9), 0x1017 = the producer time, the identity when the plan checks one, and a
// heartbeat consumer (0x1016:01) of the master with consumer_ms (0: none). The device name
// (0x1008) is the emulated drive's, the same on every node (config/can/wtsim-drive.eds); 0x6502
// says CST, CSV and PV (its own speed loop, to bring the shaft to speed). It takes
// the writes its dictionary cannot hold (DriveDeviceConfig::accept_foreign_writes): a drive file
// written for a real drive runs on it, and its owner says which writes had no effect.
//
// With an EDS (n.eds) it is that drive's twin instead (see drive_device.hpp): the EDS's
// dictionary and PDOs, at the plan's node id, with the EDS's defaults for what the plain one takes
// from the plan: the identity and name, 0x6502 and the power-on 0x6060, 0x605A, 0x605E, 0x6072,
// 0x6087, 0x1017, 0x1016. Its rated torque is the EDS's 0x6076 default, or the plan's where the
// EDS leaves it 0 (set at commissioning: the twin's 0x6076 then holds the plan's); its velocity
// unit is 0x60A9's default when that is 10^e min⁻¹ (-6 <= e <= 3), else the plan's. Nothing is
// taken that the EDS lacks; the master's writes and mapping are checked against it. The
// consumer_ms and torque_limit_nm still apply (the emulation's watchdog of the master and its
// torque limit, when the scenario sets them).
//
// Its speed loop (CSV, PV) is tuned to shaft_inertia_kgm2, as a drive's commissioning tunes it
// to its shaft. Throws std::invalid_argument when no emulated drive can be that one.
canopen::DriveDeviceConfig emulated_device_config(const BusNode& n, std::uint8_t master_node,
                                                  std::uint16_t consumer_ms,
                                                  std::optional<double> torque_limit_nm = {},
                                                  double shaft_inertia_kgm2 = 1.0);

// The generator's emulated drive (b.generator): emulated_device_config() of it; a measured one
// (run by its own controller, EmulatorNode) neither watches the master's heartbeat nor faults
// when the master takes it out of NMT operational (its own controller keeps its power stage).
canopen::DriveDeviceConfig emulated_generator_config(const BusConfig& b,
                                                     std::optional<double> torque_limit_nm = {},
                                                     double shaft_inertia_kgm2 = 1.0);

// What an emulated drive took without effect (the writes its dictionary cannot hold) and what its
// twin's EDS has that it left out, one line per object, for its owner to say once (the offline
// bench's warnings, wtsim-emulator's log). Not real-time: allocates.
std::vector<std::string> emulation_notes(const canopen::DriveDevice& d);

}  // namespace wtsim::bench
