// The transports: the offline bench's in-process frame bus, the fault-injecting corrupting
// transport, SocketCAN's setup errors; and the controller's bus node refusing what the corrupting
// transport makes of the drives' frames.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "wtsim/bench/bus_config.hpp"
#include "wtsim/bench/controller_node.hpp"
#include "wtsim/bench/emulator_node.hpp"
#include "wtsim/can/corrupting_transport.hpp"
#include "wtsim/can/in_process_bus.hpp"
#include "wtsim/can/socketcan.hpp"
#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/emulator/emulator_core.hpp"
#include "wtsim/model/turbine.hpp"
#include "wtsim/model/wind.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim::can {
namespace {

using ::testing::AnyOf;
using ::testing::HasSubstr;

Frame make_frame(std::uint32_t id, std::uint8_t len, std::uint32_t seq) {
  Frame f;
  f.id = id;
  f.len = len;
  for (std::uint8_t i = 0; i < 8; ++i) {
    f.data[i] = static_cast<std::uint8_t>((seq >> (8 * (i % 4))) ^ (i * 0x35u));
  }
  return f;
}

bool same_bytes(const Frame& a, const Frame& b, std::size_t n) {
  return std::memcmp(a.data, b.data, n) == 0;
}

std::uint32_t seq_of(const Frame& f) {
  std::uint32_t s = 0;
  for (std::uint8_t i = 0; i < 4; ++i) {
    s |= std::uint32_t{static_cast<std::uint8_t>(f.data[i] ^ (i * 0x35u))} << (8 * i);
  }
  return s;
}

TEST(InProcessBus, DeliversFramesBothWaysInOrder) {
  InProcessFrameBus bus;
  std::int64_t rx = -1;
  Frame got;
  const Frame sync = make_frame(0x080, 0, 1), rpdo = make_frame(0x201, 4, 2);
  ASSERT_EQ(bus.controller().send(sync), SendStatus::kOk);
  ASSERT_EQ(bus.controller().send(rpdo), SendStatus::kOk);
  // Not back to the sender.
  EXPECT_EQ(bus.controller().receive(got, 0, rx), RecvStatus::kTimeout);
  ASSERT_EQ(bus.drive().receive(got, 0, rx), RecvStatus::kMessage);
  EXPECT_EQ(got.id, 0x080u);
  EXPECT_EQ(got.len, 0);
  EXPECT_EQ(rx, 0);
  ASSERT_EQ(bus.drive().receive(got, 0, rx), RecvStatus::kMessage);
  EXPECT_EQ(got.id, 0x201u);
  EXPECT_EQ(got.len, 4);
  EXPECT_TRUE(same_bytes(got, rpdo, 8));
  EXPECT_EQ(bus.drive().receive(got, 0, rx), RecvStatus::kTimeout);
  // The other way.
  const Frame tpdo = make_frame(0x181, 8, 3);
  ASSERT_EQ(bus.drive().send(tpdo), SendStatus::kOk);
  ASSERT_EQ(bus.controller().receive(got, 0, rx), RecvStatus::kMessage);
  EXPECT_EQ(got.id, 0x181u);
  EXPECT_EQ(got.len, 8);
  EXPECT_TRUE(same_bytes(got, tpdo, 8));
  EXPECT_EQ(bus.controller().stats().sent, 2u);
  EXPECT_EQ(bus.controller().stats().received, 1u);
  EXPECT_EQ(bus.drive().stats().sent, 1u);
  EXPECT_EQ(bus.drive().stats().received, 2u);
}

TEST(InProcessBus, FullQueueIsCountedNotBlocking) {
  InProcessFrameBus bus;
  constexpr std::size_t kCap = BoundedQueue<Frame>::kCapacity;
  std::size_t ok = 0;
  for (std::uint32_t i = 0; i < 100; ++i) {
    const SendStatus st = bus.controller().send(make_frame(0x201, 4, i));
    if (st == SendStatus::kOk) {
      ++ok;
    } else {
      EXPECT_EQ(st, SendStatus::kBufferFull) << i;
    }
  }
  EXPECT_EQ(ok, kCap);
  EXPECT_EQ(bus.controller().stats().send_buffer_full, 100 - kCap);
  EXPECT_EQ(bus.controller().stats().sent, kCap);
  // The other direction is not affected.
  EXPECT_EQ(bus.drive().send(make_frame(0x181, 8, 0)), SendStatus::kOk);
  // The first kCap arrived, in order; then receive() returns at once, whatever the deadline.
  Frame got;
  std::int64_t rx = 0;
  for (std::uint32_t i = 0; i < kCap; ++i) {
    ASSERT_EQ(bus.drive().receive(got, std::numeric_limits<std::int64_t>::max(), rx),
              RecvStatus::kMessage);
    EXPECT_EQ(seq_of(got), i);
  }
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(bus.drive().receive(got, std::numeric_limits<std::int64_t>::max(), rx),
            RecvStatus::kTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  // Room again.
  EXPECT_EQ(bus.controller().send(make_frame(0x201, 4, 7)), SendStatus::kOk);
}

TEST(CorruptingTransport, EachFormOccursAtItsShareOfTheFraction) {
  InProcessFrameBus bus;
  const double fraction = 0.3;
  CorruptingTransport wire(bus.drive(), fraction, 1234);
  const std::uint32_t n = 30000;
  std::vector<bool> arrived(n, false);
  std::uint32_t intact = 0, truncated = 0, foreign = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const Frame sent = make_frame(0x181, 8, i);
    ASSERT_EQ(wire.send(sent), SendStatus::kOk) << i;  // the sender sees every frame go
    Frame got;
    std::int64_t rx = 0;
    if (bus.controller().receive(got, 0, rx) != RecvStatus::kMessage) continue;
    ASSERT_EQ(bus.controller().receive(got, 0, rx) == RecvStatus::kMessage, false)
        << "one frame sent, two received";
    ASSERT_EQ(seq_of(got), i);
    arrived[i] = true;
    if (got.id == kForeignId) {
      ++foreign;
      EXPECT_EQ(got.len, 8) << i;
      EXPECT_TRUE(same_bytes(got, sent, 8)) << i;
    } else if (got.len != sent.len) {
      ++truncated;
      EXPECT_EQ(got.id, sent.id) << i;
      EXPECT_EQ(got.len, sent.len - 1) << i;  // one byte short
      EXPECT_TRUE(same_bytes(got, sent, 7)) << i;
    } else {
      ++intact;
      EXPECT_EQ(got.id, sent.id) << i;
      EXPECT_TRUE(same_bytes(got, sent, 8)) << i;
    }
  }
  std::uint32_t destroyed = 0;
  for (const bool a : arrived) destroyed += a ? 0 : 1;
  EXPECT_EQ(intact + truncated + foreign + destroyed, n);
  EXPECT_EQ(truncated + foreign + destroyed, wire.corrupted());
  EXPECT_EQ(bus.drive().stats().sent, n - destroyed);  // a destroyed frame never reached the bus
  // Binomial(n, f) corrupted, each form Binomial(corrupted, 1/3): within 5 standard deviations.
  const double c = static_cast<double>(wire.corrupted());
  EXPECT_NEAR(c, n * fraction, 5.0 * std::sqrt(n * fraction * (1.0 - fraction)));
  for (const std::uint32_t form : {truncated, foreign, destroyed}) {
    EXPECT_NEAR(form, c / 3.0, 5.0 * std::sqrt(c * (1.0 / 3.0) * (2.0 / 3.0)));
  }
  // A one-byte frame (a heartbeat) truncated has no data left.
  CorruptingTransport all(bus.drive(), 1.0, 99);
  int empty = 0;
  for (std::uint32_t i = 0; i < 300; ++i) {
    (void)all.send(make_frame(0x701, 1, i));
    Frame got;
    std::int64_t rx = 0;
    while (bus.controller().receive(got, 0, rx) == RecvStatus::kMessage) {
      if (got.id == 0x701) {
        EXPECT_EQ(got.len, 0);
        ++empty;
      } else {
        EXPECT_EQ(got.id, kForeignId);
      }
    }
  }
  EXPECT_GT(empty, 50);
}

TEST(CorruptingTransport, InactiveCorruptsNothing) {
  InProcessFrameBus bus;
  CorruptingTransport wire(bus.drive(), 1.0, 5);
  wire.set_active(false);
  for (std::uint32_t i = 0; i < 200; ++i) {
    const Frame sent = make_frame(0x181, 8, i);
    ASSERT_EQ(wire.send(sent), SendStatus::kOk);
    Frame got;
    std::int64_t rx = 0;
    ASSERT_EQ(bus.controller().receive(got, 0, rx), RecvStatus::kMessage) << i;
    EXPECT_EQ(got.id, sent.id);
    EXPECT_EQ(got.len, sent.len);
    EXPECT_TRUE(same_bytes(got, sent, 8));
  }
  EXPECT_EQ(wire.corrupted(), 0u);
  wire.set_active(true);
  for (std::uint32_t i = 0; i < 200; ++i) (void)wire.send(make_frame(0x181, 8, i));
  EXPECT_EQ(wire.corrupted(), 200u);
}

// ---- the controller's node against corrupted drive frames ----

// Logs what goes on the wire.
class WireLog final : public Transport {
 public:
  explicit WireLog(Transport& inner) : inner_(inner) {}
  SendStatus send(const Frame& f) noexcept override {
    sent.push_back(f);
    return inner_.send(f);
  }
  RecvStatus receive(Frame& f, std::int64_t deadline_ns, std::int64_t& rx) noexcept override {
    return inner_.receive(f, deadline_ns, rx);
  }
  BusStats& stats() noexcept override { return inner_.stats(); }
  std::vector<Frame> sent;

