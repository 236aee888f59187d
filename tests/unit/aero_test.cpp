#include "wtsim/model/aero.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "wtsim/model/design.hpp"
#include "wtsim/model/turbine.hpp"

namespace wtsim::model {
namespace {

using ::testing::HasSubstr;

TEST(CpAnalytic, HandComputedValue) {
  // lambda = 6, beta = 0: 1/li = 1/6 - 0.035 = 0.131667
  const double inv_li = 1.0 / 6.0 - 0.035;
  const double expected = 0.5176 * (116.0 * inv_li - 5.0) * std::exp(-21.0 * inv_li) + 0.0068 * 6.0;
  EXPECT_NEAR(cp_analytic(6.0, 0.0), expected, 1e-15);
  EXPECT_NEAR(expected, 0.3757, 1e-4);     // and the number itself, by hand
  EXPECT_EQ(cp_analytic(20.0, 0.0), 0.0);  // -1.1 before the clamp at zero
  EXPECT_EQ(cp_analytic(-1.0, 0.0), 0.0);
}

TEST(CpAnalytic, MaximumNear048AtTsr81) {
  const auto [cp, tsr] = PowerCoefficient().maximum(0.0);
  EXPECT_NEAR(cp, 0.48, 0.005);
  EXPECT_NEAR(tsr, 8.1, 0.05);
  // Pitching reduces it.
  EXPECT_LT(PowerCoefficient().maximum(5.0).first, cp);
}

constexpr const char* kTable = R"(# ----- Rotor performance tables for a test turbine -----

# Pitch angle vector, 3 entries - x axis (matrix columns) (deg)
0.0   2.0   4.0
# TSR vector, 2 entries - y axis (matrix rows) (-)
6.0   8.0
# Wind speed vector - z axis (m/s)
11.4

# Power coefficient

0.40   0.36   0.30
0.48   0.42   0.34

#  Thrust coefficient

0.7 0.6 0.5
0.8 0.7 0.6

# Torque coefficent

0.06 0.05 0.04
0.06 0.05 0.04
)";

TEST(RoscoTable, RoundTripAndBilinear) {
  const CpTable t = parse_rosco_cp_table(kTable, "test.txt");
  ASSERT_EQ(t.pitch_deg.size(), 3u);
  ASSERT_EQ(t.tsr.size(), 2u);
  EXPECT_DOUBLE_EQ(t.eval(6.0, 0.0), 0.40);
  EXPECT_DOUBLE_EQ(t.eval(8.0, 4.0), 0.34);
  // Midpoint of the first cell: mean of its four corners.
  EXPECT_NEAR(t.eval(7.0, 1.0), (0.40 + 0.36 + 0.48 + 0.42) / 4.0, 1e-15);
  // Along TSR at pitch 2: linear between 0.36 and 0.42.
  EXPECT_NEAR(t.eval(6.5, 2.0), 0.36 + 0.25 * 0.06, 1e-15);
  // Clamped outside.
  EXPECT_DOUBLE_EQ(t.eval(20.0, -5.0), 0.48);
  const PowerCoefficient cp(t);
  EXPECT_TRUE(cp.tabulated());
  EXPECT_NEAR(cp.maximum(0.0).first, 0.48, 1e-12);
}

void expect_table_error(const std::string& text, const char* what) {
  try {
    parse_rosco_cp_table(text, "bad.txt");
    FAIL() << "accepted: " << what;
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.txt:"));
    EXPECT_THAT(e.what(), HasSubstr(what));
  }
}

TEST(RoscoTable, MalformedFilesNameTheLine) {
  std::string t = kTable;
  expect_table_error(std::string(t).replace(t.find("0.36   0.30"), 11, "0.36"), "3");
  std::string wrong_rows = t;
  wrong_rows.erase(wrong_rows.find("0.48   0.42   0.34\n"), 19);
  expect_table_error(wrong_rows, "rows");
  expect_table_error(std::string(t).replace(t.find("0.42"), 4, "abc"), "'abc'");
  expect_table_error(std::string(t).replace(t.find("6.0   8.0"), 9, "8.0   6.0"),
                     "strictly increasing");
  expect_table_error(std::string(t).replace(t.find("0.42"), 4, "nan"), "'nan'");
  try {
    parse_rosco_cp_table(std::string(t).replace(t.find("0.42"), 4, "abc"), "bad.txt");
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.txt:13:"));  // the line of the bad value
  }
}

TEST(Turbine, MpptOperatingPointIsBalanced) {
  TurbineParams p;  // the defaults: R 6.5 m, n_g 11, n_s 4, analytic Cp
  const Turbine t(p);
  for (double v : {5.0, 8.0, 11.0}) {
    const double w = t.optimal_shaft_speed(v);
    // Hand: w_g = lambda_opt v / R n_g
    EXPECT_NEAR(w, t.tsr_opt() * v / 6.5 * 11.0, 1e-12);
    // At the optimum the MPPT torque balances the aerodynamic torque.
    EXPECT_NEAR(t.delta_torque(v, w, 0.0), 0.0, 1e-9 * t.aero_torque_bench(v, w));
    // Aerodynamic power at the bench: 0.5 rho pi R^2 v^3 Cp_max / n_s
    const double p_bench = 0.5 * 1.225 * M_PI * 6.5 * 6.5 * v * v * v * t.cp_max() / 4.0;
    EXPECT_NEAR(t.aero_torque_bench(v, w) * w, p_bench, 1e-9 * p_bench);
  }
  // Above the optimal speed the generator wins (the MPPT point is stable).
  const double w8 = t.optimal_shaft_speed(8.0);
  EXPECT_LT(t.delta_torque(8.0, 1.1 * w8, 0.0), 0.0);
  EXPECT_GT(t.delta_torque(8.0, 0.9 * w8, 0.0), 0.0);
}

TEST(Turbine, GeneratorLawsAndLimits) {
  TurbineParams p;
  p.capacity_scale = 2.0;
  p.generator.kind = GeneratorLaw::Kind::kProfile;
  p.generator.profile = {{0.0, 10.0}, {10.0, 30.0}};
  p.generator.torque_max_nm = 25.0;
  const Turbine t(p);
  EXPECT_NEAR(t.generator_torque_bench(100.0, 5.0), 20.0 / 2.0, 1e-12);
  EXPECT_NEAR(t.generator_torque_bench(100.0, 10.0), 25.0 / 2.0, 1e-12);  // limited
  EXPECT_NEAR(t.generator_torque_bench(100.0, -1.0), 10.0 / 2.0, 1e-12);
  p.generator.kind = GeneratorLaw::Kind::kConstant;
  p.generator.torque_nm = 7.0;
  EXPECT_NEAR(Turbine(p).generator_torque_bench(1.0, 0.0), 3.5, 1e-15);
  p.generator.kind = GeneratorLaw::Kind::kMppt;
  p.generator.k_opt_nms2 = 0.01;
  p.generator.torque_max_nm = 1e9;
  EXPECT_NEAR(Turbine(p).generator_torque_bench(100.0, 0.0), 0.01 * 1e4 / 2.0, 1e-12);
  p.rotor_radius_m = -1.0;
  EXPECT_THROW(Turbine{p}, ParameterError);
}

}  // namespace
}  // namespace wtsim::model
