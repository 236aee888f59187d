#include "wtsim/can/codec.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <regex>
#include <sstream>

namespace wtsim::can {
namespace {

TEST(Codec, RoundTripsWithinQuantization) {
  const Codec codec(CodecConfig{});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> torque(-800.0, 800.0), speed(-2000.0, 2000.0);
  for (int i = 0; i < 2000; ++i) {
    const model::CommandMsg c{torque(rng), torque(rng), static_cast<std::uint8_t>(i & 3),
                              static_cast<std::uint8_t>(i)};
    Frame f;
    ASSERT_EQ(codec.encode(c, f), EncodeStatus::kOk);
    EXPECT_EQ(f.id, 0x201u);
    EXPECT_EQ(f.len, 8);
    const auto d = codec.decode(f);
    ASSERT_EQ(d.error, Codec::DecodeError::kNone);
    ASSERT_EQ(d.kind, Codec::Decoded::Kind::kCommand);
    EXPECT_NEAR(d.command.drive_torque_nm, c.drive_torque_nm, kTorqueScale / 2 + 1e-12);
    EXPECT_NEAR(d.command.generator_torque_nm, c.generator_torque_nm, kTorqueScale / 2 + 1e-12);
    EXPECT_EQ(d.command.control, c.control);
    EXPECT_EQ(d.command.counter, c.counter);

    const model::FeedbackMsg fb{speed(rng), torque(rng) * 0.5, 1, static_cast<std::uint8_t>(i)};
    ASSERT_EQ(codec.encode(fb, f), EncodeStatus::kOk);
    EXPECT_EQ(f.id, 0x181u);
    const auto e = codec.decode(f);
    ASSERT_EQ(e.kind, Codec::Decoded::Kind::kFeedback);
    EXPECT_NEAR(e.feedback.speed_radps, fb.speed_radps, kSpeedScale / 2 + 1e-12);
    EXPECT_NEAR(e.feedback.applied_torque_nm, fb.applied_torque_nm, kFeedbackTorqueScale / 2);
  }
  const Frame s = codec.encode(model::SyncMsg{17});
  EXPECT_EQ(s.id, 0x080u);
  EXPECT_EQ(s.len, 1);
  EXPECT_EQ(codec.decode(s).sync.counter, 17);
  const Frame h = codec.encode(HeartbeatMsg{1, kNmtOperational});
  EXPECT_EQ(h.id, 0x701u);
  EXPECT_EQ(codec.decode(h).heartbeat.state, kNmtOperational);
}

TEST(Codec, OutOfRangeClampedNonFiniteRefused) {
  const Codec codec(CodecConfig{});
  Frame f;
  EXPECT_EQ(codec.encode(model::CommandMsg{1e6, -1e6, 1, 1}, f), EncodeStatus::kClamped);
  const auto d = codec.decode(f);
  EXPECT_NEAR(d.command.drive_torque_nm, kTorqueMax, 1e-9);
  EXPECT_NEAR(d.command.generator_torque_nm, kTorqueMin, 1e-9);
  EXPECT_EQ(codec.encode(model::CommandMsg{NAN, 0, 1, 1}, f), EncodeStatus::kRefused);
  EXPECT_EQ(codec.encode(model::CommandMsg{0, INFINITY, 1, 1}, f), EncodeStatus::kRefused);
  EXPECT_EQ(codec.encode(model::FeedbackMsg{NAN, 0, 1, 1}, f), EncodeStatus::kRefused);
  EXPECT_EQ(codec.encode(model::FeedbackMsg{1e9, 0, 1, 1}, f), EncodeStatus::kClamped);
}

TEST(Codec, DecodeRejectsWrongIdsLengthsAndValues) {
  const Codec codec(CodecConfig{});
  Frame f = codec.encode(model::SyncMsg{1});
  f.id = 0x123;
  EXPECT_EQ(codec.decode(f).error, Codec::DecodeError::kUnknownId);
  Frame g;
  codec.encode(model::CommandMsg{1, 2, 1, 1}, g);
  g.len = 7;
  EXPECT_EQ(codec.decode(g).error, Codec::DecodeError::kBadLength);
  Frame s = codec.encode(model::SyncMsg{0});
  EXPECT_EQ(codec.decode(s).error, Codec::DecodeError::kBadValue);
  s.data[0] = 241;
  EXPECT_EQ(codec.decode(s).error, Codec::DecodeError::kBadValue);
}

TEST(Codec, ConfigurableNodesAndValidation) {
  CodecConfig c;
  c.drive_node = 5;
  const Codec codec(c);
  Frame f;
  codec.encode(model::CommandMsg{}, f);
  EXPECT_EQ(f.id, 0x205u);
  codec.encode(model::FeedbackMsg{}, f);
  EXPECT_EQ(f.id, 0x185u);
  c.drive_node = 0;
  EXPECT_THROW(validate(c), std::invalid_argument);
  c.drive_node = 16;
  EXPECT_THROW(validate(c), std::invalid_argument);  // same as the controller
  c.drive_node = 1;
  c.sync_id = 0x201;
  EXPECT_THROW(validate(c), std::invalid_argument);
}

TEST(Codec, SyncCounterWrapsAt240) {
  EXPECT_EQ(next_sync_counter(0), 1);
  EXPECT_EQ(next_sync_counter(239), 240);
  EXPECT_EQ(next_sync_counter(240), 1);
}

// An independent reading of the DBC file: Intel byte order signals, factor/offset, signedness.
// The codec's own-design frames are described by tests/unit/data/wtsim-own-protocol.dbc (the bus
// is becoming CANopen: config/can/wtsim.dbc describes the CANopen session now).
struct DbcSignal {
  int start, length;
  bool is_signed;
  double factor, offset, min, max;
};
struct DbcMessage {
  std::uint32_t id;
  int dlc;
  std::map<std::string, DbcSignal> signals;
};

std::map<std::string, DbcMessage> read_dbc(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  std::map<std::string, DbcMessage> msgs;
  const std::regex bo(R"(^BO_ (\d+) (\w+): (\d+) \w+)");
  const std::regex sg(
      R"(^ SG_ (\w+) : (\d+)\|(\d+)@1([+-]) \(([-\d.eE]+),([-\d.eE]+)\) \[([-\d.eE]+)\|([-\d.eE]+)\])");
  std::string line, current;
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, bo)) {
      current = m[2];
      msgs[current] = {static_cast<std::uint32_t>(std::stoul(m[1])), std::stoi(m[3]), {}};
    } else if (std::regex_search(line, m, sg)) {
      msgs[current].signals[m[1]] = {std::stoi(m[2]), std::stoi(m[3]), m[4] == "-",
                                     std::stod(m[5]), std::stod(m[6]), std::stod(m[7]),
                                     std::stod(m[8])};
    } else {
      EXPECT_EQ(line.find("SG_"), std::string::npos) << "unparsed signal line: " << line;
    }
  }
  return msgs;
}

