// The emulated CiA 402 drive node, driven only by hand-written standard frames, as a third-party
// master would drive it: boot-up, SDO (expedited and segmented), remapping, NMT, RPDO/SYNC/TPDO,
// the 402 state machine in CST, the wire's quantisation checked against hand computation, faults
// and EMCY, the heartbeat consumer, resets, and no allocation on the cyclic paths.
#include "../support/frames.hpp"
#include "wtsim/canopen/drive_device.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>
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

using test::kMs;
struct Sent {
  std::uint32_t id;
  Bytes data;
  bool operator==(const Sent&) const = default;
};
std::ostream& operator<<(std::ostream& os, const Sent& s) {
  os << "0x" << std::hex << s.id << " [";
  for (const auto b : s.data) os << ' ' << static_cast<int>(b);
  return os << " ]" << std::dec;
}

DriveDeviceConfig test_config() {
  DriveDeviceConfig c;
  c.node_id = 1;
  c.identity.vendor_id = 0x12345678;
  c.identity.product_code = 0x402;
  c.identity.revision = 0x00010002;
  c.identity.serial = 77;
  c.rated_torque_mnm = 20'000;  // 20 N·m
  return c;
}

class DriveDeviceTest : public ::testing::Test {
 protected:
  void SetUp() override { make(test_config()); }

  void make(const DriveDeviceConfig& c) {
    dev = std::make_unique<DriveDevice>(c);
    t = 0;
  }

  void power_on() {
    ASSERT_TRUE(dev->power_on(t));
    ASSERT_EQ(drain(), (std::vector<Sent>{{0x701, {0x00}}}));
  }

  std::vector<Sent> drain() {
    std::vector<Sent> out;
    can::Frame f;
    while (dev->pop(f)) out.push_back({f.id, bytes(f)});
    return out;
  }

  std::vector<Sent> send(std::uint32_t id, const Bytes& b) {
    dev->on_frame(frame(id, b), t);
    return drain();
  }

  // An SDO request to node 1 and the one answer.
  Bytes sdo(const Bytes& request) {
    const auto out = send(0x601, request);
    if (out.size() != 1 || out[0].id != 0x581) {
      ADD_FAILURE() << "expected one SDO response, got " << out.size() << " frames";
      return {};
    }
    return out[0].data;
  }

  void sdo_ok(const Bytes& request) {
    const Bytes r = sdo(request);
    ASSERT_EQ(r.size(), 8u);
    EXPECT_EQ(Bytes(r.begin() + 1, r.begin() + 4), Bytes(request.begin() + 1, request.begin() + 4));
    if (r[0] != 0x60)
      ADD_FAILURE() << "answer 0x" << std::hex << int{r[0]} << ", abort code 0x"
                    << (r[4] | r[5] << 8 | r[6] << 16 | r[7] << 24);
  }

  std::vector<Sent> nmt(std::uint8_t cs, std::uint8_t node = 1) { return send(0x000, {cs, node}); }
  std::vector<Sent> sync() { return send(0x080, {}); }
  std::vector<Sent> rpdo1(std::uint16_t cw, std::int16_t target) {
    const auto tt = static_cast<std::uint16_t>(target);
    return send(0x201, {static_cast<std::uint8_t>(cw), static_cast<std::uint8_t>(cw >> 8),
                        static_cast<std::uint8_t>(tt), static_cast<std::uint8_t>(tt >> 8)});
  }

  // The statusword of TPDO1 (default mapping) at the next SYNC.
  std::uint16_t sync_statusword() {
    const auto out = sync();
    for (const auto& s : out)
      if (s.id == 0x181 && s.data.size() >= 2)
        return static_cast<std::uint16_t>(s.data[0] | s.data[1] << 8);
    ADD_FAILURE() << "no TPDO1 at the SYNC";
    return 0xFFFF;
  }

  // Pre-operational → CST selected → operational → Operation enabled with `target` ‰.
  void enable(std::int16_t target) {
    sdo_ok({0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0});
    ASSERT_TRUE(nmt(0x01).empty());
    rpdo1(0x06, target);
    ASSERT_EQ(sync_statusword(), 0x0231);
    rpdo1(0x07, target);
    ASSERT_EQ(sync_statusword(), 0x0233);
    rpdo1(0x0F, target);
    ASSERT_EQ(sync_statusword(), 0x1237);
  }

  std::unique_ptr<DriveDevice> dev;
  std::int64_t t = 0;
};

// ---- boot-up, identity, units ----

TEST_F(DriveDeviceTest, TakesNothingBeforePowerOnThenBootsIntoPreOperational) {
  EXPECT_TRUE(send(0x601, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}).empty());
  EXPECT_TRUE(nmt(0x01).empty());
  EXPECT_EQ(dev->nmt_state(), NmtState::kInitialisation);
  power_on();
  EXPECT_FALSE(dev->power_on(t));
  EXPECT_EQ(dev->nmt_state(), NmtState::kPreOperational);
  EXPECT_EQ(dev->drive_state(), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(dev->statusword(), 0x0250);  // 0x40 | voltage enabled 0x10 | remote 0x200
  // 0x1017 = 100 ms: the boot-up counts as the first heartbeat.
  dev->poll(99 * kMs);
  EXPECT_TRUE(drain().empty());
  dev->poll(100 * kMs);
  EXPECT_EQ(drain(), (std::vector<Sent>{{0x701, {0x7F}}}));
}