 private:
  Transport& inner_;
};

// table1.yaml's bench with the drive motor alone (generator_mode none), as CanopenBus wires it:
// the drive's frames pass the corrupting transport (fraction 1, held off during the start-up).
struct Bench {
  Bench()
      : s(config::load_scenario(std::string(WTSIM_SOURCE_DIR) + "/config/scenarios/table1.yaml",
                                {"duration_s=20", "can.generator_mode=none"})),
        turbine(s.turbine),
        wind(model::Wind::build(s.wind, s.duration_s)),
        core(s.controller, &turbine, &wind),
        op(sim::initial_operating_point(s)),
        emu(sim::emulator_config(s, op)),
        period_ns(std::llround(s.controller.design.period_s * 1e9)),
        log(frames.drive()),
        wire(log, 1.0, 77),
        master(bench::master_config(s.can)),
        node(core, master, frames.controller(), s.can.generator_mode),
        drive(
            bench::emulated_device_config(s.can.drive, s.can.master_node, s.can.drive_consumer_ms)),
        emulator(emu, drive, nullptr, wire, std::numeric_limits<std::int64_t>::max()) {
    core.reset(0.0, op.speed_radps);
  }

  void start_up() {
    wire.set_active(false);
    std::int64_t now = 0;
    auto clock = [&now] { return now; };
    emulator.power_on(now);
    Frame f;
    std::int64_t rx = 0;
    while (frames.controller().receive(f, 0, rx) == RecvStatus::kMessage) {
    }
    node.start(now);
    while (!master.failed() && master.phase() < canopen::MasterPhase::kEnabling &&
           now < 60'000'000'000) {
      for (int i = 0; i < 4; ++i) {
        emulator.pump(now, clock);
        node.pump(now, clock);
      }
      now += 1'000'000;
    }
    while (!master.failed() && !master.ready() && now < 60'000'000'000) {
      now += period_ns;
      control::ControlRecord rec;
      node.begin_cycle(now);
      emulator.pump(now, clock);
      node.receive(now, clock);
      node.finish_cycle(0.0, rec, now);
      emulator.pump(now, clock);
    }
    ASSERT_TRUE(master.ready());
    epoch = now + period_ns;
    emulator.set_epoch(epoch);
  }
  std::int64_t at(int k) const { return epoch + static_cast<std::int64_t>(k) * period_ns; }
  double t(int k) const { return k * s.controller.design.period_s; }
  void cycle(int k, control::ControlRecord& rec) {
    const std::int64_t now = at(k);
    auto clock = [now] { return now; };
    node.begin_cycle(now);
    emulator.pump(now, clock);
    node.receive(now, clock);
    ASSERT_TRUE(node.finish_cycle(t(k), rec, now));
    emulator.pump(now, clock);
  }

