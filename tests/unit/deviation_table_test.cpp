// The paper's Fig. 4 as a table: one row a multiple (1, 1.5, ..., 20 by default), each row the
// deviation_at() of the design at that multiple.
#include "wtsim/control/deviation_table.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "wtsim/control/analysis.hpp"

namespace wtsim::control {
namespace {

using ::testing::StartsWith;

model::CompensationDesign base() {
  model::CompensationDesign d;
  d.period_s = 0.04;
  d.shaft_inertia_kgm2 = 0.72;
  d.delay_cycles = 4;
  d.delay_fraction = 0.5;
  d.multiple = 1.0;
  return d;
}

std::vector<std::string> lines(const std::string& csv) {
  std::vector<std::string> out;
  std::istringstream in(csv);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(DeviationTable, OneRowAMultiple) {
  const std::vector<double> ms{2.5};
  const auto l = lines(deviation_table_csv(base(), 1.0, ms));
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[0],
            "multiple,frequency_hz,target_amplitude_mps2_per_nm,corrector_deviation_amplitude,"
            "corrector_deviation_peak_time_domain,suppressor_deviation_amplitude,"
            "suppressor_deviation_peak_time_domain,corrector_deviation_relative");
  model::CompensationDesign d = base();
  d.multiple = 2.5;
  const DeviationPoint p = deviation_at(d, 1.0);
  std::ostringstream want;
  want.precision(10);
  want << 2.5 << ',' << 1 << ',' << p.target_amplitude << ',' << p.corrector_amplitude;
  EXPECT_THAT(l[1], StartsWith(want.str()));
}

TEST(DeviationTable, TheDefaultMultiples) {
  const auto l = lines(deviation_table_csv(base(), 1.0, {}));
  ASSERT_EQ(l.size(), 40u);  // 1, 1.5, ..., 20
  EXPECT_THAT(l[1], StartsWith("1,1,"));
  EXPECT_THAT(l[39], StartsWith("20,1,"));
}

}  // namespace
}  // namespace wtsim::control
