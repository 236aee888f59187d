#pragma once
// The telemetry CSV (telemetry.hpp's format: wtsim simulate --out, a campaign, wtsim-controller
// --telemetry) read as the identification's samples, by the header's column names, so any CSV
// with those columns will do: time_s, speed_radps, flags (kRecord* bits), and command_nm, or,
// regressing on the torques as the wire carries them (torque_quantum_nm > 0), drive_torque_nm
// and generator_torque_nm, each rounded to a multiple of the quantum (per-thousand of a drive's
// rated torque); applied_torque_nm, when there is one and use_applied, as the drives' reported
// torque. Not real-time code. The file itself is opened by config/run_log.hpp.

#include <istream>
#include <string>
#include <vector>

#include "wtsim/ident/identify.hpp"

namespace wtsim::control {

// Reads in (called name in the messages) to its end. Throws std::runtime_error
// "name:line:column: column 'x': ..." on a field it cannot read, "name:line: ..." on a line with
// another number of fields than the header, "name:1: no column 'x' ..." and "name: ..." on an
// empty input, a read error or no cycles after the header. Time must increase line by line.
std::vector<ident::CycleSample> read_cycle_samples(std::istream& in, const std::string& name,
                                                   double torque_quantum_nm = 0.0,
                                                   bool use_applied = true);

}  // namespace wtsim::control
