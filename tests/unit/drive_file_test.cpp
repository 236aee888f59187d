// Drive files: the shipped ones load into node plans the master accepts; every bad value is
// refused with file:line:column, the key, the value found and what was expected.
#include "wtsim/config/drive_file.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "wtsim/canopen/master.hpp"
#include "wtsim/config/yaml_reader.hpp"

namespace wtsim::config {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

const std::string kDrives = std::string(WTSIM_SOURCE_DIR) + "/config/drives/";

class TempDir {
 public:
  TempDir() : path_(fs::temp_directory_path() / ("wtsim-drv-" + std::to_string(::getpid()))) {
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name) << text;
    return (path_ / name).string();
  }

 private:
  fs::path path_;
};

constexpr const char* kBase = R"(node_id: 3
rated_torque_nm: 20.0
heartbeat_ms: 100
sdo_writes:
  - {index: 0x6072, subindex: 0, size: 2, value: 1000}
pdo_mapping: default
)";

std::string error_of(const std::string& path, const std::vector<std::string>& sets = {}) {
  try {
    load_drive_file(path, sets);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

// kBase with `from` replaced by `to`, written as `name`; its error.
std::string error_with(const TempDir& dir, const std::string& name, const std::string& from,
                       const std::string& to) {
  std::string text = kBase;
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at == std::string::npos) return "(bad test)";
  return error_of(dir.write(name, text.replace(at, from.size(), to)));
}

TEST(DriveFile, TheEmulatedDrivesLoad) {
  const DriveFile d = load_drive_file(kDrives + "wtsim-emulated.yaml");
  const canopen::NodePlan& p = d.plan;
  EXPECT_EQ(d.name, "wtsim emulated drive");
  EXPECT_EQ(p.node_id, 1);
  EXPECT_EQ(p.device_profile, 402);
  EXPECT_EQ(p.units.rated_torque_nm, 100.0);
  EXPECT_EQ(p.units.max_torque_permille, 4000);
  EXPECT_EQ(p.units.velocity_unit_rpm, 0.001);
  EXPECT_EQ(p.heartbeat_producer_ms, 100);
  EXPECT_EQ(p.heartbeat_consumer_ms, 300);
  EXPECT_TRUE(p.verify_rated_torque);
  EXPECT_FALSE(p.identity.has_value());
  EXPECT_FALSE(p.pdo_mapping.configure);
  EXPECT_TRUE(p.sdo_writes.empty());
  EXPECT_EQ(p.timeouts.boot_up_ns, 5'000'000'000);
  EXPECT_EQ(p.timeouts.sdo_ns, 500'000'000);
  EXPECT_EQ(p.timeouts.state_step_ns, 1'000'000'000);

  const DriveFile g = load_drive_file(kDrives + "wtsim-emulated-generator.yaml");
  EXPECT_EQ(g.plan.node_id, 2);
  // The pair is a configuration the master takes.
  canopen::MasterConfig c;
  c.nodes = {p, g.plan};
  EXPECT_NO_THROW(canopen::Master m(c));
}

TEST(DriveFile, TheTemplateLoadsWithEveryKey) {
  const DriveFile d = load_drive_file(kDrives + "template-real-drive.yaml");
  const canopen::NodePlan& p = d.plan;
  // The template's values are its example drive's (config/can/acme-ax35.eds, the AX35).
  EXPECT_EQ(p.node_id, 35);
  EXPECT_EQ(p.units.rated_torque_nm, 120.0);
  EXPECT_EQ(p.units.max_torque_permille, 2500);
  EXPECT_EQ(p.units.velocity_unit_rpm, 0.01);
  EXPECT_EQ(p.heartbeat_producer_ms, 50);
  EXPECT_EQ(p.heartbeat_consumer_ms, 150);
  ASSERT_TRUE(p.identity.has_value());
  EXPECT_EQ(p.identity->vendor_id, 0x4A3u);
  EXPECT_EQ(p.identity->product_code, 0x00350120u);
  ASSERT_NE(d.eds, nullptr);  // its EDS, read
  EXPECT_EQ(d.eds->info.vendor_number, p.identity->vendor_id);
  EXPECT_EQ(d.eds->info.product_number, p.identity->product_code);
  ASSERT_EQ(p.sdo_writes.size(), 10u);
  EXPECT_EQ(p.sdo_writes[0].index, 0x6072);
  EXPECT_EQ(p.sdo_writes[0].size, 2);
  EXPECT_EQ(p.sdo_writes[0].value, 2500u);
  EXPECT_EQ(p.sdo_writes[2].index, 0x60C2);
  EXPECT_EQ(p.sdo_writes[2].subindex, 2);
  EXPECT_EQ(p.sdo_writes[2].value, 0xFDu);  // -3 in one byte
  EXPECT_EQ(p.sdo_writes[3].value, 0x0010012Cu);
  // RPDO2 and TPDO2..4 of node 35 made not valid (bit 31 of the predefined COB-IDs).
  EXPECT_EQ(p.sdo_writes[6].value, 0x80000000u | (0x300u + 35));
  EXPECT_EQ(p.sdo_writes[7].value, 0x80000000u | (0x280u + 35));
  EXPECT_EQ(p.sdo_writes[9].value, 0x80000000u | (0x480u + 35));
  EXPECT_TRUE(p.pdo_mapping.configure);
  EXPECT_EQ(p.pdo_mapping.rpdo1, (std::vector<std::uint32_t>{0x60400010, 0x60710010}));
  EXPECT_EQ(p.pdo_mapping.tpdo1, (std::vector<std::uint32_t>{0x60410010, 0x606C0020, 0x60770010}));
  EXPECT_EQ(p.timeouts.boot_up_ns, 10'000'000'000);
  EXPECT_EQ(p.timeouts.sdo_ns, 1'000'000'000);
  EXPECT_EQ(p.timeouts.state_step_ns, 2'000'000'000);
  canopen::MasterConfig c;
  c.nodes = {p};
  EXPECT_NO_THROW(canopen::Master m(c));
}

TEST(DriveFile, DefaultsAndOverrides) {
  TempDir dir;
  const std::string f = dir.write("min.yaml", "node_id: 5\nrated_torque_nm: 2.5\n");
  const DriveFile d = load_drive_file(f);
  EXPECT_EQ(d.source, f);
  EXPECT_EQ(d.plan.node_id, 5);
  EXPECT_EQ(d.plan.units.max_torque_permille, 1000);
  EXPECT_EQ(d.plan.units.velocity_unit_rpm, 0.001);
  EXPECT_EQ(d.plan.heartbeat_producer_ms, 100);
  EXPECT_EQ(d.plan.heartbeat_consumer_ms, 300);  // 3 heartbeat_ms
  EXPECT_FALSE(d.plan.verify_rated_torque);
  EXPECT_FALSE(d.plan.pdo_mapping.configure);
  const DriveFile o = load_drive_file(f, {"heartbeat_ms=0", "consumer_heartbeat_ms=0"});
  EXPECT_EQ(o.plan.heartbeat_producer_ms, 0);
  EXPECT_EQ(o.plan.heartbeat_consumer_ms, 0);
  EXPECT_THAT(error_of(f, {"node_id=200"}),
              HasSubstr("--set node_id=200: key 'node_id': found '200', expected an integer in "
                        "[1, 127]"));
}

TEST(DriveFile, EachBadValueNamesFileLineColumnAndKey) {
  TempDir dir;
  EXPECT_EQ(error_of(dir.write("ok.yaml", kBase)), "(no error)");
  EXPECT_THAT(error_with(dir, "a.yaml", "node_id: 3", "node_id: 0"),
              HasSubstr("a.yaml:1:10: key 'node_id': found '0', expected an integer in [1, 127]"));
  EXPECT_THAT(error_with(dir, "a.yaml", "node_id: 3", "node_id: three"),
              HasSubstr("a.yaml:1:10: key 'node_id': found 'three'"));
  EXPECT_THAT(error_with(dir, "a.yaml", "node_id: 3", "node_id: 010"),
              HasSubstr("key 'node_id': found '010', expected an integer in [1, 127] (a leading "
                        "0 would be octal"));
  EXPECT_THAT(error_with(dir, "a.yaml", "node_id: 3\n", ""),
              HasSubstr("key 'node_id': found nothing, expected an integer in [1, 127] (the key "
                        "is required)"));
  EXPECT_THAT(error_with(dir, "b.yaml", "rated_torque_nm: 20.0", "rated_torque_nm: -1"),
              HasSubstr("b.yaml:2:18: key 'rated_torque_nm': found '-1', expected a number in (0, "
                        "4e+06)"));
  EXPECT_THAT(error_with(dir, "b.yaml", "rated_torque_nm: 20.0", "rated_torque_nm: .nan"),
              HasSubstr("found '.nan'"));
  EXPECT_THAT(error_with(dir, "b.yaml", "heartbeat_ms: 100",
                         "heartbeat_ms: 100\nmax_torque_permille: 40000"),
              HasSubstr("key 'max_torque_permille': found '40000', expected an integer in [1, "
                        "32767]"));
  EXPECT_THAT(
      error_with(dir, "b.yaml", "heartbeat_ms: 100", "heartbeat_ms: 100\nvelocity_unit_rpm: 0"),
      HasSubstr("key 'velocity_unit_rpm': found '0', expected a number > 0"));
  EXPECT_THAT(error_with(dir, "c.yaml", "heartbeat_ms: 100",
                         "heartbeat_ms: 100\nconsumer_heartbeat_ms: 100"),
              HasSubstr("c.yaml:4:24: key 'consumer_heartbeat_ms': found '100', expected 0 (not "
                        "watched), or above heartbeat_ms (100)"));
  EXPECT_THAT(error_with(dir, "c.yaml", "heartbeat_ms: 100", "heartbeat_ms: 70000"),
              HasSubstr("key 'heartbeat_ms': found '70000', expected an integer in [0, 65535]"));
  EXPECT_THAT(error_with(dir, "c.yaml", "heartbeat_ms: 100",
                         "heartbeat_ms: 100\nverify_rated_torque: maybe"),
              HasSubstr("key 'verify_rated_torque': found 'maybe', expected true or false"));
  EXPECT_THAT(error_with(dir, "d.yaml", "heartbeat_ms: 100",
                         "heartbeat_ms: 100\nidentity: {vendor_id: 0x1FFFFFFFF, product_code: 1}"),
              HasSubstr("d.yaml:4:23: key 'identity.vendor_id': found '0x1FFFFFFFF', expected an "
                        "integer in [0x0, 0xFFFFFFFF]"));
  EXPECT_THAT(
      error_with(dir, "d.yaml", "heartbeat_ms: 100", "heartbeat_ms: 100\nidentity: {vendor_id: 1}"),
      HasSubstr("key 'identity.product_code': found nothing"));
  EXPECT_THAT(error_with(dir, "d.yaml", "heartbeat_ms: 100",
                         "heartbeat_ms: 100\nidentity: {vendor_id: 1, product_code: 2, rev: 3}"),
              HasSubstr("unknown key 'identity.rev'"));
  // SDO writes.
  EXPECT_THAT(error_with(dir, "e.yaml", "value: 1000", "value: 70000"),
              HasSubstr("e.yaml:5:50: key 'sdo_writes[0].value': found '70000', expected an "
                        "integer in [-32768, 65535]"));
  EXPECT_THAT(error_with(dir, "e.yaml", "size: 2", "size: 5"),
              HasSubstr("e.yaml:5:40: key 'sdo_writes[0].size': found '5', expected an integer "
                        "in [1, 4]"));
  EXPECT_THAT(error_with(dir, "e.yaml", "index: 0x6072", "index: 0x6060"),
              HasSubstr("key 'sdo_writes[0].index': found '0x6060', expected another object (the "
                        "master writes 0x6060 = 10, CST, itself)"));
  EXPECT_THAT(error_with(dir, "e.yaml", "index: 0x6072", "index: 0x0FFF"),
              HasSubstr("key 'sdo_writes[0].index': found '0x0FFF', expected an integer in "
                        "[0x1000, 0xFFFF]"));
  EXPECT_THAT(error_with(dir, "e.yaml", "subindex: 0", "sub: 0"),
              HasSubstr("e.yaml:5:21: unknown key 'sdo_writes[0].sub'"));
  EXPECT_THAT(error_with(dir, "e.yaml", "  - {index: 0x6072, subindex: 0, size: 2, value: 1000}",
                         "  - 0x6072"),
              HasSubstr("e.yaml:5:5: key 'sdo_writes[0]': found '0x6072', expected a mapping"));
  EXPECT_THAT(error_with(dir, "e.yaml",
                         "sdo_writes:\n  - {index: 0x6072, subindex: 0, size: 2, "
                         "value: 1000}",
                         "sdo_writes: 7"),
              HasSubstr("key 'sdo_writes': found '7', expected a list"));
  // PDO mapping.
  EXPECT_THAT(error_with(dir, "f.yaml", "pdo_mapping: default", "pdo_mapping: custom"),
              HasSubstr("f.yaml:6:14: key 'pdo_mapping': found 'custom', expected default, or a "
                        "mapping {rpdo1: [...], tpdo1: [...]}"));
  const std::string rpdo_only_cw =
      "pdo_mapping:\n  rpdo1: [{index: 0x6040, bits: 16}]\n"
      "  tpdo1: [{index: 0x6041, bits: 16}, {index: 0x606C, bits: 32}]\n";
  EXPECT_THAT(error_with(dir, "f.yaml", "pdo_mapping: default\n", rpdo_only_cw),
              HasSubstr("f.yaml:7:10: key 'pdo_mapping.rpdo1': found a list, expected a mapping "
                        "with exactly 0x6040:00/16 (controlword) and 0x6071:00/16 (target "
                        "torque)"));
  const std::string tpdo_bits =
      "pdo_mapping:\n  rpdo1: [{index: 0x6040, bits: 16}, {index: 0x6071, bits: 16}]\n"
      "  tpdo1: [{index: 0x6041, bits: 12}, {index: 0x606C, bits: 32}]\n";
  EXPECT_THAT(error_with(dir, "f.yaml", "pdo_mapping: default\n", tpdo_bits),
              HasSubstr("key 'pdo_mapping.tpdo1[0].bits': found '12', expected 8, 16, 24, 32"));
  const std::string tpdo_missing =
      "pdo_mapping:\n  rpdo1: [{index: 0x6040, bits: 16}, {index: 0x6071, bits: 16}]\n";
  EXPECT_THAT(error_with(dir, "f.yaml", "pdo_mapping: default\n", tpdo_missing),
              HasSubstr("key 'pdo_mapping.tpdo1': found nothing"));
  // Timeouts and unknown keys.
  EXPECT_THAT(
      error_with(dir, "g.yaml", "heartbeat_ms: 100", "heartbeat_ms: 100\ntimeouts: {sdo_ms: 0}"),
      HasSubstr("g.yaml:4:20: key 'timeouts.sdo_ms': found '0', expected an integer in "
                "[1, 600000]"));
  EXPECT_THAT(
      error_with(dir, "g.yaml", "heartbeat_ms: 100", "heartbeat_ms: 100\ntimeouts: {sdo: 100}"),
      HasSubstr("unknown key 'timeouts.sdo'"));
  EXPECT_THAT(error_with(dir, "h.yaml", "heartbeat_ms: 100", "heartbeat_ms: 100\nnodeid: 4"),
              HasSubstr("h.yaml:4:1: unknown key 'nodeid'"));
  EXPECT_THAT(error_of(dir.write("empty.yaml", "")), HasSubstr("empty.yaml: is empty"));
  EXPECT_THAT(error_of(kDrives + "nope.yaml"), HasSubstr("no such file"));
}

}  // namespace
}  // namespace wtsim::config