TEST_F(DriveDeviceTest, AnswersIdentityTypeAndUnitsOverSdo) {
  power_on();
  EXPECT_EQ(sdo({0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes{0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}));  // 0x00020192
  EXPECT_EQ(sdo({0x40, 0x18, 0x10, 0x01, 0, 0, 0, 0}),
            (Bytes{0x43, 0x18, 0x10, 0x01, 0x78, 0x56, 0x34, 0x12}));
  EXPECT_EQ(sdo({0x40, 0x18, 0x10, 0x04, 0, 0, 0, 0}),
            (Bytes{0x43, 0x18, 0x10, 0x04, 77, 0, 0, 0}));
  // 0x60A9: prefix 10^-3 (0xFD), revolution (0xB4) per minute (0x47).
  EXPECT_EQ(sdo({0x40, 0xA9, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x43, 0xA9, 0x60, 0x00, 0x00, 0x47, 0xB4, 0xFD}));
  EXPECT_EQ(sdo({0x40, 0x02, 0x65, 0x00, 0, 0, 0, 0}),
            (Bytes{0x43, 0x02, 0x65, 0x00, 0x00, 0x02, 0x00, 0x00}));  // CST only
  EXPECT_EQ(sdo({0x40, 0x76, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x43, 0x76, 0x60, 0x00, 0x20, 0x4E, 0x00, 0x00}));  // 20000 mN·m
  EXPECT_EQ(sdo({0x40, 0x17, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4B, 0x17, 0x10, 0x00, 100, 0x00, 0x00, 0x00}));
  EXPECT_EQ(sdo({0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4B, 0x41, 0x60, 0x00, 0x50, 0x02, 0x00, 0x00}));
  EXPECT_EQ(sdo({0x40, 0x14, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes{0x43, 0x14, 0x10, 0x00, 0x81, 0x00, 0x00, 0x00}));  // EMCY 0x080 + 1
  // A read-only object, and one that does not exist.
  EXPECT_EQ(sdo({0x2B, 0x41, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x80, 0x41, 0x60, 0x00, 0x02, 0x00, 0x01, 0x06}));
  EXPECT_EQ(sdo({0x40, 0x64, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x80, 0x64, 0x60, 0x00, 0x00, 0x00, 0x02, 0x06}));
  // Only the SYNC COB-ID 0x80 is taken.
  EXPECT_EQ(sdo({0x23, 0x05, 0x10, 0x00, 0x81, 0, 0, 0}),
            (Bytes{0x80, 0x05, 0x10, 0x00, 0x30, 0x00, 0x09, 0x06}));
  sdo_ok({0x23, 0x05, 0x10, 0x00, 0x80, 0, 0, 0});
}

TEST_F(DriveDeviceTest, UploadsTheDeviceNameSegmented) {
  power_on();
  const std::string name = "wtsim emulated drive";  // 20 bytes
  EXPECT_EQ(sdo({0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes{0x41, 0x08, 0x10, 0x00, 20, 0, 0, 0}));
  std::string got;
  bool toggle = false;
  for (int i = 0; i < 3; ++i) {
    const Bytes r =
        sdo({static_cast<std::uint8_t>(0x60 | (toggle ? 0x10 : 0)), 0, 0, 0, 0, 0, 0, 0});
    ASSERT_EQ(r.size(), 8u);
    ASSERT_EQ(r[0] & 0x10, toggle ? 0x10 : 0);
    const int unused = (r[0] >> 1) & 0x7;
    got.append(r.begin() + 1, r.end() - unused);
    EXPECT_EQ(r[0] & 1, i == 2 ? 1 : 0);  // c: the last segment
    toggle = !toggle;
  }
  EXPECT_EQ(got, name);
}

// ---- modes ----

TEST_F(DriveDeviceTest, TakesCstAndRefusesAnUnsupportedMode) {
  power_on();
  EXPECT_EQ(sdo({0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4F, 0x61, 0x60, 0x00, 0x00, 0, 0, 0}));  // no mode at power on
  EXPECT_EQ(sdo({0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0}),
            (Bytes{0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0}));
  EXPECT_EQ(sdo({0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4F, 0x61, 0x60, 0x00, 0x0A, 0, 0, 0}));
  EXPECT_EQ(sdo({0x2F, 0x60, 0x60, 0x00, 0x09, 0, 0, 0}),  // CSV
            (Bytes{0x80, 0x60, 0x60, 0x00, 0x30, 0x00, 0x09, 0x06}));
  EXPECT_EQ(sdo({0x2F, 0x60, 0x60, 0x00, 0x08, 0, 0, 0}),  // CSP
            (Bytes{0x80, 0x60, 0x60, 0x00, 0x30, 0x00, 0x09, 0x06}));
  EXPECT_EQ(sdo({0x40, 0x60, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0}));
  EXPECT_EQ(sdo({0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4F, 0x61, 0x60, 0x00, 0x0A, 0, 0, 0}));
  // Option codes: the ranges of CiA 402.
  EXPECT_EQ(sdo({0x2B, 0x5A, 0x60, 0x00, 0x09, 0x00, 0, 0}),
            (Bytes{0x80, 0x5A, 0x60, 0x00, 0x31, 0x00, 0x09, 0x06}));
  EXPECT_EQ(sdo({0x2B, 0x5E, 0x60, 0x00, 0x05, 0x00, 0, 0}),
            (Bytes{0x80, 0x5E, 0x60, 0x00, 0x31, 0x00, 0x09, 0x06}));
}

// ---- PDO mapping ----

TEST_F(DriveDeviceTest, RemapsTpdo1ByTheStandardSequenceInPreOperational) {
  power_on();
  sdo_ok({0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x80});  // 1. not valid
  sdo_ok({0x2F, 0x00, 0x1A, 0x00, 0x00, 0, 0, 0});           // 2. count 0
  sdo_ok({0x23, 0x00, 0x1A, 0x01, 0x10, 0x00, 0x41, 0x60});  // 3. 0x6041, 16 bits
  sdo_ok({0x23, 0x00, 0x1A, 0x02, 0x10, 0x00, 0x77, 0x60});  //    0x6077, 16 bits
  sdo_ok({0x23, 0x00, 0x1A, 0x03, 0x08, 0x00, 0x61, 0x60});  //    0x6061, 8 bits
  sdo_ok({0x2F, 0x00, 0x1A, 0x00, 0x03, 0, 0, 0});           // 4. count 3
  sdo_ok({0x2F, 0x00, 0x18, 0x02, 0x02, 0, 0, 0});           //    every 2nd SYNC
  sdo_ok({0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x00});  // 5. valid
  sdo_ok({0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0});
  ASSERT_TRUE(nmt(0x01).empty());
  dev->set_actual(0.0, 5.0);  // 250 ‰
  EXPECT_TRUE(sync().empty());
  EXPECT_EQ(sync(), (std::vector<Sent>{{0x181, {0x50, 0x02, 0xFA, 0x00, 0x0A}}}));
  EXPECT_TRUE(sync().empty());
}

TEST_F(DriveDeviceTest, RefusesRemappingOutsidePreOperational) {
  power_on();
  ASSERT_TRUE(nmt(0x01).empty());
  EXPECT_EQ(sdo({0x2F, 0x00, 0x1A, 0x00, 0x00, 0, 0, 0}),
            (Bytes{0x80, 0x00, 0x1A, 0x00, 0x22, 0x00, 0x00, 0x08}));
  EXPECT_EQ(sdo({0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60}),
            (Bytes{0x80, 0x00, 0x16, 0x01, 0x22, 0x00, 0x00, 0x08}));
  // Back in pre-operational the state no longer refuses; the order does (the PDO is valid).
  ASSERT_TRUE(nmt(0x80).empty());
  EXPECT_EQ(sdo({0x2F, 0x00, 0x1A, 0x00, 0x00, 0, 0, 0}),
            (Bytes{0x80, 0x00, 0x1A, 0x00, 0x30, 0x00, 0x09, 0x06}));
}

TEST_F(DriveDeviceTest, EventDrivenTpdoGoesOnEnteringOperationalAndOnStatuswordChange) {
  power_on();
  sdo_ok({0x2F, 0x00, 0x18, 0x02, 0xFF, 0, 0, 0});  // TPDO1 type 255
  const auto start = nmt(0x01);
  ASSERT_EQ(start.size(), 1u);
  EXPECT_EQ(start[0].id, 0x181u);
  EXPECT_TRUE(sync().empty());
  rpdo1(0x06, 0);
  const auto out = sync();  // the RPDO acts: the statusword changes
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(Bytes(out[0].data.begin(), out[0].data.begin() + 2), (Bytes{0x31, 0x02}));
  EXPECT_TRUE(sync().empty());
}

// ---- the CST cycle ----

TEST_F(DriveDeviceTest, WalksTheStateMachineByRpdoAtTheNextSync) {
  power_on();
  sdo_ok({0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0});
  EXPECT_TRUE(nmt(0x01).empty());
  EXPECT_EQ(dev->nmt_state(), NmtState::kOperational);

  EXPECT_TRUE(rpdo1(0x06, 500).empty());
  EXPECT_EQ(dev->drive_state(), DriveState::kSwitchOnDisabled);  // held until the SYNC
  EXPECT_EQ(sync(), (std::vector<Sent>{{0x181, {0x31, 0x02, 0, 0, 0, 0, 0, 0}}}));
  EXPECT_EQ(dev->torque_command_nm(), 0.0);

  rpdo1(0x07, 500);
  EXPECT_EQ(sync_statusword(), 0x0233);
  EXPECT_EQ(dev->torque_command_nm(), 0.0);

  rpdo1(0x0F, 500);
  EXPECT_EQ(dev->torque_command_nm(), 0.0);
  const std::uint16_t sw = sync_statusword();
  EXPECT_EQ(sw & 0x6F, 0x27);
  EXPECT_EQ(sw, 0x1237);  // bit 12: CST follows the target
  EXPECT_EQ(dev->torque_mode(), TorqueMode::kFollowTarget);
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 10.0);  // 500 ‰ of 20 N·m

  // A new target acts at the next SYNC only.
  rpdo1(0x0F, -250);
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 10.0);
  sync();
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), -5.0);

  rpdo1(0x07, -250);  // disable operation
  EXPECT_EQ(sync_statusword(), 0x0233);
  EXPECT_EQ(dev->torque_command_nm(), 0.0);
}

TEST_F(DriveDeviceTest, AppliesTorqueOnlyWithTheCstModeDisplayed) {
  power_on();
  ASSERT_TRUE(nmt(0x01).empty());
  rpdo1(0x06, 500);
  sync();
  rpdo1(0x0F, 500);                      // switch on + enable operation: transitions 3 and 4
  EXPECT_EQ(sync_statusword(), 0x0237);  // Operation enabled, no mode: bit 12 clear
  EXPECT_EQ(dev->torque_command_nm(), 0.0);
  sdo_ok({0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0});  // an SDO write acts at once
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 10.0);
  EXPECT_EQ(sync_statusword(), 0x1237);
}

TEST_F(DriveDeviceTest, TakesTheControlwordBySdoToo) {
  power_on();
  sdo_ok({0x2B, 0x40, 0x60, 0x00, 0x06, 0x00, 0, 0});
  EXPECT_EQ(dev->drive_state(), DriveState::kReadyToSwitchOn);
  EXPECT_EQ(sdo({0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4B, 0x41, 0x60, 0x00, 0x31, 0x02, 0, 0}));
}

TEST_F(DriveDeviceTest, TorqueCommandIsTargetPlusOffsetClampedToMaxTorque) {
  power_on();
  enable(500);
  sdo_ok({0x2B, 0xB2, 0x60, 0x00, 100, 0x00, 0, 0});   // offset 100 ‰
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 12.0);    // (500 + 100) ‰ of 20 N·m
  sdo_ok({0x2B, 0x72, 0x60, 0x00, 0x26, 0x02, 0, 0});  // max torque 550 ‰
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 11.0);
  EXPECT_EQ(dev->statusword() & 0x0800, 0x0800);  // internal limit active
  rpdo1(0x0F, -900);
  sync();
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), -11.0);  // -800 clamped to -550
  rpdo1(0x0F, 200);
  EXPECT_EQ(sync_statusword() & 0x0800, 0);
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 6.0);
  EXPECT_DOUBLE_EQ(dev->torque_unit_nm(), 0.02);
}