double dbc_value(const Frame& f, const DbcSignal& s) {
  std::uint64_t raw = 0;
  for (int i = 0; i < 8; ++i) raw |= static_cast<std::uint64_t>(f.data[i]) << (8 * i);
  std::uint64_t v = (raw >> s.start) & ((s.length == 64) ? ~0ULL : ((1ULL << s.length) - 1));
  std::int64_t iv = static_cast<std::int64_t>(v);
  if (s.is_signed && (v >> (s.length - 1)) & 1) iv -= static_cast<std::int64_t>(1ULL << s.length);
  return static_cast<double>(iv) * s.factor + s.offset;
}

TEST(Dbc, DescribesTheCodecExactly) {
  const auto dbc =
      read_dbc(std::string(WTSIM_SOURCE_DIR) + "/tests/unit/data/wtsim-own-protocol.dbc");
  ASSERT_EQ(dbc.size(), 5u);
  const Codec codec(CodecConfig{});
  EXPECT_EQ(dbc.at("SYNC").id, codec.config().sync_id);
  EXPECT_EQ(dbc.at("DRIVE_COMMAND").id, codec.config().command_id());
  EXPECT_EQ(dbc.at("DRIVE_FEEDBACK").id, codec.config().feedback_id());
  EXPECT_EQ(dbc.at("DRIVE_HEARTBEAT").id, codec.config().heartbeat_id(1));
  EXPECT_EQ(dbc.at("CONTROLLER_HEARTBEAT").id, codec.config().heartbeat_id(16));

  std::mt19937 rng(11);
  std::uniform_real_distribution<double> torque(-800.0, 800.0), speed(-2000.0, 2000.0);
  for (int i = 0; i < 500; ++i) {
    const model::CommandMsg c{torque(rng), torque(rng), static_cast<std::uint8_t>(i & 3),
                              static_cast<std::uint8_t>(i * 7)};
    Frame f;
    codec.encode(c, f);
    const auto& cmd = dbc.at("DRIVE_COMMAND");
    EXPECT_EQ(f.len, cmd.dlc);
    EXPECT_NEAR(dbc_value(f, cmd.signals.at("drive_torque")), c.drive_torque_nm, 0.5e-4 + 1e-12);
    EXPECT_NEAR(dbc_value(f, cmd.signals.at("generator_torque")), c.generator_torque_nm,
                0.5e-4 + 1e-12);
    EXPECT_EQ(dbc_value(f, cmd.signals.at("control_enable")), (c.control & 1) ? 1 : 0);
    EXPECT_EQ(dbc_value(f, cmd.signals.at("control_reset_fault")), (c.control & 2) ? 1 : 0);
    EXPECT_EQ(dbc_value(f, cmd.signals.at("command_counter")), c.counter);

    const model::FeedbackMsg fb{speed(rng), torque(rng) * 0.5, static_cast<std::uint8_t>(i & 15),
                                static_cast<std::uint8_t>(i)};
    codec.encode(fb, f);
    const auto& fbm = dbc.at("DRIVE_FEEDBACK");
    EXPECT_EQ(f.len, fbm.dlc);
    EXPECT_NEAR(dbc_value(f, fbm.signals.at("speed")), fb.speed_radps, 0.5e-6 + 1e-12);
    EXPECT_NEAR(dbc_value(f, fbm.signals.at("applied_torque")), fb.applied_torque_nm, 0.01 + 1e-12);
    EXPECT_EQ(dbc_value(f, fbm.signals.at("status_enabled")), fb.status & 1);
    EXPECT_EQ(dbc_value(f, fbm.signals.at("status_fault")), (fb.status >> 1) & 1);
    EXPECT_EQ(dbc_value(f, fbm.signals.at("status_watchdog")), (fb.status >> 2) & 1);
    EXPECT_EQ(dbc_value(f, fbm.signals.at("status_command_refused")), (fb.status >> 3) & 1);
    EXPECT_EQ(dbc_value(f, fbm.signals.at("feedback_counter")), fb.counter);
  }
  const Frame s = codec.encode(model::SyncMsg{200});
  EXPECT_EQ(dbc_value(s, dbc.at("SYNC").signals.at("sync_counter")), 200);
  // The DBC ranges are the codec's.
  const auto& dt = dbc.at("DRIVE_COMMAND").signals.at("drive_torque");
  EXPECT_NEAR(dt.max, kTorqueMax, 1e-9);
  EXPECT_NEAR(dt.min, kTorqueMin, 1e-9);
  EXPECT_EQ(dt.factor, kTorqueScale);
  const auto& sp = dbc.at("DRIVE_FEEDBACK").signals.at("speed");
  EXPECT_NEAR(sp.max, kSpeedMax, 1e-9);
  EXPECT_EQ(sp.factor, kSpeedScale);
}

}  // namespace
}  // namespace wtsim::can