  config::Scenario s;
  model::Turbine turbine;
  model::Wind wind;
  control::ControllerCore core;
  sim::OperatingPoint op;
  emulator::EmulatorCore emu;
  std::int64_t period_ns;
  std::int64_t epoch = 0;
  InProcessFrameBus frames;
  WireLog log;
  CorruptingTransport wire;
  canopen::Master master;
  bench::ControllerNode node;
  canopen::DriveDevice drive;
  bench::EmulatorNode emulator;
};

TEST(ControllerNode, ForeignAndWrongLengthFramesAreCountedNeverUsedAsFeedback) {
  Bench b;
  b.start_up();
  const std::uint32_t tpdo_id = 0x180u + b.s.can.drive.plan.node_id;
  int k = 0;
  control::ControlRecord rec;
  for (; k < 10; ++k) b.cycle(k, rec);
  ASSERT_TRUE(b.node.feedback_fresh());
  const double good_speed = rec.speed_radps;
  const std::int32_t good_raw = b.master.feedback(bench::kDriveIndex).velocity_raw;
  const bench::ControllerNodeStats before = b.node.stats();
  const std::uint32_t length_errors = b.master.status(bench::kDriveIndex).tpdo_length_errors;

  // One cycle whose TPDO comes only as forgeries: under a foreign identifier, and a byte short;
  // both with a speed far from the shaft's.
  {
    const std::int64_t now = b.at(k);
    auto clock = [now] { return now; };
    b.node.begin_cycle(now);
    b.emulator.pump(now, clock);
    Frame f;
    std::int64_t rx = 0;
    std::vector<Frame> pass;
    int tpdos = 0;
    while (b.frames.controller().receive(f, 0, rx) == RecvStatus::kMessage) {
      if (f.id != tpdo_id) {
        pass.push_back(f);
        continue;
      }
      ++tpdos;
      const std::int32_t fake = 123456789;  // 0x606C, bytes 2..5 of TPDO1
      std::memcpy(&f.data[2], &fake, 4);
      Frame foreign = f;
      foreign.id = kForeignId;
      Frame short_one = f;
      short_one.len = static_cast<std::uint8_t>(f.len - 1);
      pass.push_back(foreign);
      pass.push_back(short_one);
    }
    ASSERT_EQ(tpdos, 1);
    for (const Frame& p : pass) ASSERT_EQ(b.frames.drive().send(p), SendStatus::kOk);
    b.node.receive(now, clock);
    ASSERT_TRUE(b.node.finish_cycle(b.t(k), rec, now));
    b.emulator.pump(now, clock);
    ++k;
  }
  EXPECT_EQ(b.node.stats().frames_rejected, before.frames_rejected + 1);  // the foreign one
  EXPECT_EQ(b.master.status(bench::kDriveIndex).tpdo_length_errors, length_errors + 1);
  EXPECT_FALSE(b.node.feedback_fresh());
  EXPECT_EQ(b.node.stats().feedback_missing, before.feedback_missing + 1);
  EXPECT_TRUE(rec.flags & control::kRecordFeedbackHeld);
  EXPECT_EQ(rec.speed_radps, good_speed);  // the last good one, held
  EXPECT_EQ(b.master.feedback(bench::kDriveIndex).velocity_raw, good_raw);
  // The next cycle's TPDO is the shaft's again.
  b.cycle(k++, rec);
  EXPECT_TRUE(b.node.feedback_fresh());
  EXPECT_FALSE(rec.flags & control::kRecordFeedbackHeld);
  EXPECT_NEAR(rec.speed_radps, b.emu.speed(), 1e-3);

  // Every frame of the drive corrupted from now on: what arrives is counted, never used.
  const double held = rec.speed_radps;
  const bench::ControllerNodeStats s0 = b.node.stats();
  const std::uint32_t le0 = b.master.status(bench::kDriveIndex).tpdo_length_errors;
  b.log.sent.clear();
  b.wire.set_active(true);
  const int cycles = 20;
  for (int i = 0; i < cycles; ++i) {
    b.cycle(k++, rec);
    EXPECT_FALSE(b.node.feedback_fresh()) << i;
    EXPECT_EQ(rec.speed_radps, held) << i;
  }
  std::uint64_t foreign = 0, short_tpdos = 0;
  for (const Frame& f : b.log.sent) {
    if (f.id == kForeignId) ++foreign;
    if (f.id == tpdo_id && f.len != 8) ++short_tpdos;
  }
  EXPECT_GT(foreign, 0u);
  EXPECT_GT(short_tpdos, 0u);
  EXPECT_EQ(b.node.stats().frames_rejected - s0.frames_rejected, foreign);
  EXPECT_EQ(b.master.status(bench::kDriveIndex).tpdo_length_errors - le0, short_tpdos);
  EXPECT_EQ(b.node.stats().feedback_missing - s0.feedback_missing,
            static_cast<std::uint64_t>(cycles));
  // Nothing of the drive's went out intact.
  for (const Frame& f : b.log.sent) {
    EXPECT_FALSE(f.id == tpdo_id && f.len == 8);
    EXPECT_FALSE(f.id == 0x700u + b.s.can.drive.plan.node_id && f.len == 1);
  }
  EXPECT_GE(b.wire.corrupted(), b.log.sent.size());
}

TEST(SocketCan, ErrorWithoutInterfaceOrKernelSupportIsClear) {
  // On this kernel either CAN is missing altogether (EAFNOSUPPORT) or the interface does not
  // exist; both must say what to do.
  try {
    SocketCanTransport t("wtsimnope0", {0x80});
    FAIL() << "opened a CAN interface that does not exist";
  } catch (const CanSetupError& e) {
    const std::string msg = e.what();
    EXPECT_THAT(msg, HasSubstr("'wtsimnope0'"));
    EXPECT_THAT(msg, AnyOf(HasSubstr("no SocketCAN support"), HasSubstr("No such interface")));
    EXPECT_THAT(msg, HasSubstr("vcan-setup"));
  }
  EXPECT_THROW(SocketCanTransport("this-name-is-far-too-long", {}), CanSetupError);
}

}  // namespace
}  // namespace wtsim::can
