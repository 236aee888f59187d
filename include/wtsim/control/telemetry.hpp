#pragma once
// The telemetry format of one cycle's control record: the first columns of every telemetry CSV,
// offline (wtsim simulate --out, campaigns) and in real time (wtsim-controller --telemetry).
// Not real-time code: the real-time programs format on their writer thread.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "wtsim/control/controller_core.hpp"
#include "wtsim/ident/identify.hpp"

namespace wtsim::control {

// The column names, time first, units in the names (no newline): time_s, wind_mps,
// speed_radps, accel_radps2, aero_torque_nm, generator_torque_nm, delta_torque_nm, command_nm,
// drive_torque_nm, applied_torque_nm, flags, fault, pitch_deg.
inline constexpr std::size_t kControlRecordColumns = 13;
const char* control_record_csv_header();
// Writes one record's columns into buf (no newline); returns what snprintf returns.
int format_control_record(const ControlRecord& r, char* buf, std::size_t size);
// The inverse: a line's first kControlRecordColumns columns (those of the header; more may follow,
// e.g. the offline references or the real-time figures). nullopt, and *error saying which column
// and what was expected, for a line that is not a record.
std::optional<ControlRecord> parse_control_record(std::string_view line, std::string* error);

// Real-time safe. A record as the identification's sample (what `wtsim identify` reads from the
// CSV: time, speed, the net command and the flags; the drives' reported torque as applied_nm).
ident::CycleSample cycle_sample(const ControlRecord& r) noexcept;

}  // namespace wtsim::control
