// `wtsim analyze` as a user runs it.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../support/process.hpp"

namespace {

using ::testing::HasSubstr;
using wtsim::test::run_process;

TEST(AnalyzeCli, JsonHasTheDocumentedKeys) {
  const auto r = run_process({WTSIM_BIN, "analyze", "--k0", "4", "--lambda", "0.5", "--multiple",
                              "2.5", "10", "20", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j["conventional_stability_limit"].is_number());
  const double limit = j["conventional_stability_limit"];
  EXPECT_GT(limit, 1.0);
  EXPECT_LT(limit, 2.5);
  ASSERT_EQ(j["strategies"].size(), 12u);  // 4 strategies x 3 multiples
  for (const auto& s : j["strategies"]) {
    const std::string name = s["name"];
    const double m = s["multiple"];
    const bool stable = s["stable"];
    const double mod = s["max_pole_modulus"];
    EXPECT_EQ(stable, mod < 1.0);
    if (name == "conventional") {
      EXPECT_EQ(stable, m < limit);
    }
    if (name == "suppressor" || name == "corrector") {
      EXPECT_TRUE(stable);
      EXPECT_NEAR(s["dc_gain"].get<double>(), 1.0 / (m * 0.72), 1e-12);
    }
  }
}

TEST(AnalyzeCli, NoDelayLimitIsTwo) {
  const auto r = run_process({WTSIM_BIN, "analyze", "--k0", "0", "--lambda", "0", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NEAR(nlohmann::json::parse(r.out)["conventional_stability_limit"].get<double>(), 2.0,
              1e-10);
}

TEST(AnalyzeCli, TextOutputNamesStrategiesAndLimit) {
  const auto r = run_process({WTSIM_BIN, "analyze", "--multiple", "2.5"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("conventional stability limit M*"));
  EXPECT_THAT(r.out, HasSubstr("suppressor"));
  EXPECT_THAT(r.out, HasSubstr("closed-loop poles"));
}

TEST(AnalyzeCli, InvalidParametersAreRefusedClearly) {
  auto r = run_process({WTSIM_BIN, "analyze", "--lambda", "1.5"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("lambda0"));
  EXPECT_THAT(r.err, HasSubstr("1.5"));
  EXPECT_THAT(r.err, HasSubstr("[0, 1)"));
  r = run_process({WTSIM_BIN, "analyze", "--multiple", "0.9"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("M (multiple) = 0.9"));
  r = run_process({WTSIM_BIN, "analyze", "--k0", "two"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--k0"));
  r = run_process({WTSIM_BIN, "analyze", "--bogus"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--bogus"));
}

TEST(AnalyzeCli, DeviationCsvGrowsForCorrectorOnly) {
  const auto path = std::filesystem::temp_directory_path() / "wtsim-fig4-test.csv";
  std::filesystem::remove(path);
  const auto r = run_process({WTSIM_BIN, "analyze", "--deviation-csv", path.string(),
                              "--deviation-multiples", "1", "2.5", "5", "10", "20"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream in(wtsim::test::slurp(path));
  std::string line;
  std::getline(in, line);
  EXPECT_THAT(line, HasSubstr("corrector_deviation_amplitude"));
  double prev = -1.0;
  int rows = 0;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) v.push_back(std::stod(cell));
    ASSERT_EQ(v.size(), 8u);
    EXPECT_GE(v[3], prev);
    prev = v[3];
    EXPECT_LT(v[5], 1e-12);
    ++rows;
  }
  EXPECT_EQ(rows, 5);
  std::filesystem::remove(path);
}

}  // namespace
