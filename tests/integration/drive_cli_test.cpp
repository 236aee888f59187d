// wtsim drive from-eds (and probe's argument checks) as a user runs them: the built binary, its
// exit status, its stdout and stderr, and the file it writes read back by config::load_drive_file.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include "../support/process.hpp"
#include "common.hpp"
#include "wtsim/config/drive_file.hpp"

namespace {

using ::testing::AnyOf;
using ::testing::HasSubstr;
using wtsim::test::run_process;
const std::string kEds = std::string(WTSIM_SOURCE_DIR) + "/config/can/wtsim-drive.eds";
using wtsim::test::kAcme;

std::filesystem::path temp(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("wtsim-drive-cli-" + std::to_string(::getpid()) + "-" + name);
}

TEST(DriveCli, FromEdsWritesAFileThatLoads) {
  const auto out = temp("drive.yaml");
  std::filesystem::remove(out);
  const auto r =
      run_process({WTSIM_BIN, "drive", "from-eds", kAcme, "--node", "35", "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;  // the draft went to the file
  EXPECT_THAT(r.err, HasSubstr(out.string()));
  EXPECT_THAT(r.err, HasSubstr("pdo_mapping: remap"));
  EXPECT_THAT(r.err, HasSubstr("spin-up: CSV"));
  const wtsim::config::DriveFile f = wtsim::config::load_drive_file(out.string());
  EXPECT_EQ(f.plan.node_id, 35);
  EXPECT_DOUBLE_EQ(f.plan.units.rated_torque_nm, 120.0);
  EXPECT_DOUBLE_EQ(f.plan.units.velocity_unit_rpm, 0.01);
  EXPECT_TRUE(f.plan.pdo_mapping.configure);
  // No temporary file left beside it.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(out.parent_path())) {
    if (e.path().filename().string().rfind(out.filename().string(), 0) == 0) ++files;
  }
  EXPECT_EQ(files, 1);
  std::filesystem::remove(out);
}

// The draft names its EDS (relative to itself) and runs offline on the drive's twin without an
// edit: the AX35 (an EDS wtsim did not write, node 35) and wtsim's own drive (node 1).
TEST(DriveCli, TheDraftRunsOfflineOnItsDrivesTwinAsWritten) {
  const auto dir = temp("twin");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "drives");
  for (const auto& [eds, node] : {std::pair{kAcme, "35"}, std::pair{kEds, "1"}}) {
    const auto out = dir / "drives" / (std::string("node") + node + ".yaml");
    auto r =
        run_process({WTSIM_BIN, "drive", "from-eds", eds, "--node", node, "--out", out.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const wtsim::config::DriveFile f = wtsim::config::load_drive_file(out.string());
    ASSERT_NE(f.eds, nullptr);
    EXPECT_EQ(std::filesystem::path(f.eds_path), std::filesystem::path(eds).lexically_normal());
    EXPECT_THAT(wtsim::test::slurp(out), HasSubstr("eds: \"../../"));  // relative to the file
    r = run_process({WTSIM_BIN, "simulate",
                     std::string(WTSIM_SOURCE_DIR) + "/config/scenarios/table1.yaml", "--set",
                     "can.drive_file=" + out.string(), "--set", "duration_s=10", "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.err, ::testing::Not(HasSubstr("taken without effect"))) << node;
    EXPECT_THAT(r.out, HasSubstr("\"outcome\": \"completed\"")) << node;
  }
  std::filesystem::remove_all(dir);
}

TEST(DriveCli, FromEdsWithoutOutPrintsTheDraft) {
  const auto r = run_process({WTSIM_BIN, "drive", "from-eds", kEds, "--node", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("node_id: 1\n"));
  EXPECT_THAT(r.out, HasSubstr("pdo_mapping: default"));
  EXPECT_THAT(r.err, HasSubstr("spin-up: CSV (mode 9)"));  // 0x6502 = 0x304
}

TEST(DriveCli, BadFlagsAndFilesExitNonZeroNamingThem) {
  auto r = run_process({WTSIM_BIN, "drive", "from-eds", "/nonexistent.eds", "--node", "1"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("/nonexistent.eds"));

  r = run_process({WTSIM_BIN, "drive", "from-eds", kEds, "--node", "0"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--node"));
  r = run_process({WTSIM_BIN, "drive", "from-eds", kEds});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--node"));
  r = run_process({WTSIM_BIN, "drive", "from-eds", kEds, "--node", "1", "--master-node", "1"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("master"));

  // A malformed EDS: the file (and line) named, nothing written.
  const auto bad = temp("bad.eds");
  {
    std::ofstream f(bad);
    f << "[MandatoryObjects]\nSupportedObjects=1\n1=0x1000\n\n[1000]\nParameterName=x\n"
         "DataType=0xZZ\nAccessType=ro\n";
  }
  const auto out = temp("never.yaml");
  r = run_process(
      {WTSIM_BIN, "drive", "from-eds", bad.string(), "--node", "1", "--out", out.string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr(bad.string()));
  EXPECT_FALSE(std::filesystem::exists(out));
  std::filesystem::remove(bad);

  // An --out in a directory that does not exist: named.
  r = run_process(
      {WTSIM_BIN, "drive", "from-eds", kEds, "--node", "1", "--out", "/nonexistent/dir/d.yaml"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("/nonexistent/dir/d.yaml"));

  // probe: an interface that does not exist (or, without SocketCAN, the build says so).
  r = run_process({WTSIM_BIN, "drive", "probe", "--interface", "nosuchcan0", "--node", "1"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, AnyOf(HasSubstr("nosuchcan0"), HasSubstr("without SocketCAN")));
  r = run_process({WTSIM_BIN, "drive", "probe", "--interface", "vcan0", "--node", "200"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, AnyOf(HasSubstr("--node"), HasSubstr("without SocketCAN")));
}

}  // namespace
