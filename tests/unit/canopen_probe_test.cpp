// The probe (canopen::Probe) over the in-process bus against wtsim's emulated drive
// (canopen::DriveDevice, configured from config/drives/wtsim-emulated.yaml as wtsim-emulator
// does), and the draft written from what it found. The expected values are the standard's and
// the drive file's (0x1000 = 0x00020192 for a CiA 402 servo drive, 0x6076 = 100000 mN m for 100
// N m, 0x60A9 = 0xFDB44700 for 0.001 min^-1, ...), not what the probe printed. Every frame the
// probe sent is checked: SDO upload requests, upload segments and aborts only, and NMT 0x80 only
// when asked.

#include "wtsim/canopen/probe.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common.hpp"
#include "wtsim/can/in_process_bus.hpp"
#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/eds.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/config/drive_draft.hpp"
#include "wtsim/config/drive_file.hpp"

namespace wtsim::canopen {
namespace {

using test::kMs;
using ::testing::HasSubstr;
using ::testing::Not;

std::string source(const std::string& rel) {
  return std::string(WTSIM_SOURCE_DIR) + "/" + rel;
}

DriveDeviceConfig emulated(const char* file = "config/drives/wtsim-emulated.yaml") {
  return config::emulated_device_config(config::load_drive_file(source(file)), 16, 300);
}

// The probe and the device on the in-process bus; `filter` may drop or replace the device's
// answers (true: deliver f, possibly changed).
struct Bench {
  explicit Bench(const DriveDeviceConfig& dc, ProbeConfig pc) : device(dc), probe(pc) {
    device.power_on(0);
    can::Frame f;
    while (device.pop(f)) {  // the boot-up, before the probe listens
    }
  }
  DriveDevice device;
  Probe probe;
  can::InProcessFrameBus bus;
  std::vector<can::Frame> sent;  // every frame the probe sent
  std::function<bool(can::Frame&)> filter = [](can::Frame&) { return true; };
  std::int64_t now = 0;

