#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "wtsim/bench/bus_config.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/ident/identify.hpp"

namespace wtsim::apps {

// Registers `wtsim identify` on app; the callback runs it.
void add_identify_command(CLI::App& app);

// The telemetry CSV of a run (wtsim simulate --out, a campaign, wtsim-controller --telemetry) as
// the identification's samples, by its header's column names: time_s, speed_radps, flags, and
// command_nm, or with torque_quantum_nm > 0 drive_torque_nm and generator_torque_nm, each rounded
// to a multiple of the quantum as the wire carries them (per-thousand of a drive's rated
// torque); applied_torque_nm, when there is one and use_applied, as the drives' reported torque.
// Throws std::runtime_error "path:line:column: ..." on input it cannot read.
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

// Whether a file's first non-empty line is a `candump -L` line ("(1700000000.123456) vcan0
// 181#..."), by content, not by name.
bool is_candump_log(const std::string& path);

// A `candump -L` log of the bus as the identification's samples, by the default PDO layout
// (canopen::kDefaultRpdo1Mapping, kDefaultTpdo1Mapping; a node whose mapping is configured
// otherwise is refused). Each SYNC (0x080) starts a cycle at its timestamp: the speed is the
// drive's first TPDO1 velocity actual (0x180 + id, bytes 2..5, i32) after it, before the next
// SYNC (none: held, the previous speed); the command is the drive's RPDO1 target torque
// (0x200 + id, bytes 2..3, i16 per-thousand of its rated torque) after it, minus the generator's
// (its RPDO1 target when commanded, its TPDO1 torque actual when measured). A cycle without the
// drive's RPDO1 (or a commanded generator's), or with a controlword other than 0x000F (Operation
// enabled: the start-up, the stop, a fault reaction), is excluded (flagged faulted: the taps
// around it are not the commands). applied_nm (use_applied) is the TPDO1 torque actual,
// drive - generator. Other ids are ignored. Throws std::runtime_error "path:line: ..." on a line
// it cannot read or a PDO of the wrong length, and "path: ..." on a log without SYNC or without
// the drive's PDOs.
std::vector<ident::CycleSample> read_candump_log(const std::string& path, const CandumpNodes& nodes,
                                                 bool use_applied = true);

// The --out fragment: the bench as identified, for a scenario (bench: delay.k0, delay.lambda,
// inertia_kgm2, viscous_friction_nms), with the same as --set options in a comment.
std::string bench_fragment_yaml(const ident::Estimate& e, const std::string& run);

// The estimate as `wtsim identify --json` prints it: the keys (k0, lambda, inertia_kgm2,
// viscous_friction_nms, lambda_ci, inertia_ci, friction_ci, k0_margin, residual_rms, cycles),
// how they came about, and determined / refused / reason.
nlohmann::json identify_json(const ident::Result& r, const std::string& run, int k0_min,
                             double torque_quantum_nm, const std::string& covariance);
// An identification run's outputs (wtsim simulate --out, wtsim-controller --identify), written
// atomically: the estimate as JSON (json_path; none when empty) and, when it is determined, the
// design fragment (fragment_path; none when empty).
void write_identification(const ident::Result& r, const std::string& run, int k0_min,
                          const std::string& json_path, const std::string& fragment_path);

}  // namespace wtsim::apps
