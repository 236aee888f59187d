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
#include <optional>
#include <string>
#include <string_view>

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
// (0x1008) is the emulated drive's, the same on every node (config/can/wtsim-drive.eds). Throws
// std::invalid_argument when no emulated drive can be that one.
canopen::DriveDeviceConfig emulated_device_config(const BusNode& n, std::uint8_t master_node,
                                                  std::uint16_t consumer_ms,
                                                  std::optional<double> torque_limit_nm = {});

// The generator's emulated drive (b.generator): emulated_device_config() of it; a measured one
// (run by its own controller, EmulatorNode) neither watches the master's heartbeat nor faults
// when the master takes it out of NMT operational (its own controller keeps its power stage).
canopen::DriveDeviceConfig emulated_generator_config(const BusConfig& b,
                                                     std::optional<double> torque_limit_nm = {});

}  // namespace wtsim::bench
