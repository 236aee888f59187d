// The CANopen master against a scripted drive: the drive's answers are standard frames written
// out by hand here (CiA 301 SDO, NMT, heartbeat, EMCY; CiA 402 statuswords in TPDO1), not the
// project's device code, and every frame the master sends is checked, byte for byte, in order.

#include "../support/frames.hpp"
#include "wtsim/canopen/master.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "common.hpp"

namespace wtsim::canopen {
namespace {

using test::Bytes;
using test::bytes;
using test::frame;

using ::testing::HasSubstr;
using Bytes = std::vector<std::uint8_t>;
using test::kMs;
constexpr std::int64_t kCycle = 40 * kMs;

// Statuswords as a CST drive sends them (bit 4 voltage enabled, bit 9 remote, bit 12 "drive
// follows the command value" in Operation enabled, bit 5 quick stop where the state has it).
constexpr std::uint16_t kSwSwitchOnDisabled = 0x0250;
constexpr std::uint16_t kSwReadyToSwitchOn = 0x0231;
constexpr std::uint16_t kSwSwitchedOn = 0x0233;
constexpr std::uint16_t kSwOperationEnabled = 0x1237;
constexpr std::uint16_t kSwFault = 0x0218;

std::string show(const can::Frame& f) {
  char b[8];
  std::snprintf(b, sizeof b, "%03X:", static_cast<unsigned>(f.id));
  std::string s = b;
  for (std::size_t i = 0; i < f.len; ++i) {
    std::snprintf(b, sizeof b, " %02X", static_cast<unsigned>(f.data[i]));
    s += b;
  }
  return s;
}

// TPDO1 of the default mapping: statusword u16, velocity actual i32, torque actual i16.
can::Frame tpdo(std::uint8_t node, std::uint16_t sw, std::int32_t vel = 0, std::int16_t tq = 0) {
  const auto v = static_cast<std::uint32_t>(vel);
  const auto t = static_cast<std::uint16_t>(tq);
  return frame(0x180u + node,
               {static_cast<std::uint8_t>(sw), static_cast<std::uint8_t>(sw >> 8),
                static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v >> 8),
                static_cast<std::uint8_t>(v >> 16), static_cast<std::uint8_t>(v >> 24),
                static_cast<std::uint8_t>(t), static_cast<std::uint8_t>(t >> 8)});
}

NodePlan plan(std::uint8_t id = 1) {
  NodePlan p;
  p.node_id = id;
  p.heartbeat_producer_ms = 100;
  p.heartbeat_consumer_ms = 300;
  p.units.rated_torque_nm = 100.0;
  p.units.max_torque_permille = 1000;
  return p;
}

MasterConfig config(std::vector<NodePlan> nodes) {
  MasterConfig c;
  c.nodes = std::move(nodes);
  c.heartbeat_ms = 0;  // the master's own heartbeat is tested on its own
  return c;
}

// The master, a clock and the frames it sent.
struct Rig {
  explicit Rig(const MasterConfig& c) : m(c) {}
  Master m;
  std::int64_t now = 0;
  std::deque<can::Frame> out;
  std::vector<std::string> log;  // every frame sent, in order