TEST_F(DriveDeviceTest, QuantisesSpeedAndTorqueAsTheWireDoes) {
  power_on();
  ASSERT_TRUE(nmt(0x01).empty());
  // 1500 min^-1 = 157.0796 rad/s → 1500000 in 0.001 min^-1; 7.3 N·m = 365 ‰ of 20 N·m.
  dev->set_actual(157.0796, 7.3);
  EXPECT_EQ(sync(), (std::vector<Sent>{{0x181, {0x50, 0x02, 0x60, 0xE3, 0x16, 0x00, 0x6D, 0x01}}}));
  dev->set_actual(-157.0796, -7.3);  // -1500000 = 0xFFE91CA0, -365 = 0xFE93
  EXPECT_EQ(sync(), (std::vector<Sent>{{0x181, {0x50, 0x02, 0xA0, 0x1C, 0xE9, 0xFF, 0x93, 0xFE}}}));
  // 1 rad/s = 9549.2966 → 9549; 0.011 N·m = 0.55 ‰ → 1.
  dev->set_actual(1.0, 0.011);
  EXPECT_EQ(dev->dictionary().value<std::int32_t>(0x606C, 0), 9549);
  EXPECT_EQ(dev->dictionary().value<std::int16_t>(0x6077, 0), 1);
  EXPECT_EQ(dev->counters().velocity_saturations, 0u);
  EXPECT_EQ(dev->counters().torque_saturations, 0u);
  // Saturation, counted.
  dev->set_actual(1e9, 1e4);
  EXPECT_EQ(dev->dictionary().value<std::int32_t>(0x606C, 0),
            std::numeric_limits<std::int32_t>::max());
  EXPECT_EQ(dev->dictionary().value<std::int16_t>(0x6077, 0), 32767);
  dev->set_actual(-1e9, -1e4);
  EXPECT_EQ(dev->dictionary().value<std::int32_t>(0x606C, 0),
            std::numeric_limits<std::int32_t>::min());
  EXPECT_EQ(dev->dictionary().value<std::int16_t>(0x6077, 0), -32768);
  dev->set_actual(std::nan(""), std::nan(""));
  EXPECT_EQ(dev->dictionary().value<std::int32_t>(0x606C, 0), 0);
  EXPECT_EQ(dev->counters().velocity_saturations, 3u);
  EXPECT_EQ(dev->counters().torque_saturations, 3u);
  EXPECT_DOUBLE_EQ(dev->velocity_unit_radps(), 2.0 * std::numbers::pi / 60.0 / 1000.0);
}

TEST_F(DriveDeviceTest, VelocityUnitFollowsTheConfiguredPowerOfTen) {
  DriveDeviceConfig c = test_config();
  c.velocity_exponent = 0;  // whole min^-1
  make(c);
  power_on();
  EXPECT_EQ(sdo({0x40, 0xA9, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x43, 0xA9, 0x60, 0x00, 0x00, 0x47, 0xB4, 0x00}));
  dev->set_actual(157.0796, 0.0);
  EXPECT_EQ(dev->dictionary().value<std::int32_t>(0x606C, 0), 1500);
  EXPECT_EQ(si_unit_velocity_rpm(-3), 0xFDB44700u);
}

TEST(SiUnitVelocity, TheDecoderIsTheEncodersInverseAndRefusesOtherUnits) {
  // CiA 402: 0xFEB44700 is 0.01 min^-1, 0x00B44700 whole min^-1.
  EXPECT_EQ(si_unit_velocity_exponent(0xFEB44700u), std::optional<std::int8_t>(-2));
  EXPECT_EQ(si_unit_velocity_exponent(0x00B44700u), std::optional<std::int8_t>(0));
  for (int e = -6; e <= 3; ++e) {
    EXPECT_EQ(si_unit_velocity_exponent(si_unit_velocity_rpm(static_cast<std::int8_t>(e))),
              std::optional<std::int8_t>(static_cast<std::int8_t>(e)));
  }
  EXPECT_EQ(si_unit_velocity_exponent(0x00B50300u), std::nullopt);  // increments per second
  EXPECT_EQ(si_unit_velocity_exponent(0xF9B44700u), std::nullopt);  // 10^-7: beyond the range
  EXPECT_EQ(si_unit_velocity_exponent(0xFDB40300u), std::nullopt);  // per second, not minute
}

// ---- faults ----

TEST_F(DriveDeviceTest, FaultSendsEmcyRampsToZeroAndResetsOnARisingEdgeOfBit7Only) {
  power_on();
  enable(500);  // 10 N·m
  t = 1000 * kMs;
  dev->raise_fault(0x2310, t, {1, 2, 3, 4, 5});
  EXPECT_EQ(drain(), (std::vector<Sent>{{0x081, {0x10, 0x23, 0x03, 1, 2, 3, 4, 5}}}));
  EXPECT_EQ(dev->drive_state(), DriveState::kFaultReactionActive);
  EXPECT_EQ(dev->statusword() & 0x4F, 0x0F);
  EXPECT_EQ(dev->torque_mode(), TorqueMode::kRampToZero);
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 10.0);
  // 0x6087 = 10000 ‰/s = 200 N·m/s: 10 N·m to 0 in 50 ms.
  dev->poll(t + 25 * kMs);
  EXPECT_NEAR(dev->torque_command_nm(), 5.0, 1e-9);
  dev->poll(t + 50 * kMs);
  EXPECT_EQ(dev->torque_command_nm(), 0.0);
  EXPECT_EQ(dev->drive_state(), DriveState::kFault);
  EXPECT_EQ(dev->torque_mode(), TorqueMode::kOff);
  drain();
  t += 50 * kMs;
  EXPECT_EQ(sdo({0x40, 0x3F, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4B, 0x3F, 0x60, 0x00, 0x10, 0x23, 0, 0}));
  EXPECT_EQ(sdo({0x40, 0x01, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4F, 0x01, 0x10, 0x00, 0x03, 0, 0, 0}));  // generic | current
  EXPECT_EQ(sync_statusword(), 0x0218);                       // Fault
  rpdo1(0x0F, 500);                                           // no reset: bit 7 low
  EXPECT_EQ(sync_statusword(), 0x0218);
  rpdo1(0x80, 0);  // the rising edge
  EXPECT_EQ(sync(), (std::vector<Sent>{{0x081, {0, 0, 0, 0, 0, 0, 0, 0}},
                                       {0x181, {0x50, 0x02, 0, 0, 0, 0, 0, 0}}}));
  EXPECT_EQ(dev->error_code(), 0);
  EXPECT_EQ(dev->dictionary().value<std::uint8_t>(0x1001, 0), 0);

  // Bit 7 held high: a new fault is not reset by it.
  dev->raise_fault(0x4310, t);  // no torque: straight to Fault
  EXPECT_EQ(drain(), (std::vector<Sent>{{0x081, {0x10, 0x43, 0x09, 0, 0, 0, 0, 0}}}));
  EXPECT_EQ(dev->drive_state(), DriveState::kFault);
  rpdo1(0x80, 0);
  EXPECT_EQ(sync_statusword(), 0x0218);
  rpdo1(0x00, 0);
  EXPECT_EQ(sync_statusword(), 0x0218);
  rpdo1(0x80, 0);
  EXPECT_EQ(sync_statusword(), 0x0250);
}

TEST_F(DriveDeviceTest, QuickStopRampsThenDisablesOrHoldsByOptionCode) {
  power_on();
  enable(500);
  t = 1000 * kMs;
  rpdo1(0x02, 500);
  EXPECT_EQ(sync_statusword() & 0x6F, 0x07);  // Quick stop active
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 10.0);
  dev->poll(t + 20 * kMs);
  EXPECT_NEAR(dev->torque_command_nm(), 6.0, 1e-9);
  dev->poll(t + 50 * kMs);
  EXPECT_EQ(dev->torque_command_nm(), 0.0);
  EXPECT_EQ(dev->drive_state(), DriveState::kSwitchOnDisabled);  // option 2

  // Option 6: stay in Quick stop active, holding 0, target reached; enable operation again (16).
  drain();
  t += 100 * kMs;
  sdo_ok({0x2B, 0x5A, 0x60, 0x00, 0x06, 0x00, 0, 0});
  sdo_ok({0x23, 0x87, 0x60, 0x00, 0x00, 0x00, 0x00, 0x00});  // slope 0: at once
  rpdo1(0x06, 500);
  sync();
  rpdo1(0x0F, 500);
  sync();
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 10.0);
  rpdo1(0x02, 500);
  const std::uint16_t sw = sync_statusword();
  EXPECT_EQ(sw & 0x6F, 0x07);
  EXPECT_EQ(sw & 0x0400, 0x0400);
  EXPECT_EQ(dev->torque_mode(), TorqueMode::kRampToZero);
  EXPECT_EQ(dev->torque_command_nm(), 0.0);
  rpdo1(0x0F, 500);
  EXPECT_EQ(sync_statusword(), 0x1237);
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 10.0);
}