  // Runs until the probe is done (or `limit_ms` of bus time); 1 ms per step.
  void run(int limit_ms = 60'000) {
    probe.start(now);
    for (int step = 0; step < limit_ms && !probe.done(); ++step) {
      can::Frame f;
      while (probe.pop_frame(f)) {
        sent.push_back(f);
        bus.controller().send(f);
      }
      std::int64_t rx = 0;
      while (bus.drive().receive(f, 0, rx) == can::RecvStatus::kMessage) device.on_frame(f, now);
      device.poll(now);
      while (device.pop(f)) {
        if (filter(f)) bus.drive().send(f);
      }
      while (bus.controller().receive(f, 0, rx) == can::RecvStatus::kMessage) {
        probe.on_frame(f, now);
      }
      now += kMs;
      probe.poll(now);
    }
    can::Frame f;
    while (probe.pop_frame(f)) sent.push_back(f);
  }
};

// Is the SDO answer `f` about index:sub?
bool answer_about(const can::Frame& f, std::uint16_t index, std::uint8_t sub) {
  return f.id >= 0x581 && f.id <= 0x5FF && f.len == 8 && (f.data[0] >> 5) == 2 &&
         f.data[1] == (index & 0xFF) && f.data[2] == (index >> 8) && f.data[3] == sub;
}

void expect_only_uploads(const std::vector<can::Frame>& sent, std::uint8_t node, bool nmt_allowed) {
  ASSERT_FALSE(sent.empty());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    const can::Frame& f = sent[i];
    if (f.id == 0x000) {
      EXPECT_TRUE(nmt_allowed) << "frame " << i << ": an NMT command was not asked for";
      EXPECT_EQ(f.len, 2);
      EXPECT_EQ(f.data[0], 0x80) << "frame " << i << ": only enter pre-operational";
      EXPECT_EQ(f.data[1], node);
      EXPECT_EQ(i, 0u) << "the NMT command goes first";
      continue;
    }
    ASSERT_EQ(f.id, 0x600u + node) << "frame " << i << ": only SDO requests to the node";
    ASSERT_EQ(f.len, 8);
    const std::uint8_t ccs = f.data[0] >> 5;
    // CiA 301: 2 initiate upload (0x40), 3 upload segment (0x60/0x70), 4 abort (0x80); never 1
    // (initiate download) or 0 (download segment).
    EXPECT_TRUE((f.data[0] == 0x40) || (ccs == 3 && (f.data[0] & 0x0F) == 0) || f.data[0] == 0x80)
        << "frame " << i << ": command byte " << static_cast<int>(f.data[0]);
  }
}

TEST(canopen_Probe, ReadsTheEmulatedDriveAsTheStandardAndItsDriveFileSay) {
  Bench b(emulated(), ProbeConfig{1, 500 * kMs, false});
  b.run();
  ASSERT_TRUE(b.probe.done());
  ASSERT_FALSE(b.probe.failed()) << b.probe.error();
  expect_only_uploads(b.sent, 1, false);
  const ProbeResult& r = b.probe.result();
  auto value = [&](std::uint16_t i, std::uint8_t s) {
    const ProbeRead* p = r.find(i, s);
    EXPECT_NE(p, nullptr) << std::hex << i << ":" << int{s};
    EXPECT_EQ(p ? p->outcome : ProbeOutcome::kNotAsked, ProbeOutcome::kValue)
        << std::hex << i << ":" << int{s};
    return p ? p->value() : 0u;
  };
  EXPECT_EQ(value(0x1000, 0), 0x00020192u);  // CiA 402, servo drive
  EXPECT_EQ(value(0x6076, 0), 100000u);      // 100 N m (wtsim-emulated.yaml)
  EXPECT_EQ(value(0x60A9, 0), 0xFDB44700u);  // 10^-3 min^-1
  EXPECT_EQ(value(0x6502, 0), 0x304u);       // CST, CSV, PV
  EXPECT_EQ(value(0x6072, 0), 4000u);        // max_torque_permille
  EXPECT_EQ(value(0x1017, 0), 100u);
  EXPECT_EQ(value(0x1016, 1), (16u << 16) | 300u);
  EXPECT_EQ(value(0x1600, 0), 2u);
  EXPECT_EQ(value(0x1600, 1), 0x60400010u);
  EXPECT_EQ(value(0x1600, 2), 0x60710010u);
  EXPECT_EQ(value(0x1A00, 0), 3u);
  EXPECT_EQ(value(0x1A00, 1), 0x60410010u);
  EXPECT_EQ(value(0x1A00, 2), 0x606C0020u);
  EXPECT_EQ(value(0x1A00, 3), 0x60770010u);
  EXPECT_EQ(value(0x1400, 1), 0x201u);
  EXPECT_EQ(value(0x1801, 1) & 0x80000000u, 0x80000000u);  // TPDO2 not valid
  // 0x1008 is longer than 4 bytes: a segmented upload.
  const ProbeRead* name = r.find(0x1008, 0);
  ASSERT_NE(name, nullptr);
  EXPECT_EQ(name->text(), "wtsim emulated drive");
  // 0x60C2 and 0x6007 are not in the emulated drive: absent by the standard's abort codes.
  const ProbeRead* ip = r.find(0x60C2, 1);
  ASSERT_NE(ip, nullptr);
  EXPECT_EQ(ip->outcome, ProbeOutcome::kAborted);
  EXPECT_EQ(ip->abort_code, 0x06020000u);
  // Nothing changed: the device is still pre-operational, its dictionary at its defaults.
  EXPECT_EQ(b.device.nmt_state(), NmtState::kPreOperational);
}

TEST(canopen_Probe, ItsDraftLoadsAndIsTheEmulatedDrivesFile) {
  Bench b(emulated(), ProbeConfig{1, 500 * kMs, false});
  b.run();
  ASSERT_FALSE(b.probe.failed()) << b.probe.error();
  config::DriveFacts facts = config::facts_from_probe(b.probe.result());
  facts.command = "wtsim drive probe --interface test --node 1";
  const config::DriveDraft d = config::draft_drive_file(facts);
  const config::DriveFile f = config::read_drive_file(YAML::Load(d.text), "probed.yaml");
  const NodePlan& p = f.plan;
  EXPECT_EQ(p.node_id, 1);
  EXPECT_DOUBLE_EQ(p.units.rated_torque_nm, 100.0);
  EXPECT_TRUE(p.verify_rated_torque);
  EXPECT_DOUBLE_EQ(p.units.velocity_unit_rpm, 0.001);
  EXPECT_TRUE(p.verify_velocity_unit);
  EXPECT_EQ(p.units.max_torque_permille, 4000);
  EXPECT_EQ(p.heartbeat_producer_ms, 100);
  EXPECT_EQ(p.heartbeat_consumer_ms, 300);
  ASSERT_TRUE(p.identity.has_value());
  EXPECT_EQ(p.identity->vendor_id, 0u);
  EXPECT_EQ(p.identity->product_code, 0u);
  EXPECT_FALSE(p.pdo_mapping.configure);  // its own mapping is the master's default
  ASSERT_EQ(p.sdo_writes.size(), 1u);     // 0x1016:01 only: PDOs 2..4 ship not valid
  EXPECT_EQ(p.sdo_writes[0].index, 0x1016);
  EXPECT_EQ(p.sdo_writes[0].subindex, 1);
  EXPECT_EQ(p.sdo_writes[0].value, 0x0010012Cu);
  EXPECT_EQ(f.name, "wtsim emulated drive");
  EXPECT_THAT(d.text, HasSubstr("spin-up: CSV (mode 9)"));
  EXPECT_THAT(d.text, HasSubstr("pdo_mapping: default"));
  EXPECT_THAT(d.text, HasSubstr("NOT FOUND: 0x60C2:01"));
  EXPECT_NO_THROW(validate(p));
}

// The lines of a draft that are not comments (the keys and values), in order.
std::vector<std::string> keys_of(const std::string& text) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (at < text.size()) {
    const std::size_t end = text.find('\n', at);
    std::string line = text.substr(at, end == std::string::npos ? std::string::npos : end - at);
    at = end == std::string::npos ? text.size() : end + 1;
    const std::size_t hash = line.find(" #");
    if (hash != std::string::npos) line.erase(hash);
    if (line.empty() || line[0] == '#') continue;
    if (line.find_first_not_of(' ') != std::string::npos &&
        line[line.find_first_not_of(' ')] == '#')
      continue;
    out.push_back(line);
  }
  return out;
}

