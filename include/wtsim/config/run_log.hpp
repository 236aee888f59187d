#pragma once
// A run's recorded log read as the identification's samples (ident::CycleSample), from a file:
// the telemetry CSV (control/telemetry_samples.hpp reads it, by column name) or a `candump -L`
// log of the bus (canopen/candump.hpp reads its lines), decoded with the drives' node ids and
// units from their drive files or a scenario. wtsim identify reads either; the two are told apart
// by content (is_candump_log), not by name. Not real-time code.

#include <istream>
#include <optional>
#include <string>
#include <vector>

#include "wtsim/bench/bus_config.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/ident/identify.hpp"

namespace wtsim::config {

// The telemetry CSV at path (control::read_cycle_samples, its messages "path:line:column: ...").
// Throws std::runtime_error "path: ..." too on a directory or a file that cannot be read.
std::vector<ident::CycleSample> read_telemetry_csv(const std::string& path,
                                                   double torque_quantum_nm = 0.0,
                                                   bool use_applied = true);

// The drives a candump log is decoded with: their node ids and units (the drive files'), and what
// the generator is on the bus.
struct CandumpNodes {
  canopen::NodePlan drive;
  std::optional<canopen::NodePlan> generator;  // none: the drive alone makes the net torque
  bench::GeneratorMode generator_mode = bench::GeneratorMode::kCommanded;
  std::string drive_label = "the drive file";  // where they came from, for the messages
  std::string generator_label = "the generator file";
};
// A scenario's bus (its can.drive_file, can.generator_file and can.generator_mode), labelled
// "scenario_path: can.drive_file (name)".
CandumpNodes candump_nodes_of_scenario(const bench::BusConfig& can,
                                       const std::string& scenario_path);
// The drive files (load_drive_file; generator_file empty: no generator), labelled by their paths;
// the generator commanded when there is one, else kNone.
CandumpNodes candump_nodes_of_drive_files(const std::string& drive_file,
                                          const std::string& generator_file);

// Whether a file's first non-empty line is a `candump -L` line ("(1700000000.123456) vcan0
// 181#..."), by content, not by name. False for a file that cannot be read.
bool is_candump_log(const std::string& path);

// A `candump -L` log of the bus as the identification's samples, by the default PDO layout
// (canopen::kDefaultRpdo1Mapping, kDefaultTpdo1Mapping; a node whose mapping is configured
// otherwise is refused, as are a drive and a generator of one node id). Each SYNC (0x080) starts
// a cycle at its timestamp: the speed is the drive's first TPDO1 velocity actual (0x180 + id,
// 0x606C, i32) after it, before the next SYNC (none: held, the previous speed); the command is
// the drive's RPDO1 target torque (0x200 + id, 0x6071, i16 per-thousand of its rated torque)
// after it, minus the generator's (its RPDO1 target when commanded, its TPDO1 torque actual
// 0x6077 when measured). A cycle without the drive's RPDO1 (or a commanded generator's), or with
// a controlword other than 0x000F (Operation enabled: the start-up, the stop, a fault reaction),
// is excluded (flagged faulted: the taps around it are not the commands). applied_nm
// (use_applied) is the TPDO1 torque actual, drive - generator. Other ids, extended ids and
// remote frames are ignored. Throws std::runtime_error "name:line: ..." on a line it cannot read
// or a PDO of the wrong length, and "name: ..." on a log without SYNC or without the drive's
// PDOs.
std::vector<ident::CycleSample> read_candump_log(std::istream& in, const std::string& name,
                                                 const CandumpNodes& nodes,
                                                 bool use_applied = true);
// The same from the file at path; "path: ..." too on a directory or a file that cannot be read.
std::vector<ident::CycleSample> read_candump_log(const std::string& path, const CandumpNodes& nodes,
                                                 bool use_applied = true);

}  // namespace wtsim::config