// What the device publishes follows what changed, however often it is polled: the warning bit
// from the next poll on, an RPDO's target only at the SYNC after it (not at the polls between),
// an SDO write at once, and nothing else moves while nothing changes.
TEST_F(DriveDeviceTest, PublishesWhatChangedAtTheNextPollOrFrameAndNothingElse) {
  power_on();
  enable(100);
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 2.0);
  const auto published_statusword = [this] {
    const Bytes r = sdo({0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0});
    return r.size() == 8 ? static_cast<std::uint16_t>(r[4] | r[5] << 8) : std::uint16_t{0xFFFF};
  };
  EXPECT_EQ(published_statusword(), 0x1237);
  dev->set_warning(true);
  EXPECT_EQ(dev->statusword(), 0x1237);  // from the next poll
  t += 10 * kMs;
  dev->poll(t);
  EXPECT_EQ(dev->statusword(), 0x12B7);  // bit 7
  EXPECT_EQ(published_statusword(), 0x12B7);
  dev->set_warning(false);
  send(0x77F, {0x05});  // another node's heartbeat: not the device's to act on, but a frame
  EXPECT_EQ(dev->statusword(), 0x1237);

  rpdo1(0x0F, 300);  // held until the SYNC
  for (int i = 0; i < 3; ++i) {
    t += 10 * kMs;
    dev->poll(t);
    EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 2.0);
  }
  EXPECT_EQ(sync_statusword(), 0x1237);
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 6.0);
  sdo_ok({0x2B, 0x72, 0x60, 0x00, 0xC8, 0x00, 0, 0});  // max torque 200 per mille: at once
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 4.0);
  EXPECT_EQ(dev->statusword(), 0x1A37);  // bit 11: the limit acts
  for (int i = 0; i < 3; ++i) {
    t += 10 * kMs;
    dev->poll(t);
    drain();
    EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 4.0);
    EXPECT_EQ(dev->statusword(), 0x1A37);
  }
}

TEST_F(DriveDeviceTest, MasterHeartbeatLossFaultsTheDriveWithEmcy8130) {
  power_on();
  // 0x1016 sub1: node 0x10, 100 ms.
  sdo_ok({0x23, 0x16, 0x10, 0x01, 0x64, 0x00, 0x10, 0x00});
  // Its own heartbeat, and reserved bits, are refused.
  EXPECT_EQ(sdo({0x23, 0x16, 0x10, 0x02, 0x64, 0x00, 0x01, 0x00}),
            (Bytes{0x80, 0x16, 0x10, 0x02, 0x43, 0x00, 0x04, 0x06}));
  EXPECT_EQ(sdo({0x23, 0x16, 0x10, 0x02, 0x64, 0x00, 0x20, 0x01}),
            (Bytes{0x80, 0x16, 0x10, 0x02, 0x30, 0x00, 0x09, 0x06}));
  enable(500);
  t = 1000 * kMs;
  EXPECT_TRUE(send(0x710, {0x05}).empty());
  dev->poll(t + 100 * kMs);
  drain();  // the device's own heartbeat
  t += 100 * kMs;
  EXPECT_TRUE(send(0x710, {0x05}).empty());
  dev->poll(t + 100 * kMs);  // exactly the time: not lost yet
  drain();
  EXPECT_EQ(dev->drive_state(), DriveState::kOperationEnabled);
  dev->poll(t + 101 * kMs);
  EXPECT_EQ(drain(), (std::vector<Sent>{{0x081, {0x30, 0x81, 0x11, 0, 0, 0, 0, 0}}}));
  EXPECT_EQ(dev->drive_state(), DriveState::kFaultReactionActive);
  EXPECT_EQ(dev->counters().heartbeat_losses, 1u);
  dev->poll(t + 200 * kMs);
  EXPECT_EQ(dev->drive_state(), DriveState::kFault);
  EXPECT_EQ(dev->error_code(), 0x8130);
  EXPECT_EQ(dev->torque_command_nm(), 0.0);
  EXPECT_EQ(dev->nmt_state(), NmtState::kOperational);  // simplified 0x1029: fault only
}

// With the power stage off (a master that made its clean stop: Ready to switch on) the loss is
// reported by EMCY 0x8130 and the drive keeps its state for the next master.
TEST_F(DriveDeviceTest, MasterHeartbeatLossWithThePowerStageOffIsOnlyReported) {
  power_on();
  sdo_ok({0x23, 0x16, 0x10, 0x01, 0x64, 0x00, 0x10, 0x00});  // 0x1016:01 node 0x10, 100 ms
  enable(0);
  rpdo1(0x07, 0);  // disable operation, then shutdown: the clean stop
  ASSERT_EQ(sync_statusword(), 0x0233);
  rpdo1(0x06, 0);
  ASSERT_EQ(sync_statusword(), 0x0231);
  t = 1000 * kMs;
  EXPECT_TRUE(send(0x710, {0x05}).empty());
  drain();
  dev->poll(t + 50 * kMs);
  drain();
  EXPECT_EQ(dev->torque_mode(), TorqueMode::kOff);
  const DriveState before = dev->drive_state();
  dev->poll(t + 101 * kMs);
  const std::vector<Sent> out = drain();  // its own heartbeat (0x701), and the EMCY
  EXPECT_EQ(std::count(out.begin(), out.end(), Sent{0x081, {0x30, 0x81, 0x11, 0, 0, 0, 0, 0}}), 1);
  EXPECT_EQ(dev->drive_state(), before);
  EXPECT_EQ(dev->error_code(), 0);
  EXPECT_EQ(dev->counters().heartbeat_losses, 1u);
}

TEST_F(DriveDeviceTest, LeavingOperationalWithTorqueOnFaultsTheDrive) {
  power_on();
  enable(0);
  EXPECT_EQ(nmt(0x80), (std::vector<Sent>{{0x081, {0x00, 0x81, 0x11, 0, 0, 0, 0, 0}}}));
  EXPECT_EQ(dev->drive_state(), DriveState::kFault);  // no torque: no ramp to wait for

  DriveDeviceConfig c = test_config();
  c.fault_on_leaving_operational = false;
  make(c);
  power_on();
  enable(0);
  EXPECT_TRUE(nmt(0x80).empty());
  EXPECT_EQ(dev->drive_state(), DriveState::kOperationEnabled);
}

// ---- NMT ----

TEST_F(DriveDeviceTest, StoppedTakesOnlyNmtAndSendsHeartbeats) {
  power_on();
  ASSERT_TRUE(nmt(0x01).empty());
  ASSERT_EQ(sync().size(), 1u);
  EXPECT_TRUE(nmt(0x02, 0).empty());  // stop, to all nodes
  EXPECT_EQ(dev->nmt_state(), NmtState::kStopped);
  EXPECT_TRUE(sync().empty());
  EXPECT_TRUE(rpdo1(0x06, 0).empty());
  EXPECT_TRUE(send(0x601, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}).empty());
  dev->poll(100 * kMs);
  EXPECT_EQ(drain(), (std::vector<Sent>{{0x701, {0x04}}}));
  EXPECT_TRUE(nmt(0x01, 2).empty());  // for another node
  EXPECT_EQ(dev->nmt_state(), NmtState::kStopped);
  EXPECT_TRUE(nmt(0x01).empty());
  EXPECT_EQ(sync().size(), 1u);
  EXPECT_EQ(dev->drive_state(), DriveState::kSwitchOnDisabled);  // the stopped RPDO: dropped
}

TEST_F(DriveDeviceTest, ResetCommunicationRestoresTheDefaultMappingAndBootsAgain) {
  power_on();
  sdo_ok({0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x80});
  sdo_ok({0x2F, 0x00, 0x1A, 0x00, 0x00, 0, 0, 0});
  sdo_ok({0x23, 0x00, 0x1A, 0x01, 0x10, 0x00, 0x41, 0x60});
  sdo_ok({0x2F, 0x00, 0x1A, 0x00, 0x01, 0, 0, 0});
  sdo_ok({0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x00});
  sdo_ok({0x2B, 0x17, 0x10, 0x00, 50, 0x00, 0, 0});
  sdo_ok({0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0});

  EXPECT_EQ(nmt(0x82), (std::vector<Sent>{{0x701, {0x00}}}));
  EXPECT_EQ(dev->nmt_state(), NmtState::kPreOperational);
  EXPECT_EQ(sdo({0x40, 0x00, 0x1A, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4F, 0x00, 0x1A, 0x00, 0x03, 0, 0, 0}));
  EXPECT_EQ(sdo({0x40, 0x17, 0x10, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4B, 0x17, 0x10, 0x00, 100, 0, 0, 0}));
  EXPECT_EQ(sdo({0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0}),  // the application keeps its mode
            (Bytes{0x4F, 0x61, 0x60, 0x00, 0x0A, 0, 0, 0}));
  ASSERT_TRUE(nmt(0x01).empty());
  const auto out = sync();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].data.size(), 8u);

  // Reset node: the application too.
  EXPECT_EQ(nmt(0x81), (std::vector<Sent>{{0x701, {0x00}}}));
  EXPECT_EQ(sdo({0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4F, 0x61, 0x60, 0x00, 0x00, 0, 0, 0}));
}

TEST_F(DriveDeviceTest, ResetCommunicationWhileEnabledFaultsAfterTheBootUp) {
  power_on();
  enable(0);
  EXPECT_EQ(nmt(0x82),
            (std::vector<Sent>{{0x701, {0x00}}, {0x081, {0x00, 0x81, 0x11, 0, 0, 0, 0, 0}}}));
  EXPECT_EQ(dev->drive_state(), DriveState::kFault);
  EXPECT_EQ(dev->dictionary().value<std::uint8_t>(0x1001, 0), 0x11);
}

