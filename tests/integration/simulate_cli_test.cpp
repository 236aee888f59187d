#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../support/process.hpp"
#include "common.hpp"

namespace {

using ::testing::HasSubstr;
using wtsim::test::kTable1;
using wtsim::test::run_process;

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

// The real-drive template runs offline as it is: it names its drive's EDS (the example AX35),
// so its writes and mapping meet that drive's twin, and none is taken without effect.
TEST(SimulateCli, TheRealDriveTemplateRunsOnItsDrivesTwin) {
  const auto r = run_process({WTSIM_BIN, "simulate", kTable1, "--set",
                              "can.drive_file=../drives/template-real-drive.yaml", "--set",
                              "duration_s=20", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The one note: the EDS's UNSIGNED64 object, which the twin cannot hold; no write is lost.
  EXPECT_THAT(r.err, HasSubstr("node 35: the twin leaves out 0x2001:00"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("taken without effect")));
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["outcome"], "completed");
  EXPECT_TRUE(j["stable"].get<bool>());
}

// The template without its EDS: the emulated drive is wtsim's own, which lacks 0x60C2 and 0x6007;
// it takes those writes and says so, once per object, and the run goes on.
TEST(SimulateCli, WithoutAnEdsTheWritesTheEmulatedDriveLacksAreWarnedOnce) {
  const auto dir = std::filesystem::temp_directory_path() / "wtsim-sim-cli-no-eds";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::string text =
      wtsim::test::slurp(std::string(WTSIM_SOURCE_DIR) + "/config/drives/template-real-drive.yaml");
  const auto at = text.find("\neds: ");
  ASSERT_NE(at, std::string::npos);
  text.erase(at + 1, text.find('\n', at + 1) - at);  // the eds: line
  const auto file = dir / "drive.yaml";
  std::ofstream(file) << text;
  const auto r = run_process({WTSIM_BIN, "simulate", kTable1, "--set",
                              "can.drive_file=" + file.string(), "--set", "duration_s=10"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* o : {"60C2:01", "60C2:02", "6007:00"}) {
    const std::string w = std::string("node 35: the emulated drive has no object ") + o;
    EXPECT_THAT(r.err, HasSubstr(w));
    EXPECT_EQ(r.err.find(w), r.err.rfind(w)) << "said more than once: " << o;
  }
  std::filesystem::remove_all(dir);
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

TEST(SimulateCli, UnreadableFileIsAClearError) {
  // Root reads any file whatever its mode, so as root the program runs as user nobody.
  const auto dir = std::filesystem::temp_directory_path() / "wtsim-sim-cli-unreadable";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::filesystem::permissions(dir, std::filesystem::perms::all);
  const auto file = dir / "secret.yaml";
  std::filesystem::copy_file(kTable1, file);
  std::filesystem::permissions(file, std::filesystem::perms::none);
  const auto out = dir / "out";
  std::vector<std::string> argv = {WTSIM_BIN, "simulate", file.string(), "--out", out.string()};
  if (::geteuid() == 0) {
    ASSERT_TRUE(std::filesystem::exists("/usr/bin/setpriv")) << "util-linux's setpriv";
    argv.insert(argv.begin(),
                {"/usr/bin/setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"});
  }
  const auto r = run_process(argv);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr(file.string() + ": cannot be read (permission denied)"));
  EXPECT_FALSE(std::filesystem::exists(out));
  std::filesystem::remove_all(dir);
}

TEST(SimulateCli, ReportsWhatTheProtectionDid) {
  auto r = run_process({WTSIM_BIN, "simulate", kTable1, "--set", "duration_s=20", "--set",
                        "compensation.strategy=conventional", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["outcome"], "tripped");
  EXPECT_EQ(j["fault"], "torque_saturated");
  EXPECT_FALSE(j["stable"].get<bool>());
  r = run_process({WTSIM_BIN, "simulate", kTable1, "--set", "duration_s=20", "--set",
                   "compensation.strategy=conventional"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("TRIPPED (torque_saturated) at "));
}

}  // namespace