// What the drive answers is what its EDS says: the probe's facts and draft are from-eds's of
// config/can/wtsim-drive.eds (the published EDS of the same device).
TEST(canopen_Probe, AgreesWithTheDrivesEds) {
  Bench b(emulated(), ProbeConfig{1, 500 * kMs, false});
  b.run();
  ASSERT_FALSE(b.probe.failed()) << b.probe.error();
  const config::DriveFacts probed = config::facts_from_probe(b.probe.result());
  const config::DriveFacts eds =
      config::facts_from_eds(load_eds(source("config/can/wtsim-drive.eds")), 1);
  auto same = [](const config::Fact& a, const config::Fact& e, const char* what) {
    EXPECT_EQ(a.state, e.state) << what << ": probe " << a.note << ", EDS " << e.note;
    EXPECT_EQ(a.value, e.value) << what;
    EXPECT_EQ(a.text, e.text) << what;
  };
  same(probed.device_type, eds.device_type, "0x1000");
  same(probed.vendor_id, eds.vendor_id, "0x1018:01");
  same(probed.product_code, eds.product_code, "0x1018:02");
  same(probed.device_name, eds.device_name, "0x1008");
  same(probed.supported_modes, eds.supported_modes, "0x6502");
  same(probed.rated_torque, eds.rated_torque, "0x6076");
  same(probed.si_unit_velocity, eds.si_unit_velocity, "0x60A9");
  same(probed.max_torque, eds.max_torque, "0x6072");
  same(probed.heartbeat, eds.heartbeat, "0x1017");
  same(probed.consumer_heartbeat, eds.consumer_heartbeat, "0x1016:01");
  same(probed.interpolation_value, eds.interpolation_value, "0x60C2:01");
  same(probed.abort_connection, eds.abort_connection, "0x6007");
  same(probed.quick_stop_option, eds.quick_stop_option, "0x605A");
  same(probed.torque_actual, eds.torque_actual, "0x6077");
  for (std::size_t n = 0; n < 4; ++n) {
    for (const auto pdo : {&config::DriveFacts::rpdo, &config::DriveFacts::tpdo}) {
      const config::PdoFacts& a = (probed.*pdo)[n];
      const config::PdoFacts& e = (eds.*pdo)[n];
      same(a.cob_id, e.cob_id, "COB-ID");
      same(a.transmission_type, e.transmission_type, "transmission type");
      same(a.count, e.count, "mapping count");
      ASSERT_EQ(a.entries.size(), e.entries.size());
      for (std::size_t k = 0; k < a.entries.size(); ++k) same(a.entries[k], e.entries[k], "entry");
    }
  }
  const std::vector<std::string> from_probe = keys_of(config::write_drive_draft(probed));
  EXPECT_EQ(from_probe, keys_of(config::write_drive_draft(eds)));
  EXPECT_GT(from_probe.size(), 10u);
}

