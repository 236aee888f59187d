#pragma once
// The telemetry format of one cycle's control record: the first columns of every telemetry CSV,
// offline (wtsim simulate --out, campaigns) and in real time (wtsim-controller --telemetry).
// Not real-time code: the real-time programs format on their writer thread.

#include <cstddef>

#include "wtsim/control/controller_core.hpp"
#include "wtsim/ident/identify.hpp"

namespace wtsim::control {

// The column names, time first, units in the names (no newline).
const char* control_record_csv_header();
// Writes one record's columns into buf (no newline); returns what snprintf returns.
int format_control_record(const ControlRecord& r, char* buf, std::size_t size);

// Real-time safe. A record as the identification's sample (what `wtsim identify` reads from the
// CSV: time, speed, the net command and the flags; the drives' reported torque as applied_nm).
ident::CycleSample cycle_sample(const ControlRecord& r) noexcept;

}  // namespace wtsim::control
