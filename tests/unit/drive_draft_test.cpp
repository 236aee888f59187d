// The draft drive file from an EDS (config::facts_from_eds, config::draft_drive_file): written to
// a temporary file and read back by config::load_drive_file, the plan is held to the facts of the
// EDS as its vendor states them (config/can/acme-ax35.eds: 0x6076 = 120000 mN m, 0x60A9 =
// 0xFEB44700, RPDO1 = 0x6040 + 0x6060 of type 255, ...) and to CiA 301's rules (a PDO made not
// valid is its COB-ID with bit 31 set), not to numbers the writer printed.

#include "wtsim/config/drive_draft.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "wtsim/canopen/eds.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/config/drive_file.hpp"

namespace wtsim::config {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

std::string source(const std::string& rel) {
  return std::string(WTSIM_SOURCE_DIR) + "/" + rel;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The draft through a file, as a user gets it.
DriveFile load_draft(const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("wtsim-draft-" + std::to_string(::getpid()) + ".yaml");
  {
    std::ofstream out(path);
    out << text;
  }
  DriveFile f = load_drive_file(path.string());
  std::filesystem::remove(path);
  return f;
}

DriveFacts eds_facts(const std::string& text, const std::string& name, std::uint8_t node) {
  DriveFacts f = facts_from_eds(canopen::read_eds(text, name), node);
  f.command = "wtsim drive from-eds " + name + " --node " + std::to_string(node);
  return f;
}

std::optional<canopen::SdoWrite> write_of(const canopen::NodePlan& p, std::uint16_t index,
                                          std::uint8_t sub) {
  for (const canopen::SdoWrite& w : p.sdo_writes) {
    if (w.index == index && w.subindex == sub) return w;
  }
  return std::nullopt;
}

// "text" with the first `from` replaced by `to` (which must be there).
std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

const std::string kAcme = "config/can/acme-ax35.eds";

TEST(DriveDraft, TheThirdPartyEdsGivesItsRemappedPlan) {
  const DriveFacts facts = eds_facts(slurp(source(kAcme)), kAcme, 35);
  const DriveDraft d = draft_drive_file(facts);
  const DriveFile f = load_draft(d.text);
  const canopen::NodePlan& p = f.plan;
  EXPECT_EQ(p.node_id, 35);
  EXPECT_DOUBLE_EQ(p.units.rated_torque_nm, 120.0);  // 120000 mN m
  EXPECT_TRUE(p.verify_rated_torque);
  EXPECT_DOUBLE_EQ(p.units.velocity_unit_rpm, 0.01);  // 0xFEB44700: prefix 0xFE = 10^-2
  EXPECT_TRUE(p.verify_velocity_unit);
  EXPECT_EQ(p.units.max_torque_permille, 2500);
  ASSERT_TRUE(p.identity.has_value());
  EXPECT_EQ(p.identity->vendor_id, 0x000004A3u);
  EXPECT_EQ(p.identity->product_code, 0x00350120u);
  // 0x1017 ships as 0 (no heartbeat): the master gives it one it can watch.
  EXPECT_EQ(p.heartbeat_producer_ms, 100);
  EXPECT_EQ(p.heartbeat_consumer_ms, 300);

  // RPDO1 (0x6040 + 0x6060, type 255) and TPDO1 (0x6041 + 0x6061, type 255) are not the master's
  // layout: remapped to it.
  ASSERT_TRUE(p.pdo_mapping.configure);
  EXPECT_THAT(p.pdo_mapping.rpdo1, ::testing::ElementsAre(0x60400010u, 0x60710010u));
  EXPECT_THAT(p.pdo_mapping.tpdo1, ::testing::ElementsAre(0x60410010u, 0x606C0020u, 0x60770010u));

  // The PDOs valid by default, made not valid (bit 31 of their COB-ID, node 35 = 0x23).
  struct Off {
    std::uint16_t index;
    std::uint32_t value;
  };
  for (const Off& o : {Off{0x1401, 0x80000323u}, Off{0x1801, 0x800002A3u}, Off{0x1802, 0x800003A3u},
                       Off{0x1803, 0x800004A3u}}) {
    const auto w = write_of(p, o.index, 1);
    ASSERT_TRUE(w.has_value()) << std::hex << o.index;
    EXPECT_EQ(w->size, 4);
    EXPECT_EQ(w->value, o.value) << std::hex << o.index;
  }
  // RPDO3/4 ship not valid: left alone.
  EXPECT_FALSE(write_of(p, 0x1402, 1).has_value());
  EXPECT_FALSE(write_of(p, 0x1403, 1).has_value());
  // The master's heartbeat watched (node 16, 300 ms), the period (40 x 10^-3 s), abort
  // connection = quick stop.
  const auto hb = write_of(p, 0x1016, 1);
  ASSERT_TRUE(hb.has_value());
  EXPECT_EQ(hb->size, 4);
  EXPECT_EQ(hb->value, (16u << 16) | 300u);
  const auto ip = write_of(p, 0x60C2, 1);
  ASSERT_TRUE(ip.has_value());
  EXPECT_EQ(ip->size, 1);
  EXPECT_EQ(ip->value, 40u);
  const auto ix = write_of(p, 0x60C2, 2);
  ASSERT_TRUE(ix.has_value());
  EXPECT_EQ(ix->size, 1);
  EXPECT_EQ(ix->value, 0xFDu);  // -3, an INTEGER8
  const auto ac = write_of(p, 0x6007, 0);
  ASSERT_TRUE(ac.has_value());
  EXPECT_EQ(ac->size, 2);
  EXPECT_EQ(ac->value, 3u);
  EXPECT_FALSE(write_of(p, 0x605A, 0).has_value());  // left as it ships (a comment says so)

  // A file for the master: its own validation, and a configuration with the master at 16.
  EXPECT_NO_THROW(canopen::validate(p));
  canopen::MasterConfig mc;
  mc.nodes = {p};
  EXPECT_NO_THROW(canopen::validate(mc));

  // The comments name the choices and why.
  EXPECT_THAT(d.text, HasSubstr("spin-up: CSV (mode 9)"));
  EXPECT_THAT(d.text, HasSubstr("Remapped by the master"));
  EXPECT_THAT(d.text, HasSubstr("0x6060:00/8"));  // what RPDO1 maps instead
  EXPECT_THAT(d.text, HasSubstr("transmission type 255 (event-driven)"));
  EXPECT_THAT(d.text, HasSubstr("RPDO2 (COB-ID 0x323) is valid as the drive ships"));
  EXPECT_THAT(d.text, HasSubstr("TPDO4 (COB-ID 0x4A3) is valid"));
  EXPECT_THAT(d.text, HasSubstr("0x60A9 (SI unit velocity) = 0xFEB44700"));
  EXPECT_THAT(d.text, HasSubstr("0x1017 (producer heartbeat) is 0"));
  EXPECT_THAT(d.text, HasSubstr("0x605A (quick stop option code) exists"));
  EXPECT_THAT(d.text, Not(HasSubstr("# NOT FOUND:")));
  EXPECT_TRUE(d.missing.empty());
  EXPECT_THAT(d.summary, ::testing::Contains(HasSubstr("spin-up: CSV")));
  EXPECT_THAT(d.summary, ::testing::Contains(HasSubstr("pdo_mapping: remap")));
}

TEST(DriveDraft, WtsimsOwnEdsGivesTheEmulatedDrivesFile) {
  const std::string eds = "config/can/wtsim-drive.eds";
  const DriveDraft d = draft_drive_file(eds_facts(slurp(source(eds)), eds, 1));
  const DriveFile f = load_draft(d.text);
  const DriveFile ref = load_drive_file(source("config/drives/wtsim-emulated.yaml"));
  const canopen::NodePlan& p = f.plan;
  const canopen::NodePlan& r = ref.plan;
  EXPECT_EQ(p.node_id, r.node_id);
  EXPECT_DOUBLE_EQ(p.units.rated_torque_nm, r.units.rated_torque_nm);      // 100 N m
  EXPECT_DOUBLE_EQ(p.units.velocity_unit_rpm, r.units.velocity_unit_rpm);  // 0.001 min^-1
  EXPECT_EQ(p.units.max_torque_permille, r.units.max_torque_permille);     // 4000
  EXPECT_EQ(p.heartbeat_producer_ms, r.heartbeat_producer_ms);
  EXPECT_EQ(p.heartbeat_consumer_ms, r.heartbeat_consumer_ms);
  EXPECT_EQ(p.verify_rated_torque, r.verify_rated_torque);
  EXPECT_EQ(p.verify_velocity_unit, r.verify_velocity_unit);
  EXPECT_FALSE(p.pdo_mapping.configure);  // its own mapping is the master's layout
  ASSERT_EQ(p.sdo_writes.size(), 1u);     // PDOs 2..4 ship not valid; no 0x60C2, no 0x6007
  EXPECT_EQ(p.sdo_writes[0].index, 0x1016);
  EXPECT_EQ(p.sdo_writes[0].value, 0x0010012Cu);
  EXPECT_EQ(f.name, "wtsim emulated drive");
  // 0x6502 = 0x304, CST, CSV and PV (its own speed loop): the spin-up in CSV.
  EXPECT_THAT(d.text, HasSubstr("spin-up: CSV (mode 9)"));
  EXPECT_THAT(d.text, HasSubstr("pdo_mapping: default"));
  EXPECT_THAT(d.text, HasSubstr("NOT FOUND: 0x60C2:01 (interpolation time period) does not exist"));
  EXPECT_THAT(d.text, HasSubstr("NOT FOUND: 0x6007 (abort connection option) does not exist"));
}

TEST(DriveDraft, ADriveWithNeitherCsvNorPvSaysSoAndPvAloneIsPv) {
  const std::string acme = slurp(source(kAcme));
  // 0x6502 = CST + profile position (bit 0): no speed mode.
  const DriveDraft none = draft_drive_file(
      eds_facts(replaced(acme, "DefaultValue=0x00000304", "DefaultValue=0x00000201"), kAcme, 35));
  EXPECT_THAT(none.text, HasSubstr("spin-up: none: 0x6502 (supported modes) = 0x00000201 has "
                                   "neither bit 8 (CSV) nor bit 2 (PV)"));
  EXPECT_THAT(none.text, HasSubstr("is refused"));
  EXPECT_NO_THROW(load_draft(none.text));
  // 0x6502 = CST + PV: PV.
  const DriveDraft pv = draft_drive_file(
      eds_facts(replaced(acme, "DefaultValue=0x00000304", "DefaultValue=0x00000204"), kAcme, 35));
  EXPECT_THAT(pv.text, HasSubstr("spin-up: PV (mode 3)"));
  // No CST at all: said too.
  const DriveDraft no_cst = draft_drive_file(
      eds_facts(replaced(acme, "DefaultValue=0x00000304", "DefaultValue=0x00000104"), kAcme, 35));
  EXPECT_THAT(no_cst.text, HasSubstr("spin-up: CSV"));
  EXPECT_THAT(no_cst.text, HasSubstr("lacks bit 9 (cyclic synchronous torque)"));
}

TEST(DriveDraft, AVelocityUnitNotAPowerOfTenOfRpmIsLeftToTheUser) {
  // 0x00B50300: increments per second (CiA 402: 0xB5 increment, 0x03 second).
  const DriveDraft d = draft_drive_file(eds_facts(
      replaced(slurp(source(kAcme)), "DefaultValue=0xFEB44700", "DefaultValue=0x00B50300"), kAcme,
      35));
  EXPECT_THAT(d.text, HasSubstr("CHECK: 0x60A9 (SI unit velocity) = 0x00B50300"));
  EXPECT_THAT(d.text, HasSubstr("increment per second"));
  EXPECT_THAT(d.text, HasSubstr("could not be told"));
  EXPECT_THAT(d.text, HasSubstr("velocity_unit_rpm: 1  # CHECK"));
  const DriveFile f = load_draft(d.text);
  EXPECT_DOUBLE_EQ(f.plan.units.velocity_unit_rpm, 1.0);
  EXPECT_FALSE(f.plan.verify_velocity_unit);
  EXPECT_THAT(d.summary, ::testing::Contains(HasSubstr("velocity_unit_rpm: 1 CHECK")));
}

TEST(DriveDraft, WhatCannotBeFoundIsACommentAndTheDraftStillLoads) {
  DriveFacts f = eds_facts(slurp(source(kAcme)), kAcme, 35);
  f.rated_torque = Fact{};
  f.rated_torque.state = Fact::State::kAbsent;
  f.rated_torque.note = "not in the EDS";
  f.si_unit_velocity = Fact{};
  f.si_unit_velocity.note = "no answer within 500 ms";
  f.consumer_heartbeat.state = Fact::State::kAbsent;
  f.tpdo[2].cob_id = Fact{};
  f.tpdo[2].cob_id.note = "no answer within 500 ms";
  const DriveDraft d = draft_drive_file(f);
  EXPECT_THAT(d.text, HasSubstr("NOT FOUND: 0x6076 (motor rated torque) does not exist (not in "
                                "the EDS)"));
  EXPECT_THAT(d.text, HasSubstr("NOT FOUND: 0x60A9 (SI unit velocity) could not be read (no "
                                "answer within 500 ms)"));
  EXPECT_THAT(d.text, HasSubstr("NOT FOUND: 0x1016:01 (consumer heartbeat) does not exist"));
  EXPECT_THAT(d.text, HasSubstr("CHECK: TPDO3's COB-ID (0x1802:01) could not be read"));
  EXPECT_EQ(d.missing.size(), 3u);
  const DriveFile file = load_draft(d.text);
  // An unknown rated torque cannot command real torque: 1 N m, clamped to 1 per thousand.
  EXPECT_EQ(file.plan.units.max_torque_permille, 1);
  EXPECT_FALSE(file.plan.verify_rated_torque);
  EXPECT_FALSE(write_of(file.plan, 0x1016, 1).has_value());
  EXPECT_FALSE(write_of(file.plan, 0x1802, 1).has_value());
  EXPECT_TRUE(write_of(file.plan, 0x1803, 1).has_value());
}

TEST(DriveDraft, TheOptionsAreChecked) {
  const DriveFacts f = eds_facts(slurp(source(kAcme)), kAcme, 35);
  DraftOptions o;
  o.master_node = 35;  // the drive's own
  EXPECT_THROW(draft_drive_file(f, o), std::invalid_argument);
  o.master_node = 20;
  o.master_consumer_ms = 500;
  o.period_ms = 10;
  const DriveFile file = load_draft(draft_drive_file(f, o).text);
  EXPECT_EQ(write_of(file.plan, 0x1016, 1)->value, (20u << 16) | 500u);
  EXPECT_EQ(write_of(file.plan, 0x60C2, 1)->value, 10u);
}

}  // namespace
}  // namespace wtsim::config
