#pragma once
// The paper's Fig. 4 as a table (wtsim analyze --deviation-csv): the corrector's and the
// suppressor's acceleration deviation from the delayed turbine's against the multiple M, under a
// unit sinusoidal Delta T (deviation_at in analysis.hpp, for each M). Not real-time code.

#include <span>
#include <string>

#include "wtsim/model/design.hpp"

namespace wtsim::control {

// The table as CSV, a header and one row a multiple: multiple, frequency_hz,
// target_amplitude_mps2_per_nm, corrector_deviation_amplitude,
// corrector_deviation_peak_time_domain, suppressor_deviation_amplitude,
// suppressor_deviation_peak_time_domain, corrector_deviation_relative (corrector / target), to 10
// significant digits. base's design with each of multiples (none: 1, 1.5, ..., 20); base and
// frequency_hz are the caller's to validate (model::validate; in (0, 1/(2T))).
std::string deviation_table_csv(const model::CompensationDesign& base, double frequency_hz,
                                std::span<const double> multiples);

}  // namespace wtsim::control
