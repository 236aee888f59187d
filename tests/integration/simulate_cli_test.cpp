#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "../support/process.hpp"

namespace {

using ::testing::HasSubstr;
using wtsim::test::run_process;
const std::string kTable1 = std::string(WTSIM_SOURCE_DIR) + "/config/scenarios/table1.yaml";

TEST(SimulateCli, JsonKeys) {
  const auto r = run_process({WTSIM_BIN, "simulate", kTable1, "--set", "duration_s=30", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* k : {"stable", "acc_dev_rms_rel", "acc_dev_rms_rel_raw", "speed_dev_rms_radps",
                        "speed_dev_rms_radps_raw", "hf_speed_fluct_rms_radps"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_TRUE(j["stable"].get<bool>());
}

TEST(SimulateCli, OutWritesTelemetry) {
  const auto out = std::filesystem::temp_directory_path() / "wtsim-sim-cli-test";
  std::filesystem::remove_all(out);
  const auto r = run_process(
      {WTSIM_BIN, "simulate", kTable1, "--set", "duration_s=10", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = wtsim::test::slurp(out / "telemetry.csv");
  EXPECT_EQ(csv.rfind("time_s,", 0), 0u);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 252);  // header + 251 cycles
  std::filesystem::remove_all(out);
}

TEST(SimulateCli, BadInputExitsNonZeroAndWritesNothing) {
  const auto out = std::filesystem::temp_directory_path() / "wtsim-sim-cli-bad";
  std::filesystem::remove_all(out);
  auto r = run_process(
      {WTSIM_BIN, "simulate", kTable1, "--set", "bench.delay.lambda=1.2", "--out", out.string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--set bench.delay.lambda=1.2: key 'bench.delay.lambda'"));
  EXPECT_FALSE(std::filesystem::exists(out));
  r = run_process({WTSIM_BIN, "simulate", "/nonexistent.yaml"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("/nonexistent.yaml: cannot be read"));
}

}  // namespace