// The draft is a file the master can use: the master, with the probed plan, brings the emulated
// drive to Operation enabled (the SDO writes of the draft accepted by the drive).
TEST(canopen_Probe, TheMasterWithTheProbedFileBringsTheDriveUp) {
  const DriveDeviceConfig dc = emulated();
  Bench b(dc, ProbeConfig{1, 500 * kMs, false});
  b.run();
  ASSERT_FALSE(b.probe.failed()) << b.probe.error();
  config::DriveFacts facts = config::facts_from_probe(b.probe.result());
  facts.command = "test";
  const config::DriveFile f =
      config::read_drive_file(YAML::Load(config::write_drive_draft(facts)), "probed.yaml");

  DriveDevice device(dc);
  MasterConfig mc;
  mc.nodes = {f.plan};
  Master m(mc);
  device.power_on(0);
  can::Frame boot;
  while (device.pop(boot)) {  // the power-on boot-up, before the master listens
  }
  std::int64_t now = 0;
  auto exchange = [&] {
    for (int i = 0; i < 20; ++i) {
      bool any = false;
      can::Frame fr;
      while (m.pop_frame(fr)) {
        device.on_frame(fr, now);
        any = true;
      }
      while (device.pop(fr)) {
        m.on_frame(fr, now);
        any = true;
      }
      if (!any) break;
    }
  };
  m.start(now);
  const std::int16_t zero[1] = {0};
  for (int ms = 1; ms <= 20'000 && !m.ready() && !m.failed(); ++ms) {
    now = ms * kMs;
    device.poll(now);
    m.poll(now);
    exchange();
    if (ms % 40 == 0) {
      device.set_actual(0.0, 0.0);
      m.begin_cycle(now);
      exchange();
      m.finish_cycle(zero, now);
      exchange();
    }
  }
  EXPECT_TRUE(m.ready()) << to_string(m.phase()) << ": " << describe(m.error());
  EXPECT_EQ(device.drive_state(), DriveState::kOperationEnabled);
}

TEST(canopen_Probe, EntersPreOperationalOnlyWhenAskedAndFirst) {
  Bench b(emulated(), ProbeConfig{1, 500 * kMs, true});
  b.device.on_frame(can::Frame{0x000, 2, {0x01, 0x01}}, 0);  // NMT start: operational
  ASSERT_EQ(b.device.nmt_state(), NmtState::kOperational);
  can::Frame f;
  while (b.device.pop(f)) {
  }
  b.run();
  ASSERT_FALSE(b.probe.failed()) << b.probe.error();
  expect_only_uploads(b.sent, 1, true);
  ASSERT_EQ(b.sent.front().id, 0x000u);
  EXPECT_EQ(b.device.nmt_state(), NmtState::kPreOperational);
}

