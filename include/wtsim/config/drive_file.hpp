#pragma once
// A drive file (config/drives/*.yaml): what the controller's CANopen master does with one CiA 402
// drive (canopen::NodePlan) and the drive's units for the controller's conversions. The shipped
// files: wtsim-emulated.yaml (node 1, the emulated drive), wtsim-emulated-generator.yaml (node 2)
// and template-real-drive.yaml (every key, commented, for an engineer's own drive).
//
//   key                     type, range                          default
//   name                    string (a label)                     ""
//   node_id                 integer 1..127                       required
//   rated_torque_nm         number in (0, 4e6)                   required (0x6076 / 1000)
//   max_torque_permille     integer 1..32767                     1000
//   velocity_unit_rpm       number > 0 (one 0x606C unit, min⁻¹)  0.001
//   heartbeat_ms            integer 0..65535 (the drive's 0x1017) 100
//   consumer_heartbeat_ms   0, or heartbeat_ms < t <= 65535       3 heartbeat_ms (max 65535)
//   verify_rated_torque     bool (read 0x6076 back and compare)  false
//   verify_velocity_unit    bool (read 0x60A9 and compare with velocity_unit_rpm, which must
//                           then be a power of ten)             false
//   identity                {vendor_id, product_code}: u32 each  absent: not checked
//   sdo_writes              list of {index 0x1000..0xFFFF, subindex 0..255 (0), size 1..4,
//                           value (signed or unsigned, fitting size bytes)}; not 0x6060 or
//                           0x1017, which the master writes itself     []
//   pdo_mapping             default, or {rpdo1: [...], tpdo1: [...]} of {index, subindex (0),
//                           bits}; see canopen::rpdo1_mapping_problem()  default
//   timeouts                {boot_up_ms 5000, sdo_ms 500, state_step_ms 1000}: 1..600000 each
//   eds                     the drive's EDS (CiA 306), relative to this file    absent
//                           (the emulated drive is then that drive's twin: see
//                           bench::emulated_device_config)
//
// Integers are decimal or 0x hexadecimal; a leading 0 is refused (YAML would read it as octal).
// Setup code: not real-time safe.

#include <yaml-cpp/yaml.h>

#include <memory>
#include <string>
#include <vector>

#include "wtsim/bench/bus_config.hpp"
#include "wtsim/canopen/eds.hpp"

#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/master.hpp"

namespace wtsim::config {

struct DriveFile {
  std::string source;  // the file it was read from
  std::string name;
  canopen::NodePlan plan;
  std::string eds_path;                     // `eds:`, resolved; empty when not given
  std::shared_ptr<const canopen::Eds> eds;  // read from eds_path
  // The bench's view of it: name, plan and EDS.
  bench::BusNode bus_node() const { return {name, plan, eds}; }
};

// Throws ConfigError ("file:line:column: key 'k': found X, expected Y"; unknown keys refused).
// sets: "key.path=value" overrides, as for scenarios.
DriveFile load_drive_file(const std::string& path, const std::vector<std::string>& sets = {});
DriveFile read_drive_file(const YAML::Node& root, const std::string& path);

// The emulated CiA 402 drive that answers this file (bench::emulated_device_config of its
// bus_node(); the twin of its drive when it names an EDS) exactly as a real one would have to: node
// id, 0x6076 = round(1000 rated_torque_nm) mN·m, 0x6072 = max_torque_permille, the 0x606C unit (a
// power of ten of min⁻¹, stated in 0x60A9), 0x1017 = heartbeat_ms, and the identity's vendor and
// product when the file gives one. Its heartbeat consumer (0x1016:01) watches the master
// (master_node) with master_consumer_ms (0: not watched). Throws ConfigError naming the file and
// key when the file asks for what the emulated drive cannot be (a velocity unit that is not
// 10^-6..10^3 min⁻¹, a rated torque beyond 0x6076's u32).
canopen::DriveDeviceConfig emulated_device_config(const DriveFile& f, std::uint8_t master_node,
                                                  std::uint16_t master_consumer_ms);

}  // namespace wtsim::config