TEST_F(DriveDeviceTest, CountsAndRefusesAWrongLengthRpdo) {
  power_on();
  ASSERT_TRUE(nmt(0x01).empty());
  EXPECT_EQ(send(0x201, {0x06, 0x00, 0xF4}),
            (std::vector<Sent>{{0x081, {0x10, 0x82, 0x11, 0, 0, 0, 0, 0}}}));
  EXPECT_EQ(dev->counters().rpdo_length_errors, 1u);
  EXPECT_EQ(sync_statusword(), 0x0250);                  // not applied
  EXPECT_TRUE(send(0x201, {0x06, 0x00, 0xF4}).empty());  // the same run: no second EMCY
  EXPECT_TRUE(send(0x201, {0x06, 0x00, 0xF4, 0x01, 0x00}).empty());
  EXPECT_EQ(dev->counters().rpdo_length_errors, 3u);
  EXPECT_EQ(sync_statusword(), 0x0250);
  rpdo1(0x06, 0);  // a good one ends the run
  EXPECT_EQ(send(0x201, {0x06, 0x00, 0xF4, 0x01, 0x00}),
            (std::vector<Sent>{{0x081, {0x20, 0x82, 0x11, 0, 0, 0, 0, 0}}}));
  EXPECT_EQ(sync_statusword(), 0x0231);                            // the good one acted
  EXPECT_EQ(dev->dictionary().value<std::uint8_t>(0x1001, 0), 0);  // no drive fault
}

TEST_F(DriveDeviceTest, RevertsAnRpdoMappedModeThatIsNotSupported) {
  power_on();
  sdo_ok({0x23, 0x00, 0x14, 0x01, 0x01, 0x02, 0x00, 0x80});
  sdo_ok({0x2F, 0x00, 0x16, 0x00, 0x00, 0, 0, 0});
  sdo_ok({0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60});
  sdo_ok({0x23, 0x00, 0x16, 0x02, 0x08, 0x00, 0x60, 0x60});
  sdo_ok({0x2F, 0x00, 0x16, 0x00, 0x02, 0, 0, 0});
  sdo_ok({0x23, 0x00, 0x14, 0x01, 0x01, 0x02, 0x00, 0x00});
  ASSERT_TRUE(nmt(0x01).empty());
  send(0x201, {0x06, 0x00, 0x0A});
  EXPECT_EQ(sync_statusword(), 0x0231);
  EXPECT_EQ(dev->dictionary().value<std::int8_t>(0x6061, 0), 10);
  send(0x201, {0x06, 0x00, 0x09});
  sync();
  EXPECT_EQ(dev->counters().rpdo_refused_values, 1u);
  EXPECT_EQ(sdo({0x40, 0x60, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0}));
}

TEST_F(DriveDeviceTest, IgnoresSyncOutsideOperationalAndCountsMalformedOnes) {
  power_on();
  EXPECT_TRUE(sync().empty());
  ASSERT_TRUE(nmt(0x01).empty());
  EXPECT_TRUE(send(0x080, {0x01, 0x02}).empty());
  EXPECT_EQ(dev->counters().sync_errors, 1u);
  EXPECT_EQ(send(0x080, {0x05}).size(), 1u);  // with a counter
}

// ---- local control (the drive's own controller) ----

// Statuswords under local control: bit 9 (remote) clear, bit 4 voltage enabled, bit 5 quick stop
// where the state has it, bit 12 in Operation enabled with CST displayed.
constexpr std::uint16_t kLocalSwitchOnDisabled = 0x0050;
constexpr std::uint16_t kLocalReadyToSwitchOn = 0x0031;
constexpr std::uint16_t kLocalSwitchedOn = 0x0033;
constexpr std::uint16_t kLocalOperationEnabledCst = 0x1037;
constexpr std::uint16_t kLocalFault = 0x0018;

TEST_F(DriveDeviceTest, LocalControlWalksToOperationEnabledInCstAndMakesTheTargetTorque) {
  dev->set_local_control(true, t);
  EXPECT_TRUE(dev->local_control());
  EXPECT_FALSE(dev->local_command(0x06, 0, t));  // not powered on yet
  EXPECT_FALSE(dev->local_enable(t));
  power_on();
  EXPECT_EQ(dev->statusword(), kLocalSwitchOnDisabled);
  ASSERT_TRUE(nmt(0x01).empty());

  // One transition per call, as a master walks it: 0x0006, 0x0007, 0x000F.
  EXPECT_FALSE(dev->local_enable(t));
  EXPECT_EQ(dev->statusword(), kLocalReadyToSwitchOn);
  EXPECT_EQ(dev->dictionary().value<std::uint16_t>(0x6040, 0), 0x0006);
  EXPECT_FALSE(dev->local_enable(t));
  EXPECT_EQ(dev->statusword(), kLocalSwitchedOn);
  EXPECT_TRUE(dev->local_enable(t));
  EXPECT_EQ(dev->drive_state(), DriveState::kOperationEnabled);
  EXPECT_EQ(dev->statusword(), 0x0037);  // no mode selected yet: bit 12 clear
  EXPECT_TRUE(dev->local_enable(t));     // already there: nothing more

  // No mode, no torque; the local side selects CST (only what 0x6502 lists).
  ASSERT_TRUE(dev->local_command(0x0F, 500, t));
  EXPECT_EQ(dev->torque_command_nm(), 0.0);
  EXPECT_FALSE(dev->local_mode(kModeCsv, t));
  EXPECT_EQ(dev->dictionary().value<std::int8_t>(0x6060, 0), 0);
  ASSERT_TRUE(dev->local_mode(kModeCst, t));
  EXPECT_EQ(dev->dictionary().value<std::int8_t>(0x6061, 0), 10);
  EXPECT_EQ(dev->statusword(), kLocalOperationEnabledCst);
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 10.0);  // 500 ‰ of 20 N·m, at once (no SYNC)

  // The bus reads what the local side commands: 0x6040, 0x6071, 0x6041 by SDO, and the TPDO1.
  EXPECT_EQ(sdo({0x40, 0x40, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4B, 0x40, 0x60, 0x00, 0x0F, 0x00, 0, 0}));
  EXPECT_EQ(sdo({0x40, 0x71, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4B, 0x71, 0x60, 0x00, 0xF4, 0x01, 0, 0}));
  EXPECT_EQ(sdo({0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x4B, 0x41, 0x60, 0x00, 0x37, 0x10, 0, 0}));
  dev->set_actual(0.0, dev->torque_command_nm());
  EXPECT_EQ(sync(), (std::vector<Sent>{{0x181, {0x37, 0x10, 0, 0, 0, 0, 0xF4, 0x01}}}));

  ASSERT_TRUE(dev->local_command(0x0F, -250, t));
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), -5.0);
  dev->set_actual(0.0, dev->torque_command_nm());  // -250 = 0xFF06
  EXPECT_EQ(sync(), (std::vector<Sent>{{0x181, {0x37, 0x10, 0, 0, 0, 0, 0x06, 0xFF}}}));
  ASSERT_TRUE(dev->local_command(0x07, -250, t));  // disable operation (5)
  EXPECT_EQ(dev->statusword(), kLocalSwitchedOn);
  EXPECT_EQ(dev->torque_command_nm(), 0.0);
  EXPECT_TRUE(dev->local_enable(t));  // enable operation (4), with target 0
  EXPECT_EQ(dev->torque_command_nm(), 0.0);
  EXPECT_EQ(dev->dictionary().value<std::int16_t>(0x6071, 0), 0);
}

TEST_F(DriveDeviceTest, RefusesTheBusControlwordAndTargetWhileLocal) {
  power_on();
  sdo_ok({0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0});
  ASSERT_TRUE(nmt(0x01).empty());
  EXPECT_FALSE(dev->local_command(0x06, 0, t));  // local control off: the bus's
  EXPECT_FALSE(dev->local_mode(kModeCst, t));
  rpdo1(0x06, 0);  // held for the next SYNC ...
  dev->set_local_control(true, t);
  EXPECT_EQ(sync_statusword(), kLocalSwitchOnDisabled);  // ... and dropped: not actuated

  // Every RPDO is refused, counted, with no EMCY (even one of the wrong length).
  EXPECT_TRUE(rpdo1(0x06, 300).empty());
  EXPECT_TRUE(send(0x201, {0x06, 0x00}).empty());
  EXPECT_EQ(dev->counters().rpdo_refused_local, 2u);
  EXPECT_EQ(dev->counters().rpdo_length_errors, 0u);
  EXPECT_EQ(sync_statusword(), kLocalSwitchOnDisabled);
  EXPECT_EQ(dev->dictionary().value<std::int16_t>(0x6071, 0), 0);

  // SDO writes of 0x6040 and 0x6071: abort 0x08000021 (local control); 0x6060 is still taken.
  EXPECT_EQ(sdo({0x2B, 0x40, 0x60, 0x00, 0x06, 0x00, 0, 0}),
            (Bytes{0x80, 0x40, 0x60, 0x00, 0x21, 0x00, 0x00, 0x08}));
  EXPECT_EQ(sdo({0x2B, 0x71, 0x60, 0x00, 0x2C, 0x01, 0, 0}),
            (Bytes{0x80, 0x71, 0x60, 0x00, 0x21, 0x00, 0x00, 0x08}));
  EXPECT_EQ(dev->drive_state(), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(dev->dictionary().value<std::int16_t>(0x6071, 0), 0);
  sdo_ok({0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0});

  // The local side enables and commands; the bus's disable voltage does nothing.
  for (int k = 0; k < 3 && !dev->local_enable(t); ++k) {
  }
  ASSERT_TRUE(dev->local_command(0x0F, 500, t));
  rpdo1(0x00, 0);
  EXPECT_EQ(sync_statusword(), kLocalOperationEnabledCst);
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 10.0);
  EXPECT_EQ(dev->counters().rpdo_refused_local, 3u);

  // Back to the bus: bit 9 set again, nothing changed until its next RPDO acts.
  dev->set_local_control(false, t);
  EXPECT_FALSE(dev->local_control());
  EXPECT_EQ(dev->statusword(), 0x1237);
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 10.0);
  EXPECT_FALSE(dev->local_command(0x00, 0, t));
  rpdo1(0x0F, -250);
  sync();
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), -5.0);
  EXPECT_EQ(dev->counters().rpdo_refused_local, 3u);
}

