#pragma once

#include <CLI/CLI.hpp>
#include <span>
#include <string>
#include <vector>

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

// The --out fragment: the bench as identified, for a scenario (bench: delay.k0, delay.lambda,
// inertia_kgm2, viscous_friction_nms), with the same as --set options in a comment.
std::string bench_fragment_yaml(const ident::Estimate& e, const std::string& run);

}  // namespace wtsim::apps