  void drain() {
    can::Frame f;
    while (m.pop_frame(f)) {
      out.push_back(f);
      log.push_back(show(f));
    }
  }
  std::string next() {
    drain();
    if (out.empty()) return "(nothing)";
    const can::Frame f = out.front();
    out.pop_front();
    return show(f);
  }
  void clear() {
    drain();
    out.clear();
  }
  bool idle() {
    drain();
    return out.empty();
  }
  void feed(const can::Frame& f) { m.on_frame(f, now); }
  void feed(std::uint32_t id, const Bytes& b) { feed(frame(id, b)); }
  // Expect `request` next, then answer it.
  void sdo(const std::string& request, const Bytes& answer, std::uint8_t node = 1) {
    EXPECT_EQ(next(), request);
    now += kMs;
    feed(0x580u + node, answer);
  }
  // One cycle of one node: SYNC out, the drive's TPDO1 in, the RPDO1 out (returned).
  std::string cycle(std::uint16_t sw, std::int16_t target = 0, std::int32_t vel = 0,
                    std::int16_t tq = 0) {
    now += kCycle;
    m.begin_cycle(now);
    EXPECT_EQ(next(), "080:");
    feed(tpdo(1, sw, vel, tq));
    const std::int16_t t[1] = {target};
    m.finish_cycle(t, now + 2 * kMs);
    const std::string r = next();
    EXPECT_TRUE(idle());
    return r;
  }
};

void bring_up(Rig& r) {
  r.m.start(r.now);
  EXPECT_EQ(r.next(), "000: 82 00");
  r.feed(0x701, {0x00});
  r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
  r.sdo("601: 2F 60 60 00 0A 00 00 00", {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0});
  r.sdo("601: 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(r.next(), "000: 01 01");
  EXPECT_EQ(r.cycle(kSwSwitchOnDisabled), "201: 06 00 00 00");
  EXPECT_EQ(r.cycle(kSwReadyToSwitchOn), "201: 07 00 00 00");
  EXPECT_EQ(r.cycle(kSwSwitchedOn), "201: 0F 00 00 00");
  EXPECT_EQ(r.cycle(kSwOperationEnabled), "201: 0F 00 00 00");
  ASSERT_TRUE(r.m.ready()) << to_string(r.m.phase()) << ": " << describe(r.m.error());
}

// The target torque bytes of every RPDO1 sent so far are zero.
bool no_torque_sent(const Rig& r) {
  for (const std::string& s : r.log) {
    if (s.rfind("201:", 0) == 0 && s.substr(11) != "00 00") return false;
  }
  return true;
}

TEST(canopen_Master, StartUpSendsTheStandardFramesInOrder) {
  NodePlan p = plan();
  p.identity = DriveIdentity{0x0000ABCD, 0x00001234};
  p.sdo_writes = {SdoWrite{0x6072, 0, 2, 1000}, SdoWrite{0x605A, 0, 2, 0xFFFF}};
  Rig r(config({p}));
  EXPECT_EQ(r.m.phase(), MasterPhase::kIdle);
  r.m.start(0);
  EXPECT_EQ(r.m.phase(), MasterPhase::kWaitBootUp);
  EXPECT_EQ(r.next(), "000: 82 00");  // NMT reset communication, all nodes
  EXPECT_TRUE(r.idle());
  r.now = 3 * kMs;
  r.feed(0x701, {0x7F});  // a heartbeat from before the reset is no boot-up
  EXPECT_TRUE(r.idle());
  r.feed(0x701, {0x00});  // boot-up
  EXPECT_EQ(r.m.phase(), MasterPhase::kConfiguring);
  // 0x1000 device type: 0x00020192 (402 + additional information).
  r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
  r.sdo("601: 40 18 10 01 00 00 00 00", {0x43, 0x18, 0x10, 0x01, 0xCD, 0xAB, 0x00, 0x00});
  r.sdo("601: 40 18 10 02 00 00 00 00", {0x43, 0x18, 0x10, 0x02, 0x34, 0x12, 0x00, 0x00});
  r.sdo("601: 2F 60 60 00 0A 00 00 00", {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0});  // CST
  r.sdo("601: 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});  // 100 ms
  r.sdo("601: 2B 72 60 00 E8 03 00 00", {0x60, 0x72, 0x60, 0x00, 0, 0, 0, 0});  // extra writes
  r.sdo("601: 2B 5A 60 00 FF FF 00 00", {0x60, 0x5A, 0x60, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(r.next(), "000: 01 01");  // NMT start node 1
  EXPECT_TRUE(r.idle());
  EXPECT_EQ(r.m.phase(), MasterPhase::kEnabling);

  // The controller asks for 50 % torque all along: nothing but 0 until Operation enabled.
  EXPECT_EQ(r.cycle(kSwSwitchOnDisabled, 500), "201: 06 00 00 00");  // shutdown
  EXPECT_EQ(r.cycle(kSwReadyToSwitchOn, 500), "201: 07 00 00 00");   // switch on
  EXPECT_EQ(r.cycle(kSwSwitchedOn, 500), "201: 0F 00 00 00");        // enable operation
  EXPECT_FALSE(r.m.ready());
  EXPECT_EQ(r.cycle(kSwOperationEnabled, 500), "201: 0F 00 00 00");
  EXPECT_TRUE(r.m.ready());
  EXPECT_TRUE(no_torque_sent(r));
  EXPECT_FALSE(r.m.failed());

  // Ready: the targets go out, clamped to ±max_torque_permille (counted).
  EXPECT_EQ(r.cycle(kSwOperationEnabled, 100, 1'500'000, 250), "201: 0F 00 64 00");
  EXPECT_EQ(r.cycle(kSwOperationEnabled, -5000), "201: 0F 00 18 FC");  // -1000
  EXPECT_EQ(r.m.status(0).clamped_targets, 1u);
  EXPECT_EQ(r.m.status(0).target_permille, -1000);

  // The TPDO1 feedback, in the controller's units: 1 500 000 × 0.001 min⁻¹ = 1500 min⁻¹.
  r.now += kCycle;
  r.m.begin_cycle(r.now);
  EXPECT_FALSE(r.m.feedback(0).fresh);
  r.feed(tpdo(1, kSwOperationEnabled, 1'500'000, 250));
  const NodeFeedback& fb = r.m.feedback(0);
  EXPECT_TRUE(fb.fresh);
  EXPECT_EQ(fb.velocity_raw, 1'500'000);
  EXPECT_NEAR(fb.velocity_radps, 1500.0 * 2.0 * std::numbers::pi / 60.0, 1e-9);
  EXPECT_EQ(fb.torque_permille, 250);
  EXPECT_DOUBLE_EQ(fb.torque_nm, 25.0);
  EXPECT_EQ(r.m.status(0).drive_state, DriveState::kOperationEnabled);
}

TEST(canopen_Master, RemapsThePdosByTheStandardSequenceAndUsesTheMapping) {
  NodePlan p = plan();
  p.pdo_mapping.configure = true;
  p.pdo_mapping.rpdo1 = {pdo_map_entry(0x6071, 0, 16), pdo_map_entry(0x6040, 0, 16)};
  p.pdo_mapping.tpdo1 = {pdo_map_entry(0x606C, 0, 32), pdo_map_entry(0x6041, 0, 16)};
  Rig r(config({p}));
  r.m.start(0);
  EXPECT_EQ(r.next(), "000: 82 00");
  r.feed(0x701, {0x00});
  const Bytes ok1400 = {0x60, 0x00, 0x14, 0x01, 0, 0, 0, 0};
  r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x00, 0x00});
  r.sdo("601: 2F 60 60 00 0A 00 00 00", {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0});
  // RPDO1: not valid, synchronous, sub0 = 0, the entries, sub0 = 2, valid.
  r.sdo("601: 23 00 14 01 01 02 00 80", ok1400);
  r.sdo("601: 2F 00 14 02 01 00 00 00", {0x60, 0x00, 0x14, 0x02, 0, 0, 0, 0});
  r.sdo("601: 2F 00 16 00 00 00 00 00", {0x60, 0x00, 0x16, 0x00, 0, 0, 0, 0});
  r.sdo("601: 23 00 16 01 10 00 71 60", {0x60, 0x00, 0x16, 0x01, 0, 0, 0, 0});
  r.sdo("601: 23 00 16 02 10 00 40 60", {0x60, 0x00, 0x16, 0x02, 0, 0, 0, 0});
  r.sdo("601: 2F 00 16 00 02 00 00 00", {0x60, 0x00, 0x16, 0x00, 0, 0, 0, 0});
  r.sdo("601: 23 00 14 01 01 02 00 00", ok1400);
  // TPDO1 likewise.
  r.sdo("601: 23 00 18 01 81 01 00 80", {0x60, 0x00, 0x18, 0x01, 0, 0, 0, 0});
  r.sdo("601: 2F 00 18 02 01 00 00 00", {0x60, 0x00, 0x18, 0x02, 0, 0, 0, 0});
  r.sdo("601: 2F 00 1A 00 00 00 00 00", {0x60, 0x00, 0x1A, 0x00, 0, 0, 0, 0});
  r.sdo("601: 23 00 1A 01 20 00 6C 60", {0x60, 0x00, 0x1A, 0x01, 0, 0, 0, 0});
  r.sdo("601: 23 00 1A 02 10 00 41 60", {0x60, 0x00, 0x1A, 0x02, 0, 0, 0, 0});
  r.sdo("601: 2F 00 1A 00 02 00 00 00", {0x60, 0x00, 0x1A, 0x00, 0, 0, 0, 0});
  r.sdo("601: 23 00 18 01 81 01 00 00", {0x60, 0x00, 0x18, 0x01, 0, 0, 0, 0});
  r.sdo("601: 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(r.next(), "000: 01 01");

  // The new layout: TPDO1 = velocity i32, statusword u16 (6 bytes); RPDO1 = torque, controlword.
  auto cycle = [&](std::uint16_t sw, std::int16_t target) {
    r.now += kCycle;
    r.m.begin_cycle(r.now);
    EXPECT_EQ(r.next(), "080:");
    r.feed(0x181, {0x10, 0x27, 0x00, 0x00, static_cast<std::uint8_t>(sw),
                   static_cast<std::uint8_t>(sw >> 8)});
    const std::int16_t t[1] = {target};
    r.m.finish_cycle(t, r.now);
    return r.next();
  };
  EXPECT_EQ(cycle(kSwSwitchOnDisabled, 0), "201: 00 00 06 00");
  EXPECT_EQ(cycle(kSwReadyToSwitchOn, 0), "201: 00 00 07 00");
  EXPECT_EQ(cycle(kSwSwitchedOn, 0), "201: 00 00 0F 00");
  EXPECT_EQ(cycle(kSwOperationEnabled, 0), "201: 00 00 0F 00");
  EXPECT_TRUE(r.m.ready());
  EXPECT_EQ(cycle(kSwOperationEnabled, 300), "201: 2C 01 0F 00");
  EXPECT_EQ(r.m.feedback(0).velocity_raw, 10000);
  EXPECT_FALSE(r.m.feedback(0).has_torque);

  // A TPDO1 of another length is not used, and counted.
  r.feed(tpdo(1, kSwFault));
  EXPECT_EQ(r.m.status(0).tpdo_length_errors, 1u);
  EXPECT_FALSE(r.m.status(0).fault);
}

TEST(canopen_Master, AnSdoAbortNamesNodeObjectCodeAndTextAndNoTorqueIsSent) {
  Rig r(config({plan()}));
  r.m.start(0);
  EXPECT_EQ(r.next(), "000: 82 00");
  r.feed(0x701, {0x00});
  r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
  // The drive refuses CST: abort 0x06090030 on 6060:00.
  r.sdo("601: 2F 60 60 00 0A 00 00 00", {0x80, 0x60, 0x60, 0x00, 0x30, 0x00, 0x09, 0x06});
  ASSERT_TRUE(r.m.failed());
  EXPECT_EQ(r.m.phase(), MasterPhase::kFailed);
  const MasterError& e = r.m.error();
  EXPECT_EQ(e.kind, MasterErrorKind::kSdoAbort);
  EXPECT_EQ(e.node, 1);
  EXPECT_EQ(e.step, StartupStep::kConfigure);
  EXPECT_EQ(e.index, 0x6060);
  EXPECT_EQ(e.subindex, 0);
  EXPECT_EQ(e.abort_code, 0x06090030u);
  EXPECT_FALSE(e.aborted_by_master);
  EXPECT_STREQ(e.abort_text(), abort_text(0x06090030));
  const std::string d = describe(e);
  EXPECT_THAT(d, HasSubstr("node 1: configure: SDO download 6060:00 = 10"));
  EXPECT_THAT(d, HasSubstr("aborted by the drive: 0x06090030 (" +
                           std::string(abort_text(0x06090030)) + ")"));

  // Nothing more: no NMT start, no SYNC, no RPDO, whatever the owner calls.
  for (int k = 0; k < 10; ++k) {
    r.now += kCycle;
    r.m.begin_cycle(r.now);
    const std::int16_t t[1] = {500};
    r.m.finish_cycle(t, r.now);
    r.m.poll(r.now);
  }
  EXPECT_TRUE(r.idle());
  EXPECT_TRUE(no_torque_sent(r));
  for (const std::string& s : r.log) EXPECT_NE(s.substr(0, 4), "201:");
  // A stop before NMT start just ends.
  r.m.begin_stop(r.now);
  EXPECT_TRUE(r.idle());
  EXPECT_EQ(r.m.phase(), MasterPhase::kStopped);
  EXPECT_EQ(r.m.error().kind, MasterErrorKind::kSdoAbort);
}

TEST(canopen_Master, ADriveThatNeverBootsTimesOut) {
  Rig r(config({plan()}));
  r.m.start(0);
  EXPECT_EQ(r.next(), "000: 82 00");
  r.m.poll(4999 * kMs);
  EXPECT_FALSE(r.m.failed());
  r.m.poll(5000 * kMs);
  ASSERT_TRUE(r.m.failed());
  EXPECT_EQ(r.m.error().kind, MasterErrorKind::kBootUpTimeout);
  EXPECT_EQ(r.m.error().step, StartupStep::kBootUp);
  EXPECT_EQ(r.m.error().node, 1);
  EXPECT_EQ(describe(r.m.error()),
            "node 1: boot-up: no boot-up (0x701 [00]) within 5000 ms of the NMT reset "
            "communication");
  EXPECT_TRUE(r.idle());

  // Two nodes reset one by one; node 2 stays silent and is the one named.
  MasterConfig c = config({plan(1), plan(2)});
  c.broadcast_reset = false;
  Rig r2(c);
  r2.m.start(0);
  EXPECT_EQ(r2.next(), "000: 82 01");
  EXPECT_EQ(r2.next(), "000: 82 02");
  r2.feed(0x701, {0x00});
  EXPECT_TRUE(r2.idle());  // no SDO before every node has booted
  r2.m.begin_cycle(5000 * kMs);
  ASSERT_TRUE(r2.m.failed());
  EXPECT_EQ(r2.m.error().node, 2);
  EXPECT_EQ(r2.m.error().kind, MasterErrorKind::kBootUpTimeout);
}

TEST(canopen_Master, AWrongDeviceTypeOrIdentityIsAClearError) {
  {
    Rig r(config({plan()}));
    r.m.start(0);
    r.next();
    r.feed(0x701, {0x00});
    r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x91, 0x01, 0x02, 0x00});
    ASSERT_TRUE(r.m.failed());
    const MasterError& e = r.m.error();
    EXPECT_EQ(e.kind, MasterErrorKind::kWrongValue);
    EXPECT_EQ(e.step, StartupStep::kDeviceType);
    EXPECT_EQ(e.index, 0x1000);
    EXPECT_EQ(e.found, 0x00020191u);
    EXPECT_EQ(describe(e),
              "node 1: device type: 1000:00 is 0x00020191 (profile 401), expected profile 402 "
              "in the low 16 bits");
    EXPECT_TRUE(r.idle());
  }
  {
    NodePlan p = plan(3);
    p.identity = DriveIdentity{0x000000AB, 0x00000001};
    Rig r(config({p}));
    r.m.start(0);
    r.next();
    r.feed(0x703, {0x00});
    r.sdo("603: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x00, 0x00}, 3);
    r.sdo("603: 40 18 10 01 00 00 00 00", {0x43, 0x18, 0x10, 0x01, 0xAC, 0x00, 0x00, 0x00}, 3);
    ASSERT_TRUE(r.m.failed());
    EXPECT_EQ(r.m.error().step, StartupStep::kIdentity);
    EXPECT_EQ(describe(r.m.error()),
              "node 3: identity: 1018:01 is 0x000000AC, expected 0x000000AB");
  }
  {
    // A product code read with the wrong length (2 bytes, 0x4B).
    NodePlan p = plan();
    p.identity = DriveIdentity{0x000000AB, 0x00000001};
    Rig r(config({p}));
    r.m.start(0);
    r.next();
    r.feed(0x701, {0x00});
    r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x00, 0x00});
    r.sdo("601: 40 18 10 01 00 00 00 00", {0x43, 0x18, 0x10, 0x01, 0xAB, 0x00, 0x00, 0x00});
    r.sdo("601: 40 18 10 02 00 00 00 00", {0x4B, 0x18, 0x10, 0x02, 0x01, 0x00, 0x00, 0x00});
    ASSERT_TRUE(r.m.failed());
    EXPECT_EQ(r.m.error().kind, MasterErrorKind::kSdoLength);
    EXPECT_THAT(describe(r.m.error()),
                HasSubstr("SDO upload 1018:02: the drive answered 2 bytes, expected 4"));
  }
  {
    // The rated torque read back differs from the drive file's.
    NodePlan p = plan();
    p.verify_rated_torque = true;  // 100 N m = 100000 mN m
    Rig r(config({p}));
    r.m.start(0);
    r.next();
    r.feed(0x701, {0x00});
    r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x00, 0x00});
    r.sdo("601: 40 76 60 00 00 00 00 00", {0x43, 0x76, 0x60, 0x00, 0x50, 0xC3, 0x00, 0x00});
    ASSERT_TRUE(r.m.failed());
    EXPECT_EQ(r.m.error().step, StartupStep::kRatedTorque);
    EXPECT_THAT(describe(r.m.error()),
                HasSubstr("6076:00 is 0x0000C350 (50000 mN m), expected 100000 mN m"));
  }
  {
    // The velocity unit (0x60A9) is 0.01 min^-1 (0xFEB44700), the drive file says 0.001.
    NodePlan p = plan();
    p.verify_velocity_unit = true;
    Rig r(config({p}));
    r.m.start(0);
    r.next();
    r.feed(0x701, {0x00});
    r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x00, 0x00});
    r.sdo("601: 40 A9 60 00 00 00 00 00", {0x43, 0xA9, 0x60, 0x00, 0x00, 0x47, 0xB4, 0xFE});
    ASSERT_TRUE(r.m.failed());
    EXPECT_EQ(r.m.error().step, StartupStep::kVelocityUnit);
    EXPECT_THAT(describe(r.m.error()),
                HasSubstr("node 1: velocity unit: 60A9:00 is 0xFEB44700, expected 0xFDB44700"));
    // A unit that is no power of ten cannot be checked: refused at setup.
    p.units.velocity_unit_rpm = 0.002;
    EXPECT_THROW(validate(p), std::invalid_argument);
  }
}

