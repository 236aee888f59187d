#include "wtsim/control/deviation_table.hpp"

#include <sstream>
#include <vector>

#include "wtsim/control/analysis.hpp"

namespace wtsim::control {

std::string deviation_table_csv(const model::CompensationDesign& base, double frequency_hz,
                                std::span<const double> multiples) {
  std::ostringstream csv;
  csv.precision(10);
  csv << "multiple,frequency_hz,target_amplitude_mps2_per_nm,corrector_deviation_amplitude,"
         "corrector_deviation_peak_time_domain,suppressor_deviation_amplitude,"
         "suppressor_deviation_peak_time_domain,corrector_deviation_relative\n";
  std::vector<double> ms(multiples.begin(), multiples.end());
  if (ms.empty()) {
    for (int i = 0; i <= 38; ++i) ms.push_back(1.0 + 0.5 * i);
  }
  for (double m : ms) {
    model::CompensationDesign d = base;
    d.multiple = m;
    const DeviationPoint p = deviation_at(d, frequency_hz);
    csv << m << ',' << frequency_hz << ',' << p.target_amplitude << ',' << p.corrector_amplitude
        << ',' << p.corrector_peak_time << ',' << p.suppressor_amplitude << ','
        << p.suppressor_peak_time << ',' << p.corrector_amplitude / p.target_amplitude << '\n';
  }
  return csv.str();
}

}  // namespace wtsim::control