TEST(canopen_Probe, ANodeThatNeverAnswersIsAClearErrorAtTheFirstRead) {
  Bench b(emulated(), ProbeConfig{5, 200 * kMs, false});  // the drive is node 1
  b.run();
  ASSERT_TRUE(b.probe.done());
  ASSERT_TRUE(b.probe.failed());
  EXPECT_THAT(b.probe.error(), HasSubstr("node 5 does not answer"));
  EXPECT_THAT(b.probe.error(), HasSubstr("1000:00"));
  EXPECT_THAT(b.probe.error(), HasSubstr("200 ms"));
  EXPECT_THAT(b.probe.error(), Not(HasSubstr("\n")));
  // One upload request, then its abort (0x05040000, SDO protocol timed out), nothing more.
  ASSERT_EQ(b.sent.size(), 2u);
  EXPECT_EQ(b.sent[0].data[0], 0x40);
  EXPECT_EQ(b.sent[1].data[0], 0x80);
  EXPECT_EQ(b.sent[1].data[4] | b.sent[1].data[5] << 8 | b.sent[1].data[6] << 16 |
                b.sent[1].data[7] << 24,
            0x05040000);
  expect_only_uploads(b.sent, 5, false);
}

TEST(canopen_Probe, AMissingAnswerAndAnAbortAreReportedWithTheObject) {
  Bench b(emulated(), ProbeConfig{1, 100 * kMs, false});
  // The drive's answer to 0x6076 is lost; its answer to 0x6072 becomes a general error abort.
  b.filter = [](can::Frame& f) {
    if (answer_about(f, 0x6076, 0)) return false;
    if (answer_about(f, 0x6072, 0)) {
      f.data[0] = 0x80;
      f.data[4] = 0x00;
      f.data[5] = 0x00;
      f.data[6] = 0x00;
      f.data[7] = 0x08;  // 0x08000000
    }
    return true;
  };
  b.run();
  ASSERT_FALSE(b.probe.failed()) << b.probe.error();
  expect_only_uploads(b.sent, 1, false);
  const ProbeResult& r = b.probe.result();
  const ProbeRead* rated = r.find(0x6076, 0);
  ASSERT_NE(rated, nullptr);
  EXPECT_EQ(rated->outcome, ProbeOutcome::kTimedOut);
  EXPECT_THAT(rated->describe(r.sdo_timeout_ns), HasSubstr("6076:00 no answer within 100 ms"));
  const ProbeRead* max = r.find(0x6072, 0);
  ASSERT_NE(max, nullptr);
  EXPECT_EQ(max->outcome, ProbeOutcome::kAborted);
  EXPECT_EQ(max->abort_code, 0x08000000u);
  EXPECT_THAT(max->describe(r.sdo_timeout_ns), HasSubstr("6072:00 aborted by the drive"));
  // The reads after them went on: the velocity unit was read.
  ASSERT_NE(r.find(0x60A9, 0), nullptr);
  EXPECT_EQ(r.find(0x60A9, 0)->outcome, ProbeOutcome::kValue);

  config::DriveFacts facts = config::facts_from_probe(r);
  facts.command = "test";
  EXPECT_EQ(facts.rated_torque.state, config::Fact::State::kUnknown);
  EXPECT_EQ(facts.max_torque.state, config::Fact::State::kUnknown);
  const config::DriveDraft d = config::draft_drive_file(facts);
  EXPECT_THAT(d.text, HasSubstr("NOT FOUND: 0x6076 (motor rated torque) could not be read (no "
                                "answer within 100 ms)"));
  // An unknown rated torque: a placeholder that cannot command real torque.
  const config::DriveFile f = config::read_drive_file(YAML::Load(d.text), "probed.yaml");
  EXPECT_EQ(f.plan.units.max_torque_permille, 1);
  EXPECT_FALSE(f.plan.verify_rated_torque);
  EXPECT_THAT(d.missing, ::testing::Contains(HasSubstr("0x6076")));
}

TEST(canopen_Probe, TheConfigurationIsChecked) {
  EXPECT_THROW(Probe(ProbeConfig{0, kMs, false}), std::invalid_argument);
  EXPECT_THROW(Probe(ProbeConfig{128, kMs, false}), std::invalid_argument);
  EXPECT_THROW(Probe(ProbeConfig{1, 0, false}), std::invalid_argument);
}

}  // namespace
}  // namespace wtsim::canopen