TEST_F(DriveDeviceTest, ALocallyRunDriveLeavesAFaultOnlyByALocalRisingEdgeOfBit7) {
  power_on();
  ASSERT_TRUE(nmt(0x01).empty());
  dev->set_local_control(true, t);
  ASSERT_TRUE(dev->local_mode(kModeCst, t));
  for (int k = 0; k < 3 && !dev->local_enable(t); ++k) {
  }
  ASSERT_TRUE(dev->local_command(0x0F, 500, t));  // 10 N·m
  drain();

  t = 1000 * kMs;
  dev->raise_fault(0x2310, t);
  EXPECT_EQ(drain(), (std::vector<Sent>{{0x081, {0x10, 0x23, 0x03, 0, 0, 0, 0, 0}}}));
  EXPECT_EQ(dev->drive_state(), DriveState::kFaultReactionActive);
  dev->poll(t + 50 * kMs);  // the ramp, 10 N·m at 200 N·m/s
  EXPECT_EQ(dev->drive_state(), DriveState::kFault);
  EXPECT_EQ(dev->torque_command_nm(), 0.0);
  t += 50 * kMs;
  EXPECT_EQ(sync_statusword(), kLocalFault);

  // The walk never resets a fault; the bus's fault reset is refused.
  EXPECT_FALSE(dev->local_enable(t));
  EXPECT_EQ(dev->dictionary().value<std::uint16_t>(0x6040, 0), 0x0000);
  EXPECT_TRUE(rpdo1(0x80, 0).empty());
  EXPECT_EQ(sync_statusword(), kLocalFault);
  EXPECT_EQ(dev->error_code(), 0x2310);

  // The local rising edge of bit 7: transition 15, the EMCY "error reset" at once.
  ASSERT_TRUE(dev->local_command(0x80, 0, t));
  EXPECT_EQ(drain(), (std::vector<Sent>{{0x081, {0, 0, 0, 0, 0, 0, 0, 0}}}));
  EXPECT_EQ(dev->drive_state(), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(dev->error_code(), 0);
  EXPECT_EQ(dev->dictionary().value<std::uint8_t>(0x1001, 0), 0);

  // Bit 7 held high resets no new fault: only the next rising edge does.
  dev->raise_fault(0x4310, t);  // no torque: straight to Fault
  EXPECT_EQ(drain(), (std::vector<Sent>{{0x081, {0x10, 0x43, 0x09, 0, 0, 0, 0, 0}}}));
  ASSERT_TRUE(dev->local_command(0x80, 0, t));
  EXPECT_EQ(dev->drive_state(), DriveState::kFault);
  ASSERT_TRUE(dev->local_command(0x00, 0, t));
  EXPECT_EQ(dev->drive_state(), DriveState::kFault);
  ASSERT_TRUE(dev->local_command(0x80, 0, t));
  EXPECT_EQ(dev->drive_state(), DriveState::kSwitchOnDisabled);
  for (int k = 0; k < 3 && !dev->local_enable(t); ++k) {
  }
  ASSERT_TRUE(dev->local_command(0x0F, 500, t));
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 10.0);
  EXPECT_EQ(sync_statusword(), kLocalOperationEnabledCst);
}

TEST_F(DriveDeviceTest, LocalControlRunsInPreOperationalAndLeavingOperationalStillFaults) {
  power_on();
  dev->set_local_control(true, t);
  ASSERT_TRUE(dev->local_mode(kModeCst, t));
  for (int k = 0; k < 3 && !dev->local_enable(t); ++k) {
  }
  ASSERT_TRUE(dev->local_command(0x0F, 250, t));
  EXPECT_DOUBLE_EQ(dev->torque_command_nm(), 5.0);
  EXPECT_TRUE(sync().empty());  // pre-operational: no PDO
  ASSERT_TRUE(nmt(0x01).empty());
  dev->set_actual(0.0, dev->torque_command_nm());
  EXPECT_EQ(sync(), (std::vector<Sent>{{0x181, {0x37, 0x10, 0, 0, 0, 0, 0xFA, 0x00}}}));

  // The bus's error behaviour holds: out of operational with the power stage on, 0x8100.
  EXPECT_EQ(nmt(0x80), (std::vector<Sent>{{0x081, {0x00, 0x81, 0x11, 0, 0, 0, 0, 0}}}));
  EXPECT_EQ(dev->drive_state(), DriveState::kFaultReactionActive);
  EXPECT_TRUE(dev->local_control());  // an NMT command does not end local control
}

TEST_F(DriveDeviceTest, LocalControlAllocatesNothing) {
  power_on();
  const can::Frame start = frame(0x000, {0x01, 0x01});
  const can::Frame sync_frame = frame(0x080, {});
  const can::Frame rpdo = frame(0x201, {0x00, 0x00, 0x00, 0x00});
  can::Frame out;
  std::size_t sent = 0;
  test::AllocationGuard guard;
  std::int64_t now = 0;
  dev->on_frame(start, now);
  for (int round = 0; round < 3; ++round) {
    dev->set_local_control(true, now);
    (void)dev->local_mode(kModeCst, now);
    for (int k = 0; k < 4; ++k) {
      now += kMs;
      (void)dev->local_enable(now);
      dev->on_frame(rpdo, now);
      dev->on_frame(sync_frame, now);
    }
    (void)dev->local_command(0x0F, 300, now);
    dev->raise_fault(0x2310, now);
    dev->poll(now + 100 * kMs);
    (void)dev->local_command(0x00, 0, now);
    (void)dev->local_command(0x80, 0, now);
    dev->set_local_control(false, now);
    dev->on_frame(rpdo, now);
    dev->on_frame(sync_frame, now);
    while (dev->pop(out)) ++sent;
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_GT(sent, 10u);
}

// ---- real-time safety ----

TEST_F(DriveDeviceTest, AllocatesNothingOnTheFrameSyncAndPollPaths) {
  power_on();
  std::vector<can::Frame> session;
  auto add = [&](std::uint32_t id, const Bytes& b) { session.push_back(frame(id, b)); };
  add(0x601, {0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0});
  add(0x601, {0x23, 0x16, 0x10, 0x01, 0x64, 0x00, 0x10, 0x00});
  add(0x601, {0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0});  // segmented upload
  add(0x601, {0x60, 0, 0, 0, 0, 0, 0, 0});
  add(0x601, {0x70, 0, 0, 0, 0, 0, 0, 0});
  add(0x601, {0x60, 0, 0, 0, 0, 0, 0, 0});
  add(0x601, {0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x80});
  add(0x601, {0x2F, 0x00, 0x1A, 0x00, 0x00, 0, 0, 0});
  add(0x601, {0x23, 0x00, 0x1A, 0x01, 0x10, 0x00, 0x41, 0x60});
  add(0x601, {0x2F, 0x00, 0x1A, 0x00, 0x01, 0, 0, 0});
  add(0x601, {0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x00});
  add(0x000, {0x01, 0x01});
  add(0x710, {0x05});
  for (const std::uint8_t cw : {0x06, 0x07, 0x0F}) {
    add(0x201, {cw, 0x00, 0xF4, 0x01});
    add(0x080, {});
  }
  add(0x201, {0x0F, 0x00, 0xF4});  // wrong length
  add(0x201, {0x02, 0x00, 0xF4, 0x01});
  add(0x080, {});
  add(0x000, {0x80, 0x01});
  add(0x000, {0x82, 0x01});
  add(0x000, {0x01, 0x01});
  add(0x201, {0x80, 0x00, 0x00, 0x00});
  add(0x080, {});
  add(0x000, {0x02, 0x01});
  add(0x601, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0});
  add(0x000, {0x81, 0x01});

  const can::Frame reset_node = frame(0x000, {0x81, 0x01});
  std::size_t sent = 0;
  can::Frame out;
  test::AllocationGuard guard;
  std::int64_t now = 0;
  for (int round = 0; round < 3; ++round) {
    for (const can::Frame& f : session) {
      now += kMs;
      dev->set_actual(100.0, 3.0);
      dev->on_frame(f, now);
      dev->poll(now);
      while (dev->pop(out)) ++sent;
    }
    now += 500 * kMs;
    dev->poll(now);  // heartbeat lost, SDO idle
    dev->raise_fault(0x2310, now);
    dev->poll(now + 100 * kMs);
    while (dev->pop(out)) ++sent;
    dev->on_frame(reset_node, now);
  }
  const std::size_t allocations = guard.count();
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(sent, 30u);
}

