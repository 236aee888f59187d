// A run's logs as the identification's samples: a candump log decoded by the default PDO layout
// (SYNC-delimited cycles, the drive's speed, the net command, the cycles not in Operation enabled
// excluded), its refusals (a remapped node, one node id for two drives, a PDO of the wrong
// length, no SYNC, no PDO of a node), the drives from a scenario's bus or drive files, and the
// files that cannot be read.
#include "wtsim/config/run_log.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

#include "wtsim/canopen/candump.hpp"
#include "wtsim/canopen/sdo.hpp"

namespace wtsim::config {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

const std::string kDrives = std::string(WTSIM_SOURCE_DIR) + "/config/drives/";

canopen::NodePlan plan(std::uint8_t id) {
  canopen::NodePlan p;
  p.node_id = id;
  p.units.rated_torque_nm = 10.0;     // 1 per-thousand: 0.01 N m
  p.units.velocity_unit_rpm = 0.001;  // 1000 units: 1 min^-1
  return p;
}

CandumpNodes drive_and_generator() {
  CandumpNodes n;
  n.drive = plan(1);
  n.generator = plan(2);
  n.generator_mode = bench::GeneratorMode::kCommanded;
  return n;
}

// Builds a log the way the real-time programs write it.
class Log {
 public:
  Log& frame(double t, std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
    can::Frame f;
    f.id = id;
    for (const std::uint8_t b : bytes) f.data[f.len++] = b;
    char buf[128];
    const auto ns = static_cast<std::int64_t>(std::llround((1'700'000'000.0 + t) * 1e9));
    text_ += std::string(buf, static_cast<std::size_t>(
                                  canopen::format_candump_line(buf, sizeof buf, ns, "vcan0", f))) +
             "\n";
    return *this;
  }
  Log& sync(double t) { return frame(t, 0x080, {}); }
  // TPDO1: statusword 0x0027, velocity (units), torque (per-thousand).
  Log& tpdo(double t, std::uint8_t node, std::int32_t velocity, std::int16_t torque) {
    std::uint8_t v[4], q[2];
    canopen::store_le_value(velocity, v);
    canopen::store_le_value(torque, q);
    return frame(t, 0x180 + node, {0x27, 0x00, v[0], v[1], v[2], v[3], q[0], q[1]});
  }
  // RPDO1: controlword, target torque (per-thousand).
  Log& rpdo(double t, std::uint8_t node, std::int16_t target, std::uint16_t controlword = 0x000F) {
    std::uint8_t c[2], q[2];
    canopen::store_le_value(controlword, c);
    canopen::store_le_value(target, q);
    return frame(t, 0x200 + node, {c[0], c[1], q[0], q[1]});
  }
  Log& line(const std::string& l) {
    text_ += l + "\n";
    return *this;
  }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

std::vector<ident::CycleSample> read(const Log& log, const CandumpNodes& nodes,
                                     bool use_applied = true) {
  std::istringstream in(log.text());
  return read_candump_log(in, "bus.log", nodes, use_applied);
}

std::string error_of(const Log& log, const CandumpNodes& nodes) {
  try {
    read(log, nodes);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(RunLog, DecodesTheCyclesOfACandumpLog) {
  Log log;
  log.tpdo(0.01, 1, 999, 0)  // before the first SYNC: counted, not a cycle
      .sync(0.0 + 1.0)
      .tpdo(1.001, 1, 1000, 150)
      .tpdo(1.001, 2, 0, 50)
      .rpdo(1.010, 1, 200)
      .rpdo(1.010, 2, 40)
      .tpdo(1.020, 1, 5000, 0)  // a second TPDO of the cycle: the first counts
      .frame(1.02, 0x701, {0x05})
      .sync(1.04)  // no TPDO: held; a controlword other than 0x000F: excluded
      .rpdo(1.050, 1, 100, 0x0007)
      .rpdo(1.050, 2, 0)
      .sync(1.08)  // no RPDO of the drive: excluded
      .tpdo(1.081, 1, 2000, 0)
      .tpdo(1.081, 2, 0, 0)
      .rpdo(1.09, 2, 0);
  const auto s = read(log, drive_and_generator());
  ASSERT_EQ(s.size(), 3u);
  const double rpm = 2.0 * std::numbers::pi / 60.0;  // 1 min^-1
  EXPECT_NEAR(s[0].time_s, 0.0, 1e-9);
  EXPECT_NEAR(s[1].time_s, 0.04, 1e-6);
  EXPECT_NEAR(s[2].time_s, 0.08, 1e-6);
  EXPECT_NEAR(s[0].speed_radps, 1.0 * rpm, 1e-12);
  EXPECT_FALSE(s[0].feedback_held);
  EXPECT_NEAR(s[0].command_nm, 2.0 - 0.4, 1e-12);  // drive - generator target
  EXPECT_NEAR(s[0].applied_nm, 1.5 - 0.5, 1e-12);  // drive - generator torque actual
  EXPECT_FALSE(s[0].faulted);
  EXPECT_TRUE(s[1].feedback_held);
  EXPECT_DOUBLE_EQ(s[1].speed_radps, s[0].speed_radps);
  EXPECT_TRUE(s[1].faulted);
  EXPECT_TRUE(std::isnan(s[1].applied_nm));
  EXPECT_NEAR(s[2].speed_radps, 2.0 * rpm, 1e-12);
  EXPECT_TRUE(s[2].faulted);
  // Without the applied torque; a measured generator: its torque actual subtracted.
  EXPECT_TRUE(std::isnan(read(log, drive_and_generator(), false)[0].applied_nm));
  CandumpNodes measured = drive_and_generator();
  measured.generator_mode = bench::GeneratorMode::kMeasured;
  EXPECT_NEAR(read(log, measured)[0].command_nm, 2.0 - 0.5, 1e-12);
  // No generator: the drive alone; the generator's frames are other ids.
  CandumpNodes alone = drive_and_generator();
  alone.generator_mode = bench::GeneratorMode::kNone;
  EXPECT_NEAR(read(log, alone)[0].command_nm, 2.0, 1e-12);
}

TEST(RunLog, RefusesWhatItCannotDecode) {
  Log ok;
  ok.sync(0).tpdo(0.001, 1, 0, 0).tpdo(0.001, 2, 0, 0).rpdo(0.01, 1, 0).rpdo(0.01, 2, 0);
  CandumpNodes same = drive_and_generator();
  same.generator->node_id = 1;
  EXPECT_EQ(error_of(ok, same), "the drive and the generator are both node 1");
  CandumpNodes remapped = drive_and_generator();
  remapped.generator->pdo_mapping.configure = true;
  remapped.generator->pdo_mapping.rpdo1 = {canopen::pdo_map_entry(0x6071, 0, 16)};
  remapped.generator_label = "gen.yaml";
  EXPECT_THAT(error_of(ok, remapped),
              HasSubstr("gen.yaml (node 2): its pdo_mapping is configured otherwise"));
  EXPECT_THAT(error_of(Log(ok).frame(0.02, 0x181, {0, 0}), drive_and_generator()),
              HasSubstr("bus.log:6: TPDO1 0x181 of the drive (node 1) has 2 bytes, the default "
                        "layout 8"));
  EXPECT_EQ(error_of(Log(ok).line("181#00"), drive_and_generator()),
            "bus.log:6: expected a candump -L line \"(seconds.fraction) interface ID#DATA\"");
  EXPECT_THAT(error_of(Log(ok).sync(-1.0), drive_and_generator()), HasSubstr("bus.log:6: SYNC at"));
  Log no_sync;
  no_sync.tpdo(0.001, 1, 0, 0);
  EXPECT_THAT(error_of(no_sync, drive_and_generator()), HasSubstr("bus.log: no SYNC (0x080)"));
  Log no_rpdo;
  no_rpdo.sync(0).tpdo(0.001, 1, 0, 0).tpdo(0.001, 2, 0, 0);
  EXPECT_THAT(error_of(no_rpdo, drive_and_generator()),
              HasSubstr("bus.log: no RPDO1 0x201 of the drive (node 1) in the log"));
  Log no_generator;
  no_generator.sync(0).tpdo(0.001, 1, 0, 0).rpdo(0.01, 1, 0);
  EXPECT_THAT(error_of(no_generator, drive_and_generator()),
              HasSubstr("bus.log: no PDO of the generator (node 2, 0x182/0x202)"));
}

TEST(RunLog, TheDrivesOfAScenarioOrOfDriveFiles) {
  bench::BusConfig can;
  can.drive = {"motor", plan(3), nullptr};
  can.generator = bench::BusNode{"load", plan(4), nullptr};
  can.generator_mode = bench::GeneratorMode::kMeasured;
  const CandumpNodes s = candump_nodes_of_scenario(can, "run.yaml");
  EXPECT_EQ(s.drive.node_id, 3);
  ASSERT_TRUE(s.generator);
  EXPECT_EQ(s.generator->node_id, 4);
  EXPECT_EQ(s.generator_mode, bench::GeneratorMode::kMeasured);
  EXPECT_EQ(s.drive_label, "run.yaml: can.drive_file (motor)");
  EXPECT_EQ(s.generator_label, "run.yaml: can.generator_file (load)");

  const CandumpNodes f = candump_nodes_of_drive_files(kDrives + "wtsim-emulated.yaml",
                                                      kDrives + "wtsim-emulated-generator.yaml");
  EXPECT_EQ(f.drive.node_id, 1);
  ASSERT_TRUE(f.generator);
  EXPECT_EQ(f.generator->node_id, 2);
  EXPECT_EQ(f.generator_mode, bench::GeneratorMode::kCommanded);
  EXPECT_EQ(f.drive_label, kDrives + "wtsim-emulated.yaml");
  const CandumpNodes d = candump_nodes_of_drive_files(kDrives + "wtsim-emulated.yaml", "");
  EXPECT_FALSE(d.generator);
  EXPECT_EQ(d.generator_mode, bench::GeneratorMode::kNone);
}

TEST(RunLog, FilesToldApartByContentAndThoseThatCannotBeRead) {
  const fs::path dir = fs::temp_directory_path() / ("wtsim-run-log-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  Log log;
  log.sync(0).tpdo(0.001, 1, 1000, 0).rpdo(0.01, 1, 100);
  std::ofstream(dir / "bus.log") << "\n  \n" << log.text();
  std::ofstream(dir / "run.csv") << "time_s,speed_radps,flags,command_nm\n0,1,0,1\n";
  EXPECT_TRUE(is_candump_log((dir / "bus.log").string()));
  EXPECT_FALSE(is_candump_log((dir / "run.csv").string()));
  EXPECT_FALSE(is_candump_log((dir / "missing").string()));
  CandumpNodes alone;
  alone.drive = plan(1);
  alone.generator_mode = bench::GeneratorMode::kNone;
  EXPECT_EQ(read_candump_log((dir / "bus.log").string(), alone).size(), 1u);
  EXPECT_EQ(read_telemetry_csv((dir / "run.csv").string()).size(), 1u);
  auto error = [](auto&& f) {
    try {
      f();
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error([&] { read_telemetry_csv(dir.string()); }),
            dir.string() + ": is a directory, expected a telemetry CSV file");
  EXPECT_EQ(error([&] { read_candump_log(dir.string(), alone); }),
            dir.string() + ": is a directory, expected a candump log");
  EXPECT_EQ(error([&] { read_telemetry_csv((dir / "missing").string()); }),
            (dir / "missing").string() + ": cannot be read (no such file)");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wtsim::config
