// The twin of a user's drive: the emulated CiA 402 drive built from the drive's own EDS
// (bench::emulated_device_config with a drive file's `eds:`), held against that EDS, which wtsim
// did not write (config/can/acme-ax35.eds, written by hand from CiA 306 and CiA 402: node 35,
// 120 N·m, 0.01 min⁻¹, TPDO2..4 valid by default, RPDO1/TPDO1 not the master's layout). And the
// emulated drive without an EDS, which takes the writes its dictionary cannot hold and says so.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "common.hpp"
#include "frames.hpp"
#include "wtsim/bench/bus_config.hpp"
#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/eds.hpp"
#include "wtsim/config/drive_file.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim {
namespace {

namespace fs = std::filesystem;
using test::Bytes;
using test::bytes;
using test::frame;

using test::kAcme;
using test::kSource;

std::shared_ptr<const canopen::Eds> acme() {
  return std::make_shared<const canopen::Eds>(canopen::load_eds(kAcme));
}

// The master's plan for the drive as a user would write it: node 35, the EDS's units.
canopen::NodePlan acme_plan() {
  canopen::NodePlan p;
  p.node_id = 35;
  p.units.rated_torque_nm = 120.0;
  p.units.velocity_unit_rpm = 0.01;
  p.units.max_torque_permille = 2500;
  return p;
}

struct Twin {
  explicit Twin(const canopen::DriveDeviceConfig& c) : dev(c) {}
  std::vector<can::Frame> send(std::uint32_t id, const Bytes& b) {
    dev.on_frame(frame(id, b), now);
    std::vector<can::Frame> out;
    can::Frame f;
    while (dev.pop(f)) out.push_back(f);
    return out;
  }
  Bytes sdo(const Bytes& request) {
    const auto out = send(0x600 + dev.config().node_id, request);
    if (out.size() != 1) {
      ADD_FAILURE() << "expected one SDO answer, got " << out.size();
      return {};
    }
    EXPECT_EQ(out[0].id, 0x580u + dev.config().node_id);
    return bytes(out[0]);
  }
  canopen::DriveDevice dev;
  std::int64_t now = 0;
};

canopen::DriveDeviceConfig acme_twin_config() {
  return bench::emulated_device_config({"acme", acme_plan(), acme()}, 16, 300);
}

TEST(DriveTwin, PresentsTheEdsDictionaryWithItsDefaults) {
  const auto eds = acme();
  const canopen::DriveDeviceConfig c = acme_twin_config();
  const canopen::DriveDevice dev(c);
  const canopen::ObjectDictionary& od = dev.dictionary();
  int compared = 0;
  for (const canopen::EdsObject& o : eds->objects) {
    for (const canopen::EdsEntry& e : o.entries) {
      const std::optional<canopen::EntrySpec> spec = canopen::entry_spec(e);
      const canopen::EntryInfo* have = od.find(o.index, e.subindex);
      if (!spec) {  // UNSIGNED64 0x2001: left out, and said so
        EXPECT_EQ(have, nullptr);
        continue;
      }
      ASSERT_NE(have, nullptr) << std::hex << o.index << ":" << int{e.subindex};
      EXPECT_EQ(have->spec.type, spec->type) << std::hex << o.index;
      EXPECT_EQ(have->spec.access, spec->access) << std::hex << o.index;
      EXPECT_EQ(have->spec.pdo_mappable, spec->pdo_mappable) << std::hex << o.index;
      const auto want = eds->default_integer(o.index, e.subindex, 35);
      if (want) {
        // The value as the device holds it after power on, little-endian, in the entry's size.
        const auto b = od.bytes(o.index, e.subindex);
        std::uint64_t v = 0;
        for (std::size_t i = 0; i < b.size() && i < 8; ++i) v |= std::uint64_t{b[i]} << (8 * i);
        const std::uint64_t mask = b.size() >= 8 ? ~0ull : (1ull << (8 * b.size())) - 1;
        EXPECT_EQ(v, static_cast<std::uint64_t>(*want) & mask)
            << std::hex << o.index << ":" << int{e.subindex};
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 100);
  ASSERT_EQ(dev.omitted_objects().size(), 1u);
  EXPECT_NE(dev.omitted_objects()[0].find("0x2001:00"), std::string::npos);
  // Objects wtsim's own drive has and this EDS lacks are not there: 0x6073 (max current) and
  // wtsim's stop ramp are the EDS's business; 0x60C2 and 0x6064 are there.
  EXPECT_EQ(od.find(0x6073, 0), nullptr);
  EXPECT_NE(od.find(0x60C2, 2), nullptr);
  EXPECT_NE(od.find(0x6064, 0), nullptr);
  // Its units are the EDS's: 120 N·m rated, 0.01 min⁻¹ a count.
  EXPECT_EQ(c.rated_torque_mnm, 120000u);
  EXPECT_DOUBLE_EQ(dev.torque_unit_nm(), 0.12);
  EXPECT_NEAR(dev.velocity_unit_radps(), 0.01 * 2.0 * std::numbers::pi / 60.0, 1e-15);
  EXPECT_EQ(c.identity.vendor_id, 0x000004A3u);
  EXPECT_EQ(c.identity.product_code, 0x00350120u);
  EXPECT_EQ(c.drive.supported_modes, 0x304u);
  EXPECT_FALSE(c.accept_foreign_writes);  // it answers as the drive: an abort is an abort
}

TEST(DriveTwin, AnswersOverSdoAsItsEdsSays) {
  Twin t(acme_twin_config());
  ASSERT_TRUE(t.dev.power_on(0));
  const auto boot = t.send(0x000, {0x00, 0x00});  // an NMT frame for nobody: nothing
  (void)boot;
  // 0x1801:01, TPDO2's COB-ID: $NODEID+0x280 = 0x2A3, valid, exactly the EDS's default.
  EXPECT_EQ(t.sdo({0x40, 0x01, 0x18, 0x01, 0, 0, 0, 0}),
            (Bytes{0x43, 0x01, 0x18, 0x01, 0xA3, 0x02, 0x00, 0x00}));
  // 0x6076, 120000 mN·m = 0x0001D4C0; 0x60A9 = 0xFEB44700.
  EXPECT_EQ(t.sdo({0x40, 0x76, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x43, 0x76, 0x60, 0x00, 0xC0, 0xD4, 0x01, 0x00}));
  EXPECT_EQ(t.sdo({0x40, 0xA9, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x43, 0xA9, 0x60, 0x00, 0x00, 0x47, 0xB4, 0xFE}));
  // 0x60C2:01 (u8 rw) takes 40; 0x60C3 does not exist: 0x06020000, as on the drive.
  EXPECT_EQ(t.sdo({0x2F, 0xC2, 0x60, 0x01, 40, 0, 0, 0}),
            (Bytes{0x60, 0xC2, 0x60, 0x01, 0, 0, 0, 0}));
  EXPECT_EQ(t.sdo({0x2F, 0xC3, 0x60, 0x01, 40, 0, 0, 0}),
            (Bytes{0x80, 0xC3, 0x60, 0x01, 0x00, 0x00, 0x02, 0x06}));
  // 0x6502 is ro: 0x06010002.
  EXPECT_EQ(t.sdo({0x23, 0x02, 0x65, 0x00, 0, 0, 0, 0}),
            (Bytes{0x80, 0x02, 0x65, 0x00, 0x02, 0x00, 0x01, 0x06}));
  EXPECT_TRUE(t.dev.foreign_writes().empty());
}

TEST(DriveTwin, SendsTheDefaultPdosTheDriveShipsWith) {
  Twin t(acme_twin_config());
  ASSERT_TRUE(t.dev.power_on(0));
  t.send(0x000, {0x01, 35});  // NMT start
  t.dev.set_actual(10.0, 0.0);
  std::vector<std::uint32_t> ids;
  for (const can::Frame& f : t.send(0x080, {})) ids.push_back(f.id);
  // TPDO2..4 are synchronous (type 1) and valid by default; TPDO1 is event-driven (255) and went
  // out on entering operational.
  EXPECT_EQ(ids, (std::vector<std::uint32_t>{0x2A3, 0x3A3, 0x4A3}));
  // TPDO3: statusword, then 0x606C = round(10 rad/s in 0.01 min⁻¹) = 9549.
  const auto out = t.send(0x080, {});
  ASSERT_EQ(out.size(), 3u);
  ASSERT_EQ(out[1].len, 6);
  const std::int32_t v =
      out[1].data[2] | out[1].data[3] << 8 | out[1].data[4] << 16 | out[1].data[5] << 24;
  EXPECT_EQ(v, std::lround(10.0 * 60.0 / (2.0 * std::numbers::pi) * 100.0));
}

TEST(DriveTwin, RefusesAnEdsWithoutWhatACstDriveNeeds) {
  const std::string text = R"([DeviceInfo]
VendorNumber=0x1
ProductNumber=0x2
NrOfRXPDO=0
NrOfTXPDO=0
[MandatoryObjects]
SupportedObjects=3
1=0x1000
2=0x1001
3=0x1018
[OptionalObjects]
SupportedObjects=6
1=0x6040
2=0x6041
3=0x6060
4=0x6061
5=0x606C
6=0x6076
[1000]
ParameterName=Device type
DataType=0x0007
AccessType=ro
DefaultValue=0x00020192
[1001]
ParameterName=Error register
DataType=0x0005
AccessType=ro
[1018]
ParameterName=Identity
ObjectType=0x9
SubNumber=2
[1018sub0]
ParameterName=Highest sub-index supported
DataType=0x0005
AccessType=ro
DefaultValue=1
[1018sub1]
ParameterName=Vendor-ID
DataType=0x0007
AccessType=ro
DefaultValue=0x1
[6040]
ParameterName=Controlword
DataType=0x0006
AccessType=rww
PDOMapping=1
[6041]
ParameterName=Statusword
DataType=0x0006
AccessType=ro
PDOMapping=1
[6060]
ParameterName=Modes of operation
DataType=0x0002
AccessType=rww
[6061]
ParameterName=Modes of operation display
DataType=0x0002
AccessType=ro
[606C]
ParameterName=Velocity actual value
DataType=0x0004
AccessType=ro
PDOMapping=1
[6076]
ParameterName=Motor rated torque
DataType=0x0007
AccessType=rw
DefaultValue=1000
)";
  auto eds = std::make_shared<const canopen::Eds>(canopen::read_eds(text, "no-6071.eds"));
  canopen::NodePlan p = acme_plan();
  try {
    (void)bench::emulated_device_config({"x", p, eds}, 16, 300);
    FAIL() << "expected the twin to be refused";
  } catch (const std::invalid_argument& e) {
    // 0x6071 comes first among the missing ones CiA 402 CST needs (0x6502 is missing too).
    EXPECT_NE(std::string(e.what()).find("no-6071.eds"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0x6071:00"), std::string::npos) << e.what();
  }
}

// ---- the twin on the offline bench: the drive file's start-up checked as the drive will ----

class TwinBench : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("wtsim-twin-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }

  // A drive file for the AX35 at node 35 (the remap it needs, TPDO2..4 and RPDO2 made not valid,
  // the heartbeat consumer of the master), with `extra` appended to its sdo_writes.
  std::string drive_file(const std::string& eds_line, const std::string& mapping,
                         const std::string& extra = "") {
    const fs::path p = dir / "ax35.yaml";
    std::ofstream(p) << "name: AX35\nnode_id: 35\nrated_torque_nm: 120\nmax_torque_permille: "
                        "2500\nvelocity_unit_rpm: 0.01\nverify_rated_torque: true\n"
                        "verify_velocity_unit: true\nheartbeat_ms: 100\n"
                        "identity: {vendor_id: 0x000004A3, product_code: 0x00350120}\n"
                     << eds_line << "\nsdo_writes:\n"
                     << "  - {index: 0x1016, subindex: 1, size: 4, value: 0x0010012C}\n"
                     << "  - {index: 0x1401, subindex: 1, size: 4, value: 0x80000323}\n"
                     << "  - {index: 0x1801, subindex: 1, size: 4, value: 0x800002A3}\n"
                     << "  - {index: 0x1802, subindex: 1, size: 4, value: 0x800003A3}\n"
                     << "  - {index: 0x1803, subindex: 1, size: 4, value: 0x800004A3}\n"
                     << extra << mapping;
    return p.string();
  }
  static std::string remap() {
    return "pdo_mapping:\n  rpdo1:\n    - {index: 0x6040, bits: 16}\n    - {index: 0x6071, bits: "
           "16}\n  tpdo1:\n    - {index: 0x6041, bits: 16}\n    - {index: 0x606C, bits: 32}\n"
           "    - {index: 0x6077, bits: 16}\n";
  }
  sim::RunResult run(const std::string& file) {
    const config::Scenario s = config::load_scenario(kSource + "/config/scenarios/table1.yaml",
                                                     {"can.drive_file=" + file, "duration_s=10"});
    return sim::run_offline(s);
  }
  fs::path dir;
};

TEST_F(TwinBench, ADriveFileThatFitsItsDriveRunsOnItsTwin) {
  const sim::RunResult r = run(drive_file("eds: " + kAcme, remap()));
  EXPECT_EQ(r.metrics.outcome, sim::Outcome::kCompleted) << r.metrics.stop_reason;
  ASSERT_TRUE(r.metrics.deviations.has_value());
  // Every write fits the drive: the one note is the EDS's UNSIGNED64 object the twin cannot hold.
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("node 35: the twin leaves out 0x2001:00"), std::string::npos)
      << r.warnings[0];
}

TEST_F(TwinBench, AWriteTheDriveWouldRefuseFailsTheStartUpOffline) {
  const std::string bad = "  - {index: 0x60C3, subindex: 1, size: 1, value: 40}\n";
  try {
    (void)run(drive_file("eds: " + kAcme, remap(), bad));
    FAIL() << "expected the start-up to fail";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("node 35: configure: SDO download 60C3:01"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("0x06020000"), std::string::npos) << e.what();
  }
}

TEST_F(TwinBench, TheDrivesOwnDefaultMappingIsNotTheMastersAndTheTwinSaysSoOffline) {
  // pdo_mapping: default against the AX35's RPDO1 (0x6040, 0x6060) and TPDO1 (0x6041, 0x6061):
  // its TPDO1 is 3 bytes where the master expects 8, so no statusword ever reaches the master.
  EXPECT_THROW((void)run(drive_file("eds: " + kAcme, "pdo_mapping: default\n")),
               std::runtime_error);
}

TEST_F(TwinBench, WithoutAnEdsTheWritesTheEmulatedDriveLacksAreTakenAndSaidOnce) {
  const std::string extra =
      "  - {index: 0x60C2, subindex: 1, size: 1, value: 40}\n"
      "  - {index: 0x60C2, subindex: 2, size: 1, value: -3}\n"
      "  - {index: 0x6007, subindex: 0, size: 2, value: 3}\n";
  // Without the EDS the plan's units must be the emulated drive's kind: a power of ten of min⁻¹.
  const sim::RunResult r = run(drive_file("", remap(), extra));
  EXPECT_EQ(r.metrics.outcome, sim::Outcome::kCompleted) << r.metrics.stop_reason;
  // wtsim's drive has none of 0x1016 (it does: sub1), 0x1401..0x1803 (it does), 0x60C2, 0x6007:
  // exactly the three writes it cannot hold, once each, named.
  ASSERT_EQ(r.warnings.size(), 3u);
  EXPECT_NE(r.warnings[0].find("node 35: the emulated drive has no object 60C2:01"),
            std::string::npos)
      << r.warnings[0];
  EXPECT_NE(r.warnings[1].find("60C2:02"), std::string::npos) << r.warnings[1];
  EXPECT_NE(r.warnings[2].find("6007:00"), std::string::npos) << r.warnings[2];
}

TEST_F(TwinBench, TheDriveFileNamesItsEdsRelativeToItself) {
  fs::copy_file(kAcme, dir / "ax35.eds");
  const config::DriveFile f = config::load_drive_file(drive_file("eds: ax35.eds", remap()));
  ASSERT_NE(f.eds, nullptr);
  EXPECT_EQ(fs::path(f.eds_path), (dir / "ax35.eds").lexically_normal());
  EXPECT_EQ(f.eds->info.vendor_number, 0x000004A3u);
  // A file that is not there, or not an EDS: the drive file's key named, the reason given.
  try {
    (void)config::load_drive_file(drive_file("eds: missing.eds", remap()));
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("ax35.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'eds'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace wtsim