// ---- the EDS ----

std::map<std::string, std::map<std::string, std::string>> parse_ini(const std::string& text) {
  std::map<std::string, std::map<std::string, std::string>> ini;
  std::istringstream in(text);
  std::string line, section;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == ';') continue;
    if (line.front() == '[' && line.back() == ']') {
      section = line.substr(1, line.size() - 2);
      ini[section];
      continue;
    }
    const auto eq = line.find('=');
    if (eq != std::string::npos) ini[section][line.substr(0, eq)] = line.substr(eq + 1);
  }
  return ini;
}

TEST_F(DriveDeviceTest, WritesAnEdsThatDescribesItsPdosAndMappableObjects) {
  EdsInfo info;
  info.file_name = "wtsim-drive.eds";
  info.vendor_name = "wtsim";
  auto ini = parse_ini(dev->write_eds(info));
  EXPECT_EQ(ini["DeviceInfo"]["NrOfRXPDO"], "4");
  EXPECT_EQ(ini["DeviceInfo"]["NrOfTXPDO"], "4");
  EXPECT_EQ(ini["DeviceInfo"]["VendorNumber"], "0x12345678");
  EXPECT_EQ(ini["DeviceInfo"]["ProductNumber"], "0x402");
  EXPECT_EQ(ini["DeviceInfo"]["ProductName"], "wtsim emulated drive");
  for (const char* s : {"6071", "606C", "6041", "6040", "6077", "60B2", "6060", "6061"})
    EXPECT_EQ(ini[s]["PDOMapping"], "1") << s;
  EXPECT_EQ(ini["6071"]["AccessType"], "rww");
  EXPECT_EQ(ini["6041"]["AccessType"], "ro");
  EXPECT_EQ(ini["6076"]["PDOMapping"], "0");
  EXPECT_EQ(ini["1000"]["DefaultValue"], "0x20192");
  EXPECT_EQ(ini["60A9"]["DefaultValue"], "0xFDB44700");
  EXPECT_EQ(ini["6076"]["DefaultValue"], "0x4E20");
  EXPECT_EQ(ini["1400sub1"]["DefaultValue"], "$NODEID+0x200");
  EXPECT_EQ(ini["1800sub1"]["DefaultValue"], "$NODEID+0x40000180");
  EXPECT_EQ(ini["1A00"]["SubNumber"], "9");
  EXPECT_EQ(ini["1A00sub0"]["DefaultValue"], "0x3");
  EXPECT_EQ(ini["1A00sub1"]["DefaultValue"], "0x60410010");
  EXPECT_EQ(ini["1600sub2"]["DefaultValue"], "0x60710010");
}

// ---- configuration ----

TEST(DriveDeviceConfigTest, RefusesWhatTheDeviceCannotHonour) {
  auto bad = [](auto change) {
    DriveDeviceConfig c = test_config();
    change(c);
    return c;
  };
  EXPECT_NO_THROW(validate(test_config()));
  EXPECT_THROW(validate(bad([](auto& c) { c.node_id = 0; })), std::invalid_argument);
  EXPECT_THROW(validate(bad([](auto& c) { c.node_id = 128; })), std::invalid_argument);
  EXPECT_THROW(validate(bad([](auto& c) { c.identity.device_type = 0x00020191; })),
               std::invalid_argument);
  EXPECT_THROW(validate(bad([](auto& c) { c.rated_torque_mnm = 0; })), std::invalid_argument);
  EXPECT_THROW(validate(bad([](auto& c) { c.velocity_exponent = 4; })), std::invalid_argument);
  EXPECT_THROW(validate(bad([](auto& c) { c.heartbeat_consumer = 0x01000064; })),
               std::invalid_argument);
  EXPECT_THROW(validate(bad([](auto& c) { c.heartbeat_consumer = 0x00010064; })),
               std::invalid_argument);
  EXPECT_THROW(validate(bad([](auto& c) {
                 c.drive.supported_modes = supported_mode_bit(kModeCsv);
                 c.drive.mode = 0;
               })),
               std::invalid_argument);
  const DriveDeviceConfig bad_option = bad([](auto& c) { c.drive.quick_stop_option = 9; });
  EXPECT_THROW({ const DriveDevice d(bad_option); }, std::invalid_argument);
}

// ---- writes the dictionary cannot hold (a drive file for another drive, no EDS) ----

TEST_F(DriveDeviceTest, AWriteToAnObjectItLacksIsAbortedByDefault) {
  power_on();
  // 60C2:01 (interpolation time period, u8) does not exist in this dictionary: CiA 301 0x06020000.
  EXPECT_EQ(sdo({0x2F, 0xC2, 0x60, 0x01, 40, 0, 0, 0}),
            (Bytes{0x80, 0xC2, 0x60, 0x01, 0x00, 0x00, 0x02, 0x06}));
  EXPECT_TRUE(dev->foreign_writes().empty());
}

TEST_F(DriveDeviceTest, ForeignWritesAreTakenKeptAndListedOncePerObject) {
  DriveDeviceConfig c = test_config();
  c.accept_foreign_writes = true;
  make(c);
  power_on();
  // Expedited downloads of 1, 2 and 4 bytes (0x2F, 0x2B, 0x23) and one without a size (0x22):
  // each answered 0x60 with its multiplexer, as a drive that has the object would.
  sdo_ok({0x2F, 0xC2, 0x60, 0x01, 40, 0, 0, 0});
  sdo_ok({0x2F, 0xC2, 0x60, 0x02, 0xFD, 0, 0, 0});  // -3 as i8
  sdo_ok({0x2B, 0x07, 0x60, 0x00, 0x03, 0x00, 0, 0});
  sdo_ok({0x23, 0x00, 0x21, 0x00, 0x78, 0x56, 0x34, 0x12});
  sdo_ok({0x2F, 0xC2, 0x60, 0x01, 50, 0, 0, 0});  // the same object again
  const auto w = dev->foreign_writes();
  ASSERT_EQ(w.size(), 4u);
  EXPECT_EQ(w[0].index, 0x60C2);
  EXPECT_EQ(w[0].subindex, 1);
  EXPECT_EQ(w[0].size, 1);
  EXPECT_EQ(w[0].value, 50u);
  EXPECT_EQ(w[0].count, 2u);
  EXPECT_EQ(w[1].value, 0xFDu);
  EXPECT_EQ(w[2].index, 0x6007);
  EXPECT_EQ(w[2].size, 2);
  EXPECT_EQ(w[2].value, 3u);
  EXPECT_EQ(w[3].size, 4);
  EXPECT_EQ(w[3].value, 0x12345678u);
  // An upload of what was written answers it (expedited, 1 byte: 0x4F); one never written is the
  // standard's abort still.
  EXPECT_EQ(sdo({0x40, 0xC2, 0x60, 0x01, 0, 0, 0, 0}),
            (Bytes{0x4F, 0xC2, 0x60, 0x01, 50, 0, 0, 0}));
  EXPECT_EQ(sdo({0x40, 0xC2, 0x60, 0x03, 0, 0, 0, 0}),
            (Bytes{0x80, 0xC2, 0x60, 0x03, 0x00, 0x00, 0x02, 0x06}));
  // Objects it has keep their own rules: 0x6041 is read-only (0x06010002).
  EXPECT_EQ(sdo({0x2B, 0x41, 0x60, 0x00, 0, 0, 0, 0}),
            (Bytes{0x80, 0x41, 0x60, 0x00, 0x02, 0x00, 0x01, 0x06}));
  // A subindex beyond an object it has is a foreign object too (0x1018:07).
  sdo_ok({0x23, 0x18, 0x10, 0x07, 1, 0, 0, 0});
  EXPECT_EQ(dev->foreign_writes().size(), 5u);
}

TEST_F(DriveDeviceTest, ForeignWritesBeyondTheCapacityGetTheAbort) {
  DriveDeviceConfig c = test_config();
  c.accept_foreign_writes = true;
  make(c);
  power_on();
  for (std::size_t i = 0; i < DriveDevice::kMaxForeignWrites; ++i)
    sdo_ok({0x2F, static_cast<std::uint8_t>(i), 0x30, 0x00, 1, 0, 0, 0});  // 0x3000 + i
  EXPECT_EQ(sdo({0x2F, 0xFF, 0x30, 0x00, 1, 0, 0, 0}),
            (Bytes{0x80, 0xFF, 0x30, 0x00, 0x00, 0x00, 0x02, 0x06}));
  EXPECT_EQ(dev->foreign_writes().size(), DriveDevice::kMaxForeignWrites);
}

TEST_F(DriveDeviceTest, TakingAForeignWriteDoesNotAllocate) {
  DriveDeviceConfig c = test_config();
  c.accept_foreign_writes = true;
  make(c);
  power_on();
  const can::Frame f = frame(0x601, {0x2F, 0xC2, 0x60, 0x01, 40, 0, 0, 0});
  const test::AllocationGuard guard;
  dev->on_frame(f, t);
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(drain().size(), 1u);
}

// ---- the velocity modes: the drive's own speed loop (CSV 9, PV 3) ----