TEST(canopen_Master, AnUnansweredSdoTimesOutAndIsAborted) {
  Rig r(config({plan()}));
  r.m.start(0);
  r.next();
  r.now = kMs;
  r.feed(0x701, {0x00});
  EXPECT_EQ(r.next(), "601: 40 00 10 00 00 00 00 00");
  r.m.poll(kMs + 499 * kMs);
  EXPECT_FALSE(r.m.failed());
  r.m.poll(kMs + 500 * kMs);
  ASSERT_TRUE(r.m.failed());
  EXPECT_EQ(r.next(), "601: 80 00 10 00 00 00 04 05");  // abort 0x05040000
  EXPECT_EQ(r.m.error().kind, MasterErrorKind::kSdoTimeout);
  EXPECT_EQ(describe(r.m.error()),
            "node 1: device type: SDO upload 1000:00: no answer within 500 ms (abort 0x05040000 "
            "sent)");
}

TEST(canopen_Master, ADriveInFaultFailsTheStartUpUnlessAResetWasAskedFor) {
  {
    Rig r(config({plan()}));
    r.m.start(0);
    r.next();
    r.feed(0x701, {0x00});
    r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
    r.sdo("601: 2F 60 60 00 0A 00 00 00", {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0});
    r.feed(0x081, {0x10, 0x23, 0x03, 0, 0, 0, 0, 0});  // EMCY 0x2310 before the start
    r.sdo("601: 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});
    EXPECT_EQ(r.next(), "000: 01 01");
    EXPECT_EQ(r.cycle(kSwFault), "201: 00 00 00 00");
    ASSERT_TRUE(r.m.failed());
    EXPECT_EQ(r.m.error().kind, MasterErrorKind::kDriveFault);
    EXPECT_EQ(describe(r.m.error()),
              "node 1: enable (CiA 402): 6041:00 statusword 0x0218 (fault), last EMCY 0x2310; "
              "clear it with a fault reset (--reset-drive-fault)");
    // After NMT start a failed master keeps the drive off: disable voltage, torque 0.
    EXPECT_EQ(r.cycle(kSwFault, 700), "201: 00 00 00 00");
    // and the stop ends with NMT enter pre-operational.
    r.m.begin_stop(r.now);
    r.now += kCycle;
    r.m.begin_cycle(r.now);
    EXPECT_EQ(r.next(), "080:");
    r.feed(tpdo(1, kSwFault));
    r.m.finish_cycle({}, r.now);
    EXPECT_EQ(r.next(), "000: 80 01");
    EXPECT_TRUE(r.m.stopped());
    EXPECT_EQ(r.m.error().kind, MasterErrorKind::kDriveFault);  // the first error is kept
  }
  {
    Rig r(config({plan()}));
    r.m.start(0);
    ASSERT_TRUE(r.m.request_fault_reset(0));  // --reset-drive-fault
    EXPECT_FALSE(r.m.request_fault_reset(1));
    r.next();
    r.feed(0x701, {0x00});
    r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
    r.sdo("601: 2F 60 60 00 0A 00 00 00", {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0});
    r.sdo("601: 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});
    EXPECT_EQ(r.next(), "000: 01 01");
    EXPECT_EQ(r.cycle(kSwFault), "201: 80 00 00 00");  // the rising edge of bit 7
    EXPECT_EQ(r.cycle(kSwFault), "201: 00 00 00 00");  // the drive still reports Fault
    EXPECT_FALSE(r.m.failed());
    EXPECT_EQ(r.cycle(kSwSwitchOnDisabled), "201: 06 00 00 00");
    EXPECT_EQ(r.cycle(kSwReadyToSwitchOn), "201: 07 00 00 00");
    EXPECT_EQ(r.cycle(kSwSwitchedOn), "201: 0F 00 00 00");
    EXPECT_EQ(r.cycle(kSwOperationEnabled), "201: 0F 00 00 00");
    EXPECT_TRUE(r.m.ready());
  }
}

TEST(canopen_Master, ADriveStuckInAStateTimesOut) {
  Rig r(config({plan()}));
  bring_up(r);  // for the frames; then a fresh start with a drive that never leaves 0x0250
  r.m.start(r.now);
  r.next();
  r.feed(0x701, {0x00});
  r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
  r.sdo("601: 2F 60 60 00 0A 00 00 00", {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0});
  r.sdo("601: 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(r.next(), "000: 01 01");
  int cycles = 0;
  while (!r.m.failed() && cycles < 100) {
    r.now += kCycle;
    r.m.begin_cycle(r.now);
    if (r.m.failed()) break;
    EXPECT_EQ(r.next(), "080:");
    r.feed(tpdo(1, kSwSwitchOnDisabled));
    r.m.finish_cycle({}, r.now);
    EXPECT_EQ(r.next(), "201: 06 00 00 00");
    ++cycles;
  }
  ASSERT_TRUE(r.m.failed());
  EXPECT_EQ(cycles, 25);  // the first statusword at +40 ms, the timeout 1 s later
  EXPECT_EQ(r.m.error().kind, MasterErrorKind::kStateTimeout);
  EXPECT_EQ(describe(r.m.error()),
            "node 1: enable (CiA 402): 6041:00 statusword 0x0250 (switch on disabled) for 1000 "
            "ms, controlword 0x0006 sent");

  // A drive that never sends its TPDO1. (The failed master went on with SYNC and RPDO.)
  r.clear();
  r.m.start(r.now);
  r.next();
  r.feed(0x701, {0x00});
  r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
  r.sdo("601: 2F 60 60 00 0A 00 00 00", {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0});
  r.sdo("601: 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});
  EXPECT_EQ(r.next(), "000: 01 01");
  const std::int64_t started = r.now;
  while (!r.m.failed() && r.now < started + 2000 * kMs) {
    r.now += kCycle;
    r.m.begin_cycle(r.now);
    r.m.finish_cycle({}, r.now);
  }
  EXPECT_EQ(r.m.error().kind, MasterErrorKind::kNoTpdo);
  EXPECT_EQ(r.now - started, 1000 * kMs);
  EXPECT_THAT(describe(r.m.error()), HasSubstr("no TPDO1 (0x181) within 1000 ms of NMT start"));
}

TEST(canopen_Master, HeartbeatLossDuringTheCycleIsAnEventAndZeroesTheTorque) {
  Rig r(config({plan()}));
  bring_up(r);
  MasterEvent ev;
  while (r.m.pop_event(ev)) {
  }
  r.feed(0x701, {0x05});  // the drive's heartbeat: the consumer watches it from now (300 ms)
  const std::int64_t last = r.now;
  EXPECT_EQ(r.cycle(kSwOperationEnabled, 200), "201: 0F 00 C8 00");
  while (r.now + kCycle - last <= 300 * kMs) {
    r.cycle(kSwOperationEnabled, 200);
    EXPECT_FALSE(r.m.status(0).heartbeat_lost);
  }
  EXPECT_EQ(r.cycle(kSwOperationEnabled, 200), "201: 0F 00 00 00");  // lost: no torque
  EXPECT_TRUE(r.m.status(0).heartbeat_lost);
  ASSERT_TRUE(r.m.pop_event(ev));
  EXPECT_EQ(ev.kind, MasterEventKind::kHeartbeatLost);
  EXPECT_EQ(ev.node, 1);
  EXPECT_FALSE(r.m.pop_event(ev));
  EXPECT_TRUE(r.m.ready());  // the controller's protection decides; the master reports

  r.feed(0x701, {0x05});
  ASSERT_TRUE(r.m.pop_event(ev));
  EXPECT_EQ(ev.kind, MasterEventKind::kHeartbeatBack);
  EXPECT_FALSE(r.m.status(0).heartbeat_lost);
  EXPECT_EQ(r.cycle(kSwOperationEnabled, 200), "201: 0F 00 C8 00");

  // The drive drops to pre-operational: left operational, once.
  r.feed(0x701, {0x7F});
  ASSERT_TRUE(r.m.pop_event(ev));
  EXPECT_EQ(ev.kind, MasterEventKind::kLeftOperational);
  ASSERT_TRUE(r.m.pop_event(ev));
  EXPECT_EQ(ev.kind, MasterEventKind::kUnexpectedNmtState);
  EXPECT_EQ(ev.nmt, NmtState::kPreOperational);
  EXPECT_TRUE(r.m.status(0).left_operational);
  EXPECT_EQ(r.m.status(0).nmt, NmtState::kPreOperational);

  // A boot-up: the drive reset; no torque for it.
  r.feed(0x701, {0x00});
  ASSERT_TRUE(r.m.pop_event(ev));
  EXPECT_EQ(ev.kind, MasterEventKind::kBootUp);
  EXPECT_TRUE(r.m.status(0).reset_seen);
  r.now += kCycle;
  r.m.begin_cycle(r.now);
  EXPECT_EQ(r.next(), "080:");
  const std::int16_t t[1] = {200};
  r.m.finish_cycle(t, r.now);
  EXPECT_EQ(r.next(), "201: 00 00 00 00");
}

TEST(canopen_Master, AnEmcyIsRecordedWithItsCodeRegisterAndCount) {
  Rig r(config({plan()}));
  bring_up(r);
  r.feed(0x081, {0x10, 0x23, 0x03, 0x11, 0x22, 0x33, 0x44, 0x55});  // 0x2310, current + generic
  MasterEvent ev;
  ASSERT_TRUE(r.m.pop_event(ev));
  EXPECT_EQ(ev.kind, MasterEventKind::kEmcy);
  EXPECT_EQ(ev.node, 1);
  EXPECT_EQ(ev.emcy.error_code, 0x2310);
  EXPECT_EQ(ev.emcy.error_register, 0x03);
  EXPECT_EQ(ev.emcy.manufacturer[4], 0x55);
  const NodeStatus& s = r.m.status(0);
  EXPECT_EQ(s.emcy_count, 1u);
  EXPECT_EQ(s.last_emcy.error_code, 0x2310);
  EXPECT_EQ(s.emcy_history[0].emcy.error_code, 0x2310);
  EXPECT_EQ(s.emcy_history[0].time_ns, r.now);
  // A short EMCY is no EMCY.
  r.feed(0x081, {0x10, 0x23});
  EXPECT_EQ(s.emcy_count, 1u);
  // The history keeps the last kEmcyHistory, the count all of them.
  for (std::uint16_t k = 0; k < 10; ++k) {
    r.feed(0x081, {static_cast<std::uint8_t>(k), 0x42, 0x09, 0, 0, 0, 0, 0});
  }
  EXPECT_EQ(s.emcy_count, 11u);
  EXPECT_EQ(s.last_emcy.error_code, 0x4209);
  EXPECT_EQ(s.emcy_history[(s.emcy_count - 1) % kEmcyHistory].emcy.error_code, 0x4209);
  EXPECT_EQ(s.emcy_history[(s.emcy_count - kEmcyHistory) % kEmcyHistory].emcy.error_code, 0x4202);
  // Not ours (node 5) and not for the master.
  EXPECT_FALSE(r.m.on_frame(frame(0x085, {0, 0x10, 0x01, 0, 0, 0, 0, 0}), r.now));
}

TEST(canopen_Master, AStatuswordFaultIsAnEventAndTheResetGivesTheEdgeThenRecovers) {
  Rig r(config({plan()}));
  bring_up(r);
  MasterEvent ev;
  EXPECT_EQ(r.cycle(kSwOperationEnabled, 300), "201: 0F 00 2C 01");
  // Fault reaction active (0x021F), then Fault (0x0218).
  EXPECT_EQ(r.cycle(0x021F, 300), "201: 00 00 00 00");
  ASSERT_TRUE(r.m.pop_event(ev));
  EXPECT_EQ(ev.kind, MasterEventKind::kFault);
  EXPECT_EQ(ev.statusword, 0x021F);
  EXPECT_TRUE(r.m.status(0).fault);
  EXPECT_EQ(r.cycle(kSwFault, 300), "201: 00 00 00 00");
  EXPECT_FALSE(r.m.pop_event(ev));                        // one event for one fault
  EXPECT_EQ(r.cycle(kSwFault, 300), "201: 00 00 00 00");  // held off until asked

  ASSERT_TRUE(r.m.request_fault_reset(0));
  EXPECT_EQ(r.cycle(kSwFault, 300), "201: 80 00 00 00");  // rising edge of bit 7
  EXPECT_EQ(r.cycle(kSwFault, 300), "201: 00 00 00 00");  // bit 7 low again
  EXPECT_EQ(r.cycle(kSwSwitchOnDisabled, 300), "201: 06 00 00 00");
  ASSERT_TRUE(r.m.pop_event(ev));
  EXPECT_EQ(ev.kind, MasterEventKind::kFaultCleared);
  EXPECT_TRUE(r.m.status(0).recovering);
  EXPECT_EQ(r.cycle(kSwReadyToSwitchOn, 300), "201: 07 00 00 00");
  EXPECT_EQ(r.cycle(kSwSwitchedOn, 300), "201: 0F 00 00 00");
  EXPECT_EQ(r.cycle(kSwOperationEnabled, 300), "201: 0F 00 00 00");  // reached: torque next
  EXPECT_FALSE(r.m.status(0).recovering);
  EXPECT_EQ(r.cycle(kSwOperationEnabled, 300), "201: 0F 00 2C 01");

  // Leaving Operation enabled without a fault (e.g. a local quick stop): an event, and the
  // master does not enable the drive again on its own.
  EXPECT_EQ(r.cycle(0x0217, 300), "201: 00 00 00 00");  // quick stop active → disable voltage
  ASSERT_TRUE(r.m.pop_event(ev));
  EXPECT_EQ(ev.kind, MasterEventKind::kLeftOperationEnabled);
  EXPECT_EQ(r.cycle(kSwSwitchOnDisabled, 300), "201: 00 00 00 00");
  EXPECT_EQ(r.cycle(kSwSwitchOnDisabled, 300), "201: 00 00 00 00");
}

TEST(canopen_Master, TheCleanStopZeroesTheTorqueThenDisablesAndShutsDown) {
  Rig r(config({plan()}));
  bring_up(r);
  EXPECT_EQ(r.cycle(kSwOperationEnabled, 400), "201: 0F 00 90 01");
  r.m.begin_stop(r.now);
  EXPECT_EQ(r.m.phase(), MasterPhase::kStopping);
  EXPECT_EQ(r.cycle(kSwOperationEnabled, 400), "201: 0F 00 00 00");  // torque 0, still enabled
  EXPECT_EQ(r.cycle(kSwOperationEnabled, 400), "201: 07 00 00 00");  // disable operation
  EXPECT_EQ(r.cycle(kSwSwitchedOn, 400), "201: 06 00 00 00");        // shutdown
  r.now += kCycle;
  r.m.begin_cycle(r.now);
  EXPECT_EQ(r.next(), "080:");
  r.feed(tpdo(1, kSwReadyToSwitchOn));
  const std::int16_t t[1] = {400};
  r.m.finish_cycle(t, r.now);
  EXPECT_EQ(r.next(), "000: 80 01");  // NMT enter pre-operational
  EXPECT_TRUE(r.idle());
  EXPECT_TRUE(r.m.stopped());
  EXPECT_FALSE(r.m.failed());
  // Nothing more.
  r.now += kCycle;
  r.m.begin_cycle(r.now);
  r.m.finish_cycle(t, r.now);
  EXPECT_TRUE(r.idle());
}

TEST(canopen_Master, TwoNodesAreConfiguredInTurnAndCycledTogether) {
  MasterConfig c = config({plan(1), plan(2)});
  c.heartbeat_ms = 100;
  c.node_id = 0x10;
  c.sync_counter_overflow = 3;
  Rig r(c);
  r.m.start(0);
  EXPECT_EQ(r.next(), "000: 82 00");
  EXPECT_EQ(r.next(), "710: 05");  // the master's heartbeat, operational
  r.feed(0x702, {0x00});
  r.feed(0x701, {0x00});
  for (std::uint8_t n : {1, 2}) {
    const std::string req = n == 1 ? "601:" : "602:";
    r.sdo(req + " 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}, n);
    r.sdo(req + " 2F 60 60 00 0A 00 00 00", {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0}, n);
    r.sdo(req + " 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}, n);
  }
  EXPECT_EQ(r.next(), "000: 01 01");
  EXPECT_EQ(r.next(), "000: 01 02");
  EXPECT_TRUE(r.idle());
  // Node 2 walks up; node 1 follows a cycle behind. Each gets the controlword of its own
  // statusword, and both torque 0 until both are enabled.
  const std::uint16_t walk[] = {kSwSwitchOnDisabled, kSwReadyToSwitchOn, kSwSwitchedOn,
                                kSwOperationEnabled};
  const std::string cw[] = {"06 00", "07 00", "0F 00", "0F 00"};
  const std::int16_t t[2] = {10, -10};
  std::vector<std::string> syncs;
  for (int k = 0; k < 4; ++k) {
    r.now = 40 * kMs * (k + 1);
    r.m.begin_cycle(r.now);
    syncs.push_back(r.next());
    if (k == 2) {
      EXPECT_EQ(r.next(), "710: 05");  // due at 100 ms, sent at 120 ms
    }
    r.feed(tpdo(2, walk[k]));
    r.feed(tpdo(1, walk[k < 1 ? 0 : k - 1]));
    r.m.finish_cycle(t, r.now);
    EXPECT_EQ(r.next(), "201: " + cw[k < 1 ? 0 : k - 1] + " 00 00");
    EXPECT_EQ(r.next(), "202: " + cw[k] + " 00 00");
    EXPECT_TRUE(r.idle());
  }
  EXPECT_EQ(syncs, (std::vector<std::string>{"080: 01", "080: 02", "080: 03", "080: 01"}));
  EXPECT_FALSE(r.m.ready());  // node 1 is not there yet
  r.now += kCycle;            // 200 ms
  r.m.begin_cycle(r.now);
  EXPECT_EQ(r.next(), "080: 02");
  EXPECT_EQ(r.next(), "710: 05");
  r.feed(tpdo(1, kSwOperationEnabled));
  r.feed(tpdo(2, kSwOperationEnabled));
  r.m.finish_cycle(t, r.now);
  EXPECT_TRUE(r.m.ready());
  EXPECT_EQ(r.next(), "201: 0F 00 00 00");
  EXPECT_EQ(r.next(), "202: 0F 00 00 00");
  r.now += kCycle;
  r.m.begin_cycle(r.now);
  EXPECT_EQ(r.next(), "080: 03");
  r.feed(tpdo(1, kSwOperationEnabled));  // node 2 misses this cycle
  r.m.finish_cycle(t, r.now);
  EXPECT_EQ(r.next(), "201: 0F 00 0A 00");
  EXPECT_EQ(r.next(), "202: 0F 00 F6 FF");
  EXPECT_TRUE(r.idle());
  EXPECT_TRUE(r.m.feedback(0).fresh);
  EXPECT_FALSE(r.m.feedback(1).fresh);
  r.m.begin_cycle(r.now + kCycle);
  EXPECT_EQ(r.m.status(1).tpdo_missed, 1u);
  EXPECT_EQ(r.m.status(0).tpdo_missed, 0u);
  EXPECT_EQ(r.m.index_of(2), 1);
  EXPECT_EQ(r.m.index_of(3), -1);
}

// ---- a monitored node (NodePlan::commanded = false) ----

NodePlan monitored(std::uint8_t id) {
  NodePlan p = plan(id);
  p.commanded = false;
  return p;
}

// One cycle of a commanded node 1 and a monitored node 2: SYNC out, both TPDO1s in (node 2's
// unless tpdo2 is false), then every frame the master sent, joined by " | ".
std::string pair_cycle(Rig& r, std::uint16_t sw1, std::uint16_t sw2, std::int16_t t1,
                       std::int16_t t2, std::int16_t tq2 = 0, bool tpdo2 = true) {
  r.now += kCycle;
  r.m.begin_cycle(r.now);
  EXPECT_EQ(r.next(), "080:");
  r.feed(tpdo(1, sw1));
  if (tpdo2) r.feed(tpdo(2, sw2, 0, tq2));
  const std::int16_t t[2] = {t1, t2};
  r.m.finish_cycle(t, r.now + 2 * kMs);
  std::string s;
  while (!r.idle()) s += (s.empty() ? "" : " | ") + r.next();
  return s;
}

// Start-up to NMT start of config({plan(1), monitored(2)}).
void configure_pair(Rig& r) {
  r.m.start(r.now);
  EXPECT_EQ(r.next(), "000: 82 00");
  r.feed(0x701, {0x00});
  r.feed(0x702, {0x00});
  r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
  r.sdo("601: 2F 60 60 00 0A 00 00 00", {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0});
  r.sdo("601: 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});
  r.sdo("602: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}, 2);
  r.sdo("602: 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}, 2);
  EXPECT_EQ(r.next(), "000: 01 01");
  EXPECT_EQ(r.next(), "000: 01 02");
  EXPECT_TRUE(r.idle());
}

bool sent_to_node2_rpdo(const Rig& r) {
  for (const std::string& s : r.log)
    if (s.rfind("202:", 0) == 0) return true;
  return false;
}

TEST(canopen_Master, AMonitoredNodeIsCheckedAndReadButNeverCommanded) {
  NodePlan g = monitored(2);
  g.identity = DriveIdentity{0x0000ABCD, 0x00001234};
  g.verify_rated_torque = true;  // 100 N m = 100000 mN m = 0x000186A0
  g.sdo_writes = {SdoWrite{0x6072, 0, 2, 1000}};
  Rig r(config({plan(1), g}));
  r.m.start(0);
  EXPECT_EQ(r.next(), "000: 82 00");
  r.feed(0x702, {0x00});
  r.feed(0x701, {0x00});
  r.sdo("601: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
  r.sdo("601: 2F 60 60 00 0A 00 00 00", {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0});
  r.sdo("601: 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0});
  // Node 2: the checks, 0x1017 and the extra writes; no 6060:00 (its controller selects it).
  r.sdo("602: 40 00 10 00 00 00 00 00", {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}, 2);
  r.sdo("602: 40 18 10 01 00 00 00 00", {0x43, 0x18, 0x10, 0x01, 0xCD, 0xAB, 0x00, 0x00}, 2);
  r.sdo("602: 40 18 10 02 00 00 00 00", {0x43, 0x18, 0x10, 0x02, 0x34, 0x12, 0x00, 0x00}, 2);
  r.sdo("602: 40 76 60 00 00 00 00 00", {0x43, 0x76, 0x60, 0x00, 0xA0, 0x86, 0x01, 0x00}, 2);
  r.sdo("602: 2B 17 10 00 64 00 00 00", {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}, 2);
  r.sdo("602: 2B 72 60 00 E8 03 00 00", {0x60, 0x72, 0x60, 0x00, 0, 0, 0, 0}, 2);
  EXPECT_EQ(r.next(), "000: 01 01");
  EXPECT_EQ(r.next(), "000: 01 02");  // NMT start for it too
  EXPECT_TRUE(r.idle());

  // Node 1 walks up slowly (800 ms a state); node 2 stays in Switch on disabled all along, 3.2 s:
  // its 402 state is its own controller's and times nothing out. One RPDO a cycle: node 1's.
  const std::uint16_t walk[] = {kSwSwitchOnDisabled, kSwReadyToSwitchOn, kSwSwitchedOn};
  const std::string cw[] = {"06 00", "07 00", "0F 00"};
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < 20; ++j) {
      ASSERT_EQ(pair_cycle(r, walk[k], kSwSwitchOnDisabled, 500, 500), "201: " + cw[k] + " 00 00")
          << describe(r.m.error());
      EXPECT_FALSE(r.m.ready());
    }
  }
  EXPECT_EQ(pair_cycle(r, kSwOperationEnabled, kSwSwitchOnDisabled, 500, 500), "201: 0F 00 00 00");
  ASSERT_TRUE(r.m.ready()) << describe(r.m.error());
  EXPECT_EQ(r.m.status(1).drive_state, DriveState::kSwitchOnDisabled);

  // Ready: node 1's target goes out; node 2's entry is ignored; its torque actual is read back.
  EXPECT_EQ(pair_cycle(r, kSwOperationEnabled, kSwSwitchOnDisabled, 100, 700, -250),
            "201: 0F 00 64 00");
  const NodeFeedback& fb = r.m.feedback(1);
  EXPECT_TRUE(fb.fresh);
  EXPECT_TRUE(fb.has_torque);
  EXPECT_EQ(fb.torque_permille, -250);
  EXPECT_DOUBLE_EQ(fb.torque_nm, -25.0);
  EXPECT_EQ(fb.statusword, kSwSwitchOnDisabled);

  // Its controller enables it after kReady: still nothing for it; the feedback follows.
  EXPECT_EQ(pair_cycle(r, kSwOperationEnabled, kSwOperationEnabled, 100, 700, 300),
            "201: 0F 00 64 00");
  EXPECT_EQ(r.m.status(1).drive_state, DriveState::kOperationEnabled);
  EXPECT_DOUBLE_EQ(r.m.feedback(1).torque_nm, 30.0);
  EXPECT_EQ(r.m.status(1).controlword, 0);
  EXPECT_EQ(r.m.status(1).target_permille, 0);
  EXPECT_EQ(r.m.status(1).clamped_targets, 0u);

  // Its fault is an event as any node's; the master does not reset it.
  MasterEvent ev;
  while (r.m.pop_event(ev)) {
  }
  EXPECT_EQ(pair_cycle(r, kSwOperationEnabled, kSwFault, 100, 700), "201: 0F 00 64 00");
  ASSERT_TRUE(r.m.pop_event(ev));
  EXPECT_EQ(ev.kind, MasterEventKind::kFault);
  EXPECT_EQ(ev.node, 2);
  EXPECT_FALSE(r.m.request_fault_reset(1));
  EXPECT_EQ(pair_cycle(r, kSwOperationEnabled, kSwFault, 100, 700), "201: 0F 00 64 00");
  EXPECT_TRUE(r.m.ready());
  EXPECT_FALSE(sent_to_node2_rpdo(r));
  for (const std::string& s : r.log) EXPECT_NE(s.substr(0, 13), "602: 2F 60 60") << s;
}

TEST(canopen_Master, AMonitoredNodeEnabledOrFaultedBeforeReadyDoesNotHoldTheStartUp) {
  Rig r(config({plan(1), monitored(2)}));
  configure_pair(r);
  // Node 2 enabled by its own controller from the first TPDO1 on, then in Fault (its kFault
  // event; no failure: only its owner can reset it), then enabled again.
  EXPECT_EQ(pair_cycle(r, kSwSwitchOnDisabled, kSwOperationEnabled, 0, 0), "201: 06 00 00 00");
  EXPECT_EQ(pair_cycle(r, kSwReadyToSwitchOn, kSwFault, 0, 0), "201: 07 00 00 00");
  EXPECT_EQ(pair_cycle(r, kSwSwitchedOn, kSwSwitchOnDisabled, 0, 0), "201: 0F 00 00 00");
  EXPECT_FALSE(r.m.ready());
  EXPECT_FALSE(r.m.failed()) << describe(r.m.error());
  EXPECT_EQ(pair_cycle(r, kSwOperationEnabled, kSwOperationEnabled, 0, 0, 120), "201: 0F 00 00 00");
  EXPECT_TRUE(r.m.ready());
  MasterEvent ev;
  std::vector<MasterEventKind> kinds;
  while (r.m.pop_event(ev)) {
    EXPECT_EQ(ev.node, 2);
    kinds.push_back(ev.kind);
  }
  EXPECT_EQ(kinds, (std::vector<MasterEventKind>{MasterEventKind::kFault,
                                                 MasterEventKind::kFaultCleared}));
  EXPECT_EQ(r.m.feedback(1).torque_permille, 120);
  EXPECT_FALSE(sent_to_node2_rpdo(r));
}

TEST(canopen_Master, AMonitoredNodeWithoutTpdoFailsTheStartUpWithNoTpdo) {
  Rig r(config({plan(1), monitored(2)}));
  configure_pair(r);
  const std::int64_t started = r.now;
  const std::uint16_t walk[] = {kSwSwitchOnDisabled, kSwReadyToSwitchOn, kSwSwitchedOn,
                                kSwOperationEnabled};
  for (int k = 0; !r.m.failed() && r.now < started + 2000 * kMs; ++k) {
    pair_cycle(r, walk[std::min(k, 3)], 0, 0, 0, 0, false);
    if (!r.m.failed()) {
      EXPECT_FALSE(r.m.ready());  // node 1 is enabled, node 2 silent
    }
  }
  ASSERT_TRUE(r.m.failed());
  EXPECT_EQ(r.now - started, 1000 * kMs);
  EXPECT_EQ(r.m.error().kind, MasterErrorKind::kNoTpdo);
  EXPECT_EQ(r.m.error().node, 2);
  EXPECT_EQ(r.m.error().step, StartupStep::kEnable);
  EXPECT_EQ(describe(r.m.error()),
            "node 2: enable (CiA 402): no TPDO1 (0x182) within 1000 ms of NMT start");
  // Failed: node 1 kept off, node 2 still sent nothing.
  EXPECT_EQ(pair_cycle(r, kSwOperationEnabled, 0, 300, 300, 0, false), "201: 00 00 00 00");
  EXPECT_FALSE(sent_to_node2_rpdo(r));
}

TEST(canopen_Master, TheStopLeavesAMonitoredNodeOperationalAndUntouched) {
  Rig r(config({plan(1), monitored(2)}));
  configure_pair(r);
  EXPECT_EQ(pair_cycle(r, kSwSwitchOnDisabled, kSwOperationEnabled, 0, 0), "201: 06 00 00 00");
  EXPECT_EQ(pair_cycle(r, kSwReadyToSwitchOn, kSwOperationEnabled, 0, 0), "201: 07 00 00 00");
  EXPECT_EQ(pair_cycle(r, kSwSwitchedOn, kSwOperationEnabled, 0, 0), "201: 0F 00 00 00");
  EXPECT_EQ(pair_cycle(r, kSwOperationEnabled, kSwOperationEnabled, 0, 0), "201: 0F 00 00 00");
  ASSERT_TRUE(r.m.ready());
  EXPECT_EQ(pair_cycle(r, kSwOperationEnabled, kSwOperationEnabled, 400, 400, -400),
            "201: 0F 00 90 01");

  // Node 1 walked down; node 2, enabled by its controller throughout, is not (it counts as
  // done) and gets no NMT enter pre-operational.
  r.m.begin_stop(r.now);
  EXPECT_EQ(pair_cycle(r, kSwOperationEnabled, kSwOperationEnabled, 400, 400, -400),
            "201: 0F 00 00 00");
  EXPECT_EQ(pair_cycle(r, kSwOperationEnabled, kSwOperationEnabled, 400, 400, -400),
            "201: 07 00 00 00");
  EXPECT_EQ(pair_cycle(r, kSwSwitchedOn, kSwOperationEnabled, 400, 400, -400), "201: 06 00 00 00");
  EXPECT_EQ(pair_cycle(r, kSwReadyToSwitchOn, kSwOperationEnabled, 400, 400, -400), "000: 80 01");
  EXPECT_TRUE(r.m.stopped());
  EXPECT_FALSE(r.m.failed());
  EXPECT_FALSE(sent_to_node2_rpdo(r));
  for (const std::string& s : r.log) {
    EXPECT_NE(s, "000: 80 02");
    EXPECT_NE(s, "000: 80 00");
  }
  // Stopped: nothing more, whatever node 2's controller does; its heartbeat (still operational)
  // is no unexpected state.
  MasterEvent ev;
  while (r.m.pop_event(ev)) {
  }
  r.feed(0x702, {0x05});
  r.now += kCycle;
  r.m.begin_cycle(r.now);
  r.feed(tpdo(2, kSwOperationEnabled));
  const std::int16_t t[2] = {400, 400};
  r.m.finish_cycle(t, r.now);
  r.m.poll(r.now);
  EXPECT_TRUE(r.idle());
  EXPECT_FALSE(r.m.pop_event(ev));
}

TEST(canopen_Master, AMonitoredNodeNeedsACommandedOneAndItsTorqueActual) {
  auto refused = [](const MasterConfig& c) {
    try {
      Master m(c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(refused(config({plan(1), monitored(2)})), "(accepted)");
  EXPECT_EQ(refused(config({monitored(2), plan(1)})), "(accepted)");
  EXPECT_THAT(refused(config({monitored(1)})), HasSubstr("no commanded node"));
  EXPECT_THAT(refused(config({monitored(1), monitored(2)})), HasSubstr("no commanded node"));
  NodePlan g = monitored(2);
  g.pdo_mapping.configure = true;
  g.pdo_mapping.rpdo1 = {kDefaultRpdo1Mapping.begin(), kDefaultRpdo1Mapping.end()};
  g.pdo_mapping.tpdo1 = {pdo_map_entry(0x6041, 0, 16), pdo_map_entry(0x606C, 0, 32)};
  EXPECT_THAT(refused(config({plan(1), g})),
              HasSubstr("node 2: a monitored node's TPDO1 mapping needs 0x6077:00/16"));
  g.pdo_mapping.tpdo1.push_back(pdo_map_entry(0x6077, 0, 16));
  EXPECT_EQ(refused(config({plan(1), g})), "(accepted)");
  NodePlan c = plan(1);  // a commanded node may leave 0x6077 out
  c.pdo_mapping = g.pdo_mapping;
  c.pdo_mapping.tpdo1.pop_back();
  EXPECT_EQ(refused(config({c, monitored(2)})), "(accepted)");
}

TEST(canopen_Master, TheCyclicPathsWithAMonitoredNodeDoNotAllocate) {
  Rig r(config({plan(1), monitored(2)}));
  configure_pair(r);
  const can::Frame t1[] = {tpdo(1, kSwSwitchOnDisabled), tpdo(1, kSwReadyToSwitchOn),
                           tpdo(1, kSwSwitchedOn), tpdo(1, kSwOperationEnabled)};
  const can::Frame g_off = tpdo(2, kSwSwitchOnDisabled, 0, 0);
  const can::Frame g_on = tpdo(2, kSwOperationEnabled, 1000, -250);
  const can::Frame g_fault = tpdo(2, kSwFault);
  const can::Frame hb2 = frame(0x702, {0x05});
  const std::int16_t t[2] = {100, 100};
  can::Frame f;
  MasterEvent ev;
  std::size_t sent = 0;
  std::int64_t now = r.now;
  const test::AllocationGuard guard;
  auto cycle = [&](const can::Frame& a, const can::Frame& b) {
    now += kCycle;
    r.m.begin_cycle(now);
    r.m.on_frame(a, now);
    r.m.on_frame(b, now);
    r.m.finish_cycle(t, now);
    while (r.m.pop_frame(f)) ++sent;
    while (r.m.pop_event(ev)) {
    }
  };
  for (const can::Frame& a : t1) cycle(a, g_off);
  const bool ready = r.m.ready();
  r.m.on_frame(hb2, now);
  cycle(t1[3], g_on);
  cycle(t1[3], g_fault);
  const bool refused = !r.m.request_fault_reset(1);
  cycle(t1[3], g_on);
  r.m.begin_stop(now);
  cycle(t1[3], g_on);
  cycle(t1[3], g_on);
  cycle(t1[2], g_on);
  cycle(t1[1], g_on);
  const bool stopped = r.m.stopped();
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(ready);
  EXPECT_TRUE(refused);
  EXPECT_TRUE(stopped);
  EXPECT_GT(sent, 15u);
}

TEST(canopen_Master, TheCyclicPathsDoNotAllocate) {
  Rig r(config({plan()}));
  bring_up(r);
  r.drain();
  // Every frame the drive will send, built before the guard.
  const can::Frame hb = frame(0x701, {0x05});
  const can::Frame boot = frame(0x701, {0x00});
  const can::Frame emcy = frame(0x081, {0x10, 0x23, 0x03, 0, 0, 0, 0, 0});
  const can::Frame tp_oe = tpdo(1, kSwOperationEnabled, 123456, 77);
  const can::Frame tp_fault = tpdo(1, kSwFault);
  const can::Frame tp_sod = tpdo(1, kSwSwitchOnDisabled);
  const can::Frame tp_rtso = tpdo(1, kSwReadyToSwitchOn);
  const can::Frame tp_so = tpdo(1, kSwSwitchedOn);
  const can::Frame sdo_ok[] = {
      frame(0x581, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}),
      frame(0x581, {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0}),
      frame(0x581, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}),
  };
  const std::int16_t t[1] = {123};
  std::size_t sent = 0;
  MasterEvent ev;
  can::Frame f;
  std::int64_t now = r.now;
  const test::AllocationGuard guard;
  auto cycle = [&](const can::Frame* tp) {
    now += kCycle;
    r.m.begin_cycle(now);
    if (tp) r.m.on_frame(*tp, now);
    r.m.finish_cycle(t, now);
    while (r.m.pop_frame(f)) ++sent;
    while (r.m.pop_event(ev)) {
    }
  };
  for (int k = 0; k < 50; ++k) {
    r.m.on_frame(hb, now);
    cycle(&tp_oe);
  }
  r.m.on_frame(emcy, now);
  cycle(&tp_fault);
  r.m.request_fault_reset(0);
  cycle(&tp_fault);
  cycle(&tp_sod);
  cycle(&tp_rtso);
  cycle(&tp_so);
  cycle(&tp_oe);
  for (int k = 0; k < 20; ++k) cycle(&tp_oe);  // the heartbeat lost meanwhile
  r.m.on_frame(hb, now);
  r.m.begin_stop(now);
  cycle(&tp_oe);
  cycle(&tp_oe);
  cycle(&tp_so);
  cycle(&tp_rtso);
  const bool stopped = r.m.stopped();
  // The whole start-up again.
  r.m.start(now);
  r.m.on_frame(boot, now);
  for (const can::Frame& a : sdo_ok) r.m.on_frame(a, now);
  cycle(&tp_sod);
  cycle(&tp_rtso);
  cycle(&tp_so);
  cycle(&tp_oe);
  r.m.poll(now);
  const bool ready = r.m.ready();
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(stopped);
  EXPECT_TRUE(ready);
  EXPECT_GT(sent, 150u);
  EXPECT_EQ(r.m.frames_dropped(), 0u);
}

TEST(canopen_Master, UnitsConvertTorqueAndVelocity) {
  DriveUnits u;
  u.rated_torque_nm = 100.0;
  u.max_torque_permille = 4000;
  u.velocity_unit_rpm = 0.001;
  EXPECT_EQ(u.torque_permille(25.04).value, 250);
  EXPECT_EQ(u.torque_permille(-25.06).value, -251);
  EXPECT_FALSE(u.torque_permille(400.0).clamped);
  EXPECT_EQ(u.torque_permille(400.0).value, 4000);
  const DriveUnits::Permille c = u.torque_permille(-1e9);
  EXPECT_TRUE(c.clamped);
  EXPECT_EQ(c.value, -4000);
  EXPECT_TRUE(u.torque_permille(std::nan("")).clamped);
  EXPECT_EQ(u.torque_permille(std::nan("")).value, 0);
  EXPECT_DOUBLE_EQ(u.torque_nm(-250), -25.0);
  EXPECT_NEAR(u.velocity_radps(1000), 2.0 * std::numbers::pi / 60.0, 1e-15);
  EXPECT_EQ(u.velocity_raw(u.velocity_radps(-1234567)), -1234567);
  EXPECT_EQ(u.velocity_raw(1e12), 2147483647);
  EXPECT_EQ(u.rated_torque_mnm(), 100000u);
}

TEST(canopen_Master, TheConfigurationIsValidated) {
  auto refused = [](const MasterConfig& c) {
    try {
      Master m(c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(refused(config({plan()})), "(accepted)");
  EXPECT_THAT(refused(config({})), HasSubstr("1 to 4 nodes"));
  EXPECT_THAT(refused(config({plan(1), plan(2), plan(3), plan(4), plan(5)})),
              HasSubstr("1 to 4 nodes"));
  EXPECT_THAT(refused(config({plan(1), plan(1)})), HasSubstr("node id 1 given twice"));
  EXPECT_THAT(refused(config({plan(16)})), HasSubstr("the master's own"));
  EXPECT_THAT(refused(config({plan(0)})), HasSubstr("node id outside 1..127"));
  NodePlan p = plan();
  p.heartbeat_consumer_ms = 100;
  EXPECT_THAT(refused(config({p})), HasSubstr("above the producer time"));
  p = plan();
  p.sdo_writes = {SdoWrite{0x2000, 0, 1, 0x100}};
  EXPECT_THAT(refused(config({p})), HasSubstr("does not fit its size"));
  p = plan();
  p.pdo_mapping.configure = true;
  p.pdo_mapping.rpdo1 = {pdo_map_entry(0x6040, 0, 16)};
  p.pdo_mapping.tpdo1 = {kDefaultTpdo1Mapping.begin(), kDefaultTpdo1Mapping.end()};
  EXPECT_THAT(refused(config({p})), HasSubstr("RPDO1 mapping needs exactly 0x6040:00/16"));
  p.pdo_mapping.rpdo1 = {kDefaultRpdo1Mapping.begin(), kDefaultRpdo1Mapping.end()};
  p.pdo_mapping.tpdo1 = {pdo_map_entry(0x6041, 0, 16)};
  EXPECT_THAT(refused(config({p})), HasSubstr("TPDO1 mapping needs 0x606C:00/32"));
  MasterConfig c = config({plan()});
  c.sync_counter_overflow = 1;
  EXPECT_THAT(refused(c), HasSubstr("SYNC counter"));
  EXPECT_EQ(tpdo1_mapping_problem(kDefaultTpdo1Mapping), nullptr);
  EXPECT_EQ(rpdo1_mapping_problem(kDefaultRpdo1Mapping), nullptr);
}

}  // namespace
}  // namespace wtsim::canopen