// Little-endian bytes of an SDO expedited download of 4 bytes.
Bytes download32(std::uint16_t index, std::uint8_t sub, std::uint32_t v) {
  return {0x23,
          static_cast<std::uint8_t>(index),
          static_cast<std::uint8_t>(index >> 8),
          sub,
          static_cast<std::uint8_t>(v),
          static_cast<std::uint8_t>(v >> 8),
          static_cast<std::uint8_t>(v >> 16),
          static_cast<std::uint8_t>(v >> 24)};
}

// The shaft the speed loop drives, integrated here on its own: J dω/dt = T, the torque held
// over each 1 ms step (exact for a held torque).
struct Shaft {
  double inertia = 0.5;
  double speed = 0.0;
  void advance(double torque_nm, double dt_s) { speed += torque_nm / inertia * dt_s; }
};

class DriveDeviceSpeedTest : public DriveDeviceTest {
 protected:
  static constexpr double kCount = 2.0 * std::numbers::pi / 60.0 * 1e-3;  // rad/s per 0x606C
  void SetUp() override {
    DriveDeviceConfig c = test_config();  // 20 N·m rated, 0x6072 = 1000 ‰: ±20 N·m
    c.speed_loop.inertia_kgm2 = shaft.inertia;
    c.drive.supported_modes = 0x304;  // CST, CSV, PV
    make(c);
    power_on();
  }
  // Mode m by SDO, NMT start, the 402 walk in RPDO1 (target torque 0) to Operation enabled.
  void enable_in(std::int8_t m) {
    sdo_ok({0x2F, 0x60, 0x60, 0x00, static_cast<std::uint8_t>(m), 0, 0, 0});
    ASSERT_TRUE(nmt(0x01).empty());
    for (const std::uint16_t cw : {0x06, 0x07, 0x0F}) {
      rpdo1(cw, 0);
      (void)sync();
    }
    ASSERT_EQ(dev->drive_state(), DriveState::kOperationEnabled);
    ASSERT_TRUE(dev->speed_mode());
  }
  // `seconds` of 1 ms physics steps: the device's loop on the shaft's speed, then the shaft.
  void run(double seconds, double* peak_torque = nullptr) {
    const int steps = static_cast<int>(std::lround(seconds * 1000.0));
    for (int i = 0; i < steps; ++i) {
      t += kMs;
      const double torque = dev->speed_mode_torque(shaft.speed, t);
      if (peak_torque) *peak_torque = std::max(*peak_torque, std::abs(torque));
      shaft.advance(torque, 1e-3);
    }
  }
  Shaft shaft;
};

TEST_F(DriveDeviceSpeedTest, SaysItHasCstCsvAndPvAndRefusesTheRest) {
  // 0x6502 = 0x304: bit 2 PV, bit 8 CSV, bit 9 CST (CiA 402).
  EXPECT_EQ(sdo({0x40, 0x02, 0x65, 0x00, 0, 0, 0, 0}),
            (Bytes{0x43, 0x02, 0x65, 0x00, 0x04, 0x03, 0x00, 0x00}));
  sdo_ok({0x2F, 0x60, 0x60, 0x00, 9, 0, 0, 0});
  sdo_ok({0x2F, 0x60, 0x60, 0x00, 3, 0, 0, 0});
  // CSP (8) is not supported: 0x06090030.
  EXPECT_EQ(sdo({0x2F, 0x60, 0x60, 0x00, 8, 0, 0, 0}),
            (Bytes{0x80, 0x60, 0x60, 0x00, 0x30, 0x00, 0x09, 0x06}));
}

TEST_F(DriveDeviceSpeedTest, CsvFollowsTheTargetVelocityWithinItsTorqueLimit) {
  // RPDO2 remapped to 0x60FF by the standard sequence, in pre-operational.
  sdo_ok(download32(0x1401, 1, 0x80000301));
  sdo_ok({0x2F, 0x01, 0x16, 0x00, 0, 0, 0, 0});
  sdo_ok(download32(0x1601, 1, 0x60FF0020));
  sdo_ok({0x2F, 0x01, 0x16, 0x00, 1, 0, 0, 0});
  sdo_ok(download32(0x1401, 1, 0x00000301));
  enable_in(9);
  const auto target = static_cast<std::int32_t>(std::lround(100.0 / kCount));  // 100 rad/s
  auto rpdo2 = [&](std::int32_t v) {
    const auto u = static_cast<std::uint32_t>(v);
    send(0x301, {static_cast<std::uint8_t>(u), static_cast<std::uint8_t>(u >> 8),
                 static_cast<std::uint8_t>(u >> 16), static_cast<std::uint8_t>(u >> 24)});
    (void)sync();  // synchronous: in effect from the next SYNC
  };
  rpdo2(target);
  double peak = 0.0;
  bool limited_seen = false;
  for (int k = 0; k < 150; ++k) {  // 6 s of 40 ms cycles
    run(0.04, &peak);
    if ((dev->statusword() & 0x0800) != 0) limited_seen = true;
    rpdo2(target);
  }
  // 100 rad/s on 0.5 kg·m² at ±20 N·m takes at least 2.5 s; the loop then settles on it.
  EXPECT_LE(peak, 20.0 + 1e-9);
  EXPECT_TRUE(limited_seen);  // bit 11 while at the limit
  EXPECT_NEAR(shaft.speed, 100.0, 0.05);
  EXPECT_NEAR(dev->torque_command_nm(), 0.0, 0.05);  // no friction: no torque to hold it
  EXPECT_EQ(dev->statusword() & 0x0800, 0);
}

TEST_F(DriveDeviceSpeedTest, PvRampsAtItsProfileAccelerationAndSaysWhenItIsThere) {
  // 0x6083 = 0x6084 = 20 rad/s² in 0x606C units per second; 0x60FF = 50 rad/s.
  const auto ramp = static_cast<std::uint32_t>(std::lround(20.0 / kCount));
  sdo_ok(download32(0x6083, 0, ramp));
  sdo_ok(download32(0x6084, 0, ramp));
  enable_in(3);
  sdo_ok(download32(0x60FF, 0, static_cast<std::uint32_t>(std::lround(50.0 / kCount))));
  // The reference is 20 t up to 50 rad/s at 2.5 s; the PI (ζ = 1, ω_c = 2π·2 Hz) follows a ramp
  // with a lag of at most 2ζ·a/ω_c = 3.2 rad/s (no friction: 0 once it has settled).
  const double lag = 2.0 * 20.0 / (2.0 * std::numbers::pi * 2.0);
  for (int k = 1; k <= 20; ++k) {
    run(0.1);
    const double ts = 0.1 * k;
    EXPECT_LE(shaft.speed, 20.0 * ts + 0.05) << ts;
    EXPECT_GE(shaft.speed, 20.0 * ts - lag - 0.05) << ts;
  }
  EXPECT_EQ(sync_statusword() & 0x0400, 0);  // not there yet: bit 10 clear
  run(2.0);
  EXPECT_NEAR(shaft.speed, 50.0, 0.3);
  // Within 0x606D (1 min⁻¹) for 0x606E (100 ms): bit 10 "target reached"; bit 12 clear.
  std::uint16_t sw = sync_statusword();
  EXPECT_EQ(sw & 0x0400, 0x0400);
  EXPECT_EQ(sw & 0x1000, 0);
  // To rest: 0x60FF = 0, down at 0x6084; within 0x606F for 0x6070: bit 12 "speed is 0".
  sdo_ok(download32(0x60FF, 0, 0));
  run(4.0);
  EXPECT_NEAR(shaft.speed, 0.0, 0.1);
  sw = sync_statusword();
  EXPECT_EQ(sw & 0x1000, 0x1000);
  EXPECT_EQ(sw & 0x0400, 0x0400);  // and 0 is its target
}

TEST_F(DriveDeviceSpeedTest, EnteringAVelocityModeIsBumpless) {
  // In CST at 250 ‰ (5 N·m), then 0x6060 = 9 by SDO with 0x60FF at the present speed: the speed
  // loop starts from the torque in force.
  sdo_ok({0x2F, 0x60, 0x60, 0x00, 10, 0, 0, 0});
  ASSERT_TRUE(nmt(0x01).empty());
  for (const std::uint16_t cw : {0x06, 0x07, 0x0F, 0x0F}) {
    rpdo1(cw, 250);
    (void)sync();
  }
  ASSERT_DOUBLE_EQ(dev->torque_command_nm(), 5.0);
  const std::int32_t counts = 286479;  // 30.0 rad/s, rounded to 0x606C's count
  sdo_ok(download32(0x60FF, 0, static_cast<std::uint32_t>(counts)));
  sdo_ok({0x2F, 0x60, 0x60, 0x00, 9, 0, 0, 0});
  ASSERT_TRUE(dev->speed_mode());
  t += kMs;
  EXPECT_DOUBLE_EQ(dev->speed_mode_torque(counts * dev->velocity_unit_radps(), t), 5.0);
}

TEST_F(DriveDeviceSpeedTest, TheSpeedLoopDoesNotAllocate) {
  enable_in(9);
  const test::AllocationGuard guard;
  run(1.0);
  EXPECT_EQ(guard.count(), 0u);
}

}  // namespace
}  // namespace wtsim::canopen
