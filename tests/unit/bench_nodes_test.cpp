// bench::EmulatorNode and bench::ControllerNode over the in-process frame bus in virtual time, as
// the offline bench wires them (sim/offline_bench.cpp, CanopenBus), from the shipped scenario
// (config/scenarios/table1.yaml) and drive files: the delay from a cycle's SYNC to its torque on
// the shaft, the drives' RPDO watchdog and heartbeat consumer (CiA 301 EMCY 0x8250 and 0x8130),
// the master's heartbeat consumer, and the generator modes.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "wtsim/bench/bus_config.hpp"
#include "wtsim/bench/controller_node.hpp"
#include "wtsim/bench/emulator_node.hpp"
#include "wtsim/can/in_process_bus.hpp"
#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/emulator/emulator_core.hpp"
#include "wtsim/model/turbine.hpp"
#include "wtsim/model/wind.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim {
namespace {

using test::kMs;
constexpr std::uint16_t kEmcyRpdoTimeout = 0x8250;   // CiA 301: RPDO timeout
constexpr std::uint16_t kEmcyHeartbeat = 0x8130;     // CiA 301: life guard / heartbeat error
constexpr std::uint8_t kErrRegGeneric = 0x01;        // CiA 301 0x1001 bit 0
constexpr std::uint8_t kErrRegCommunication = 0x10;  // CiA 301 0x1001 bit 4

struct Logged {
  can::Frame f;
  std::int64_t t;
};

// A transport that logs every frame through it (both ways) at the rig's time.
class Tap final : public can::Transport {
 public:
  Tap(can::Transport& inner, const std::int64_t& now) : inner_(inner), now_(now) {}
  can::SendStatus send(const can::Frame& f) noexcept override {
    sent.push_back({f, now_});
    return inner_.send(f);
  }
  can::RecvStatus receive(can::Frame& f, std::int64_t deadline_ns,
                          std::int64_t& rx_time_ns) noexcept override {
    const can::RecvStatus st = inner_.receive(f, deadline_ns, rx_time_ns);
    if (st == can::RecvStatus::kMessage) received.push_back({f, now_});
    return st;
  }
  can::BusStats& stats() noexcept override { return inner_.stats(); }

  std::vector<Logged> sent, received;

 private:
  can::Transport& inner_;
  const std::int64_t& now_;
};

double generator_law(const void* turbine, double speed_radps, double t) {
  return static_cast<const model::Turbine*>(turbine)->generator_torque_bench(speed_radps, t);
}

std::string source(const std::string& rel) {
  return std::string(WTSIM_SOURCE_DIR) + "/" + rel;
}

std::vector<std::string> with_short_run(std::vector<std::string> sets) {
  sets.emplace_back("duration_s=20");
  const bool chosen = std::any_of(sets.begin(), sets.end(), [](const std::string& x) {
    return x.rfind("bench.start=", 0) == 0;
  });
  // Unless chosen: at speed, for the exactness of the delay (the shaft waits for t = 0).
  if (!chosen) sets.emplace_back("bench.start=at_speed");
  return sets;
}

// The bench of table1.yaml, wired as CanopenBus wires it, with a tap on each side of the bus.
struct Rig {
  explicit Rig(const std::vector<std::string>& sets = {})
      : s(config::load_scenario(source("config/scenarios/table1.yaml"), with_short_run(sets))),
        turbine(s.turbine),
        wind(model::Wind::build(s.wind, s.duration_s)),
        core(s.controller, &turbine, &wind),
        op(sim::initial_operating_point(s)),
        emu(sim::emulator_config(s, op)),
        period_ns(std::llround(s.controller.design.period_s * 1e9)),
        ctl(frames.controller(), now),
        drv(frames.drive(), now),
        master(bench::master_config(sim::bus_config(s, op, sim::starts_at_rest(s)))),
        node(core, master, ctl, s.can.generator_mode),
        drive(bench::emulated_device_config(s.can.drive, s.can.master_node, s.can.drive_consumer_ms,
                                            s.emulator.torque_limit_nm)) {
    core.reset(0.0, op.speed_radps);
    const bench::GeneratorMode mode = s.can.generator_mode;
    if (mode != bench::GeneratorMode::kNone) {
      generator.emplace(bench::emulated_device_config(*s.can.generator, s.can.master_node,
                                                      s.can.drive_consumer_ms,
                                                      s.emulator.torque_limit_nm));
    }
    bench::GeneratorLaw law;
    if (mode == bench::GeneratorMode::kMeasured) law = {&generator_law, &turbine};
    emulator.emplace(emu, drive, generator ? &*generator : nullptr, drv,
                     std::numeric_limits<std::int64_t>::max(), law);
    if (sim::starts_at_rest(s)) emulator->run_from_power_on();  // as wtsim-emulator's shaft
  }

  // CanopenBus::start_up: power on, the master's start-up in 1 ms steps, then cycles until ready.
  // set_epoch false: the emulator's epoch is left to it (epoch_at_first_cycle).
  void start_up(bool set_epoch = true) {
    now = 0;
    emulator->power_on(now);
    can::Frame f;
    std::int64_t rx = 0;
    while (ctl.receive(f, 0, rx) == can::RecvStatus::kMessage) {
    }
    node.start(now);
    const std::int64_t limit = 60'000 * kMs;
    while (!master.failed() && master.phase() < canopen::MasterPhase::kEnabling && now < limit) {
      auto clock = [this] { return now; };
      for (int i = 0; i < 4; ++i) {
        emulator->pump(now, clock);
        node.pump(now, clock);
      }
      now += kMs;
    }
    while (!master.failed() && !master.ready() && now < limit) {
      now += period_ns;
      control::ControlRecord rec;
      frames_of(now, 0.0, rec, true);
    }
    ASSERT_TRUE(master.ready()) << (master.failed() ? canopen::describe(master.error())
                                                    : std::string("no progress"));
    epoch = now + period_ns;
    if (set_epoch) emulator->set_epoch(epoch);
  }

  std::int64_t at(int k) const { return epoch + static_cast<std::int64_t>(k) * period_ns; }
  double t_of(std::int64_t ns) const { return static_cast<double>(ns - epoch) * 1e-9; }
  double period() const { return s.controller.design.period_s; }
  // (k0 + lambda0) T, the design's.
  double delay() const {
    const model::CompensationDesign& d = s.controller.design;
    return (d.delay_cycles + d.delay_fraction) * d.period_s;
  }

  // Cycle k of the run; with_emulator false: the emulator side is not called (silent).
  bool cycle(int k, control::ControlRecord& rec, bool with_emulator = true) {
    return frames_of(at(k), static_cast<double>(k) * period(), rec, with_emulator);
  }
  bool frames_of(std::int64_t t_ns, double t, control::ControlRecord& rec, bool with_emulator) {
    now = t_ns;
    auto clock = [this] { return now; };
    node.begin_cycle(now);
    if (with_emulator) emulator->pump(now, clock);
    node.receive(now, clock);
    const bool stepped = node.finish_cycle(t, rec, now);
    if (with_emulator) emulator->pump(now, clock);
    return stepped;
  }
  // Only the emulator side at t_ns (its timers and whatever is queued for it).
  void emulator_only(std::int64_t t_ns) {
    now = t_ns;
    emulator->pump(now, [this] { return now; });
  }
  // The controller's master without its cycle (no SYNC, no RPDO): its heartbeat and supervision.
  void controller_pump_only(std::int64_t t_ns) {
    now = t_ns;
    node.pump(now, [this] { return now; });
  }

  config::Scenario s;
  model::Turbine turbine;
  model::Wind wind;
  control::ControllerCore core;
  sim::OperatingPoint op;
  emulator::EmulatorCore emu;
  std::int64_t period_ns;
  std::int64_t now = 0;
  std::int64_t epoch = 0;
  can::InProcessFrameBus frames;
  Tap ctl;  // the controller's side: what the master sends and receives
  Tap drv;  // the drives' side
  canopen::Master master;
  bench::ControllerNode node;
  canopen::DriveDevice drive;
  std::optional<canopen::DriveDevice> generator;
  std::optional<bench::EmulatorNode> emulator;
};

std::uint16_t emcy_code(const can::Frame& f) {
  return static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
}

// The EMCYs of node id among frames.
std::vector<Logged> emcys_of(const std::vector<Logged>& frames, std::uint8_t id) {
  std::vector<Logged> out;
  for (const Logged& l : frames) {
    if (l.f.id == 0x080u + id && l.f.len == 8) out.push_back(l);
  }
  return out;
}

// The time of the last heartbeat (0x700 + id) among frames; -1 when none.
std::int64_t last_heartbeat(const std::vector<Logged>& frames, std::uint8_t id) {
  std::int64_t t = -1;
  for (const Logged& l : frames) {
    if (l.f.id == 0x700u + id && l.f.len == 1) t = l.t;
  }
  return t;
}

// wtsim-emulator's t = 0, found on the bus, is the offline bench's: the master's first cyclic
// SYNC, one period after it is ready (CanopenBus::start_up's epoch).
TEST(BenchNodes, EpochFoundOnTheBusIsTheMastersFirstCycle) {
  Rig r;
  r.emulator->epoch_at_first_cycle();
  r.start_up(false);
  EXPECT_FALSE(r.emulator->epoch_found()) << "the start-up's SYNCs are before t = 0";
  control::ControlRecord rec;
  r.cycle(0, rec);
  ASSERT_TRUE(r.emulator->epoch_found());
  EXPECT_EQ(r.emulator->epoch_ns(), r.epoch);
  r.cycle(1, rec);
  EXPECT_EQ(r.emulator->epoch_ns(), r.epoch) << "found once";
}

// From rest, the master's t = 0 is its answer to 0x6061 = 10 after the spin-up (its first cycle
// the SYNC after it); the drive is in CST a SYNC before that. Found on the bus, the emulator's
// epoch is still the master's first cycle, so that its fault schedule is the offline bench's.
TEST(BenchNodes, EpochFoundOnTheBusFromRestIsTheMastersFirstCycle) {
  Rig r({"bench.start=at_rest"});
  r.emulator->epoch_at_first_cycle();
  r.start_up(false);
  ASSERT_EQ(r.master.speed_report().mode, canopen::kModeCsv) << "the spin-up ran";
  EXPECT_GE(r.drive.counters().cst_confirmations, 1u) << "the master confirmed CST on 0x6061";
  control::ControlRecord rec;
  r.cycle(0, rec);
  ASSERT_TRUE(r.emulator->epoch_found());
  EXPECT_EQ(r.emulator->epoch_ns(), r.epoch);
  for (int k = 1; k < 40; ++k) r.cycle(k, rec);
  EXPECT_EQ(r.emulator->epoch_ns(), r.epoch) << "moved once";
}

// ---- (a) the delay ----

TEST(BenchNodes, TorqueOfCycleKActsOnTheShaftTheDelayAfterSyncK) {
  Rig r;
  r.start_up();
  const double T = r.period(), d = r.delay(), J = r.s.controller.design.shaft_inertia_kgm2;
  ASSERT_EQ(r.s.emulator.viscous_friction_nms, 0.0);
  const int cycles = 40;
  std::vector<double> net(cycles);  // the net torque of cycle k's RPDOs, as the drives take it
  std::vector<double> x, w;         // shaft speed samples, 1 ms apart, off the ms grid
  const canopen::DriveUnits& du = r.master.plan(bench::kDriveIndex).units;
  const canopen::DriveUnits& gu = r.master.plan(bench::kGeneratorIndex).units;
  for (int k = 0; k < cycles; ++k) {
    control::ControlRecord rec;
    ASSERT_TRUE(r.cycle(k, rec));
    const std::int16_t pd = du.torque_permille(rec.drive_torque_nm).value;
    const std::int16_t pg = gu.torque_permille(rec.generator_torque_nm).value;
    EXPECT_EQ(r.master.status(bench::kDriveIndex).target_permille, pd) << k;
    EXPECT_EQ(r.master.status(bench::kGeneratorIndex).target_permille, pg) << k;
    net[k] = du.torque_nm(pd) - gu.torque_nm(pg);
    for (int i = 0; i < 40; ++i) {
      const double ts = k * T + (i + 0.5) * 1e-3;
      r.emu.advance_to(ts);
      x.push_back(ts);
      w.push_back(r.emu.speed());
    }
  }
  // The shaft's speed is piecewise linear: find each change of slope and where the two lines
  // meet.
  struct Change {
    double t, slope_after;
  };
  std::vector<Change> found;
  const std::size_t n = x.size();
  std::vector<double> s(n - 1);
  for (std::size_t i = 0; i + 1 < n; ++i) s[i] = (w[i + 1] - w[i]) / (x[i + 1] - x[i]);
  EXPECT_NEAR(s[0], 0.0, 1e-9);  // no torque before the first command acts
  for (std::size_t i = 1; i + 2 < n; ++i) {
    if (std::abs(s[i] - s[i - 1]) < 1e-4) continue;
    // w[i+1] - w[i] = s_before (c - x[i]) + s_after (x[i+1] - c)
    const double before = s[i - 1], after = s[i + 1], h = x[i + 1] - x[i];
    const double c = x[i] + (w[i + 1] - w[i] - after * h) / (before - after);
    found.push_back({c, after});
    ++i;  // the next interval is the new line's
  }
  // Expected: cycle k's net torque from SYNC k + (k0 + lambda0) T on, where it differs.
  std::vector<Change> expected;
  double held = 0.0;
  for (int k = 0; k < cycles; ++k) {
    const double c = k * T + d;
    if (c > x.back() - 3e-3) break;
    if (net[k] != held) expected.push_back({c, net[k] / J});
    held = net[k];
  }
  ASSERT_GT(expected.size(), 20u);
  ASSERT_EQ(found.size(), expected.size());
  for (std::size_t i = 0; i < found.size(); ++i) {
    EXPECT_NEAR(found[i].t, expected[i].t, 1e-7) << i;
    EXPECT_NEAR(found[i].slope_after, expected[i].slope_after, 1e-6) << i;
  }
  EXPECT_EQ(r.emu.stats().commands_late, 0u);
}

// ---- (b) the drives' RPDO watchdog ----

TEST(BenchNodes, RpdoWatchdogFaultsTheDrivesWithEmcy8250AndRampsTheTorqueToZero) {
  Rig r;
  r.start_up();
  const int cycles = 25;
  for (int k = 0; k < cycles; ++k) {
    control::ControlRecord rec;
    ASSERT_TRUE(r.cycle(k, rec));
  }
  const std::int64_t last_rpdo = r.now;  // the last cycle's RPDOs
  const std::int64_t watchdog = r.s.emulator.watchdog_cycles * r.period_ns;
  ASSERT_GT(watchdog, 0);
  ASSERT_EQ(r.drive.drive_state(), canopen::DriveState::kOperationEnabled);
  ASSERT_GT(std::abs(r.drive.torque_command_nm()), 1.0);
  const std::size_t received_before = r.ctl.received.size();
  // The slope of the fault reaction's ramp: 0x6087 in per thousand of 0x6076 (mN m) per second.
  const canopen::ObjectDictionary& od = r.drive.dictionary();
  const double slope_nmps =
      od.value<std::uint32_t>(0x6087, 0) * 1e-3 * (od.value<std::uint32_t>(0x6076, 0) * 1e-3);
  ASSERT_GT(slope_nmps, 0.0);

  // The controller stops cycling (no SYNC, no RPDO); its heartbeat goes on.
  std::int64_t trip = -1;
  double t0_torque = 0.0;
  for (std::int64_t now = last_rpdo + kMs; now <= last_rpdo + watchdog + 2000 * kMs; now += kMs) {
    r.emulator_only(now);
    r.controller_pump_only(now);
    const bool faulted = r.drive.error_code() != 0;
    if (now - last_rpdo < watchdog) {
      ASSERT_FALSE(faulted) << (now - last_rpdo) / kMs << " ms after the last RPDO";
      continue;
    }
    if (faulted && trip < 0) {
      trip = now;
      t0_torque = r.drive.torque_command_nm();
      EXPECT_EQ(r.emu.drive_torque(), t0_torque);  // the ramp acts on the shaft at once
    }
    if (trip >= 0) {
      // |T(t)| = |T0| - slope (t - t_trip), then 0.
      const double left = std::abs(t0_torque) - slope_nmps * (now - trip) * 1e-9;
      EXPECT_NEAR(r.emu.drive_torque(), left > 0.0 ? std::copysign(left, t0_torque) : 0.0, 1e-9)
          << (now - trip) / kMs << " ms into the ramp";
    }
  }
  ASSERT_GE(trip, 0) << "the drive never faulted";
  EXPECT_GE(trip - last_rpdo, watchdog);
  EXPECT_LE(trip - last_rpdo, watchdog + kMs);
  // The ramp is over: Fault, power stage off, no torque.
  EXPECT_EQ(r.drive.drive_state(), canopen::DriveState::kFault);
  EXPECT_EQ(r.drive.torque_mode(), canopen::TorqueMode::kOff);
  EXPECT_EQ(r.emu.drive_torque(), 0.0);
  EXPECT_EQ(r.drive.error_code(), kEmcyRpdoTimeout);
  EXPECT_EQ(r.drive.dictionary().value<std::uint16_t>(0x603F, 0), kEmcyRpdoTimeout);
  // The commanded generator had no RPDO either.
  ASSERT_TRUE(r.generator);
  EXPECT_EQ(r.generator->dictionary().value<std::uint16_t>(0x603F, 0), kEmcyRpdoTimeout);
  EXPECT_EQ(r.emu.generator_torque(), 0.0);
  EXPECT_EQ(r.emulator->stats().watchdog_trips, 2u);
  // The EMCYs on the bus, as the master received them.
  const std::vector<Logged> after(r.ctl.received.begin() + received_before, r.ctl.received.end());
  for (const std::uint8_t id : {r.s.can.drive.plan.node_id, r.s.can.generator->plan.node_id}) {
    const std::vector<Logged> e = emcys_of(after, id);
    ASSERT_FALSE(e.empty()) << "node " << int{id};
    EXPECT_EQ(emcy_code(e.front().f), kEmcyRpdoTimeout) << "node " << int{id};
    EXPECT_EQ(e.front().f.data[2] & (kErrRegGeneric | kErrRegCommunication),
              kErrRegGeneric | kErrRegCommunication);
    EXPECT_EQ(e.front().t, trip);
  }
  EXPECT_EQ(r.master.status(bench::kDriveIndex).last_emcy.error_code, kEmcyRpdoTimeout);
}

TEST(BenchNodes, RpdoWatchdogIsNotFedByRefusedRpdos) {
  // An RPDO of the wrong length is not processed (the drive refuses it, EMCY 0x8210): it is no
  // RPDO for the deadline monitoring, which trips as if nothing came.
  Rig r;
  r.start_up();
  for (int k = 0; k < 25; ++k) {
    control::ControlRecord rec;
    ASSERT_TRUE(r.cycle(k, rec));
  }
  const std::int64_t last_rpdo = r.now;
  const std::int64_t watchdog = r.s.emulator.watchdog_cycles * r.period_ns;
  ASSERT_GT(watchdog, 0);
  const std::uint32_t rpdo_id = 0x200u + r.s.can.drive.plan.node_id;
  std::int64_t trip = -1;
  for (std::int64_t now = last_rpdo + kMs; now <= last_rpdo + watchdog + 200 * kMs; now += kMs) {
    if ((now - last_rpdo) % r.period_ns == 0) {  // every period, a 3-byte "RPDO1"
      can::Frame f;
      f.id = rpdo_id;
      f.len = 3;
      ASSERT_EQ(r.frames.controller().send(f), can::SendStatus::kOk);
    }
    r.emulator_only(now);
    r.controller_pump_only(now);
    if (trip < 0 && r.drive.error_code() != 0) trip = now;
  }
  EXPECT_GT(r.drive.counters().rpdo_length_errors, 0u);  // refused, as the device must
  ASSERT_GE(trip, 0) << "refused RPDOs kept the watchdog from tripping";
  EXPECT_LE(trip - last_rpdo, watchdog + kMs);
  EXPECT_EQ(r.drive.error_code(), kEmcyRpdoTimeout);
}

// ---- (c) the master's heartbeat, lost by the drives ----

TEST(BenchNodes, MastersHeartbeatLostFaultsTheDrivesWith8130AfterTheConsumerTime) {
  Rig r({"emulator.watchdog_cycles=0"});  // the RPDO watchdog off: the heartbeat alone
  r.start_up();
  for (int k = 0; k < 25; ++k) {
    control::ControlRecord rec;
    ASSERT_TRUE(r.cycle(k, rec));
  }
  const std::int64_t hb = last_heartbeat(r.drv.received, r.s.can.master_node);
  ASSERT_GE(hb, 0);
  const std::int64_t consumer = std::int64_t{r.s.can.drive_consumer_ms} * kMs;
  ASSERT_GT(consumer, 0);
  // The controller goes silent altogether.
  std::int64_t fault = -1;
  for (std::int64_t now = r.now + kMs; now <= hb + consumer + 500 * kMs; now += kMs) {
    r.emulator_only(now);
    const bool faulted = r.drive.error_code() != 0;
    if (now - hb <= consumer) {
      ASSERT_FALSE(faulted) << (now - hb) / kMs << " ms after the last heartbeat";
    } else if (faulted && fault < 0) {
      fault = now;
    }
  }
  ASSERT_GE(fault, 0) << "the drive never faulted";
  EXPECT_LE(fault - hb, consumer + kMs);
  EXPECT_EQ(r.drive.error_code(), kEmcyHeartbeat);
  EXPECT_EQ(r.drive.dictionary().value<std::uint16_t>(0x603F, 0), kEmcyHeartbeat);
  EXPECT_EQ(r.drive.counters().heartbeat_losses, 1u);
  ASSERT_TRUE(r.generator);
  EXPECT_EQ(r.generator->error_code(), kEmcyHeartbeat);
  EXPECT_EQ(r.emulator->stats().watchdog_trips, 0u);
  // Their EMCYs are on the bus (queued for the controller, which is not listening).
  can::Frame f;
  std::int64_t rx = 0;
  std::vector<Logged> queued;
  while (r.frames.controller().receive(f, 0, rx) == can::RecvStatus::kMessage) {
    queued.push_back({f, 0});
  }
  for (const std::uint8_t id : {r.s.can.drive.plan.node_id, r.s.can.generator->plan.node_id}) {
    const std::vector<Logged> e = emcys_of(queued, id);
    ASSERT_EQ(e.size(), 1u) << "node " << int{id};
    EXPECT_EQ(emcy_code(e.front().f), kEmcyHeartbeat);
    EXPECT_EQ(e.front().f.data[2] & (kErrRegGeneric | kErrRegCommunication),
              kErrRegGeneric | kErrRegCommunication);
  }
  // The fault reaction ramped the torque to zero.
  r.emulator_only(r.now + 1000 * kMs);
  EXPECT_EQ(r.drive.drive_state(), canopen::DriveState::kFault);
  EXPECT_EQ(r.emu.applied_torque(), 0.0);
}

// ---- (d) a drive's heartbeat, lost by the master ----

TEST(BenchNodes, DrivesHeartbeatLostLatchesTheControllersProtection) {
  Rig r;
  r.start_up();
  const int cycles = 25;
  for (int k = 0; k < cycles; ++k) {
    control::ControlRecord rec;
    ASSERT_TRUE(r.cycle(k, rec));
  }
  ASSERT_FALSE(r.core.faulted());
  // The first heartbeat the master will miss: the earliest of the drives' last ones.
  std::int64_t hb = std::numeric_limits<std::int64_t>::max();
  std::int64_t consumer = 0;
  for (std::size_t i = 0; i < r.master.node_count(); ++i) {
    const std::int64_t last = last_heartbeat(r.ctl.received, r.master.plan(i).node_id);
    ASSERT_GE(last, 0);
    if (last < hb) {
      hb = last;
      consumer = std::int64_t{r.master.plan(i).heartbeat_consumer_ms} * kMs;
    }
  }
  ASSERT_GT(consumer, 0);
  // The emulator goes silent; the controller cycles on.
  int tripped = -1;
  for (int k = cycles; k < cycles + 25 && tripped < 0; ++k) {
    control::ControlRecord rec;
    ASSERT_TRUE(r.cycle(k, rec, false));
    if (r.at(k) - hb <= consumer) {
      EXPECT_FALSE(r.core.faulted()) << k;
    } else if (r.core.faulted()) {
      tripped = k;
    }
  }
  ASSERT_GE(tripped, 0) << "the protection never latched";
  // Latched in the first cycle past the consumer time (the master supervises once a cycle).
  EXPECT_LE(r.at(tripped) - hb, consumer + r.period_ns);
  EXPECT_EQ(r.core.fault(), control::FaultCause::kHeartbeatLost);
  EXPECT_DOUBLE_EQ(r.core.fault_time(), tripped * r.period());
}

// ---- (e) a measured generator ----

struct MeasuredRun {
  MeasuredRun() : r({"can.generator_mode=measured"}) {
    r.start_up();
    for (int k = 0; k < 50 && !r.master.failed(); ++k) {
      control::ControlRecord rec;
      if (!r.cycle(k, rec)) break;
      recs.push_back(rec);
      shaft_generator_nm.push_back(r.emu.generator_torque());
    }
  }
  Rig r;
  std::vector<control::ControlRecord> recs;
  std::vector<double> shaft_generator_nm;  // after each cycle's SYNC
};

TEST(BenchNodes, MeasuredGeneratorRunsUnderLocalControlAndIsNeverCommanded) {
  MeasuredRun m;
  Rig& r = m.r;
  ASSERT_EQ(m.recs.size(), 50u);
  ASSERT_TRUE(r.generator);
  EXPECT_TRUE(r.generator->local_control());
  EXPECT_EQ(r.generator->drive_state(), canopen::DriveState::kOperationEnabled);
  EXPECT_FALSE(r.master.plan(bench::kGeneratorIndex).commanded);
  EXPECT_TRUE(r.s.controller.generator_measured);
  EXPECT_FALSE(r.core.faulted());
  const canopen::DriveUnits& gu = r.master.plan(bench::kGeneratorIndex).units;
  const double quantum = gu.torque_nm(1);
  for (std::size_t k = 0; k < m.recs.size(); ++k) {
    const control::ControlRecord& rec = m.recs[k];
    // Its own controller: the law at the speed sampled at this SYNC, on the shaft at once.
    const double law = r.turbine.generator_torque_bench(rec.speed_radps, rec.time_s);
    EXPECT_NEAR(m.shaft_generator_nm[k], law, 0.5 * quantum + 1e-3) << k;
    // Delta T takes the generator's reported torque (0x6077: whole per thousand), not the law's.
    EXPECT_EQ(rec.delta_torque_nm, rec.aero_torque_nm - rec.generator_torque_nm) << k;
    EXPECT_EQ(rec.generator_torque_nm,
              gu.torque_nm(gu.torque_permille(rec.generator_torque_nm).value))
        << k << ": " << rec.generator_torque_nm << " N m is not whole per thousand";
  }
  // The controller never commands it: no RPDO1 to it, no 0x6060 written, nothing refused.
  const std::uint8_t gen_id = r.s.can.generator->plan.node_id;
  for (const Logged& l : r.ctl.sent) {
    EXPECT_NE(l.f.id, 0x200u + gen_id) << "an RPDO to the measured generator at " << l.t;
    if (l.f.id == 0x600u + gen_id && (l.f.data[0] & 0xE0) == 0x20) {
      EXPECT_FALSE(l.f.data[1] == 0x60 && l.f.data[2] == 0x60) << "6060:00 written at " << l.t;
    }
  }
  EXPECT_EQ(r.generator->counters().rpdo_refused_local, 0u);
  EXPECT_EQ(r.master.status(bench::kGeneratorIndex).controlword, 0u);
  EXPECT_EQ(r.master.status(bench::kGeneratorIndex).target_permille, 0);
}

TEST(BenchNodes, MeasuredGeneratorReportsItsLawAtTheSampledSpeed) {
  // The torque the controller's Delta T takes (the generator's TPDO1, 0x6077) is the torque its
  // own controller set at this SYNC from the speed sampled there, the one on the shaft for the
  // cycle (as the ideal bus reports it: sim/offline_bench.cpp, IdealBus).
  MeasuredRun m;
  const Rig& r = m.r;
  ASSERT_EQ(m.recs.size(), 50u);
  const double quantum = r.master.plan(bench::kGeneratorIndex).units.torque_nm(1);
  for (std::size_t k = 0; k < m.recs.size(); ++k) {
    const control::ControlRecord& rec = m.recs[k];
    const double law = r.turbine.generator_torque_bench(rec.speed_radps, rec.time_s);
    EXPECT_NEAR(rec.generator_torque_nm, law, 0.5 * quantum + 1e-3)
        << "cycle " << k << ": reported " << rec.generator_torque_nm << " N m, on the shaft "
        << m.shaft_generator_nm[k] << " N m"
        << (k > 0 ? ", the law at the previous cycle's speed " +
                        std::to_string(r.turbine.generator_torque_bench(m.recs[k - 1].speed_radps,
                                                                        m.recs[k - 1].time_s))
                  : std::string());
  }
}

// ---- (f) no generator ----

TEST(BenchNodes, WithoutGeneratorOnlyTheDriveIsOnTheBusAndTakesTheNetCommand) {
  Rig r({"can.generator_mode=none"});
  r.start_up();
  EXPECT_FALSE(r.generator);
  EXPECT_EQ(r.master.node_count(), 1u);
  const double T = r.period(), d = r.delay();
  const canopen::DriveUnits& du = r.master.plan(bench::kDriveIndex).units;
  const int cycles = 40;
  std::vector<double> target_nm(cycles);
  double max_generator = 0.0;
  for (int k = 0; k < cycles; ++k) {
    control::ControlRecord rec;
    ASSERT_TRUE(r.cycle(k, rec));
    const std::int16_t net =
        du.torque_permille(rec.drive_torque_nm - rec.generator_torque_nm).value;
    EXPECT_EQ(r.master.status(bench::kDriveIndex).target_permille, net) << k;
    EXPECT_EQ(rec.command_nm, rec.drive_torque_nm - rec.generator_torque_nm);
    target_nm[k] = du.torque_nm(net);
    max_generator = std::max(max_generator, std::abs(rec.generator_torque_nm));
    // On the shaft half a period on: the torque of the last cycle whose SYNC + d has passed.
    const double ts = k * T + 0.5 * T + 0.5e-3;
    r.emu.advance_to(ts);
    const int j = static_cast<int>(std::floor((ts - d) / T + 1e-9));
    EXPECT_NEAR(r.emu.drive_torque(), j >= 0 ? target_nm[j] : 0.0, 1e-9) << k;
    EXPECT_EQ(r.emu.generator_torque(), 0.0) << k;
  }
  // The generator law's torque was there, folded into the drive's target.
  EXPECT_GT(max_generator, 1.0);
  // Nothing to or from node 2 (or any node but the drive), the NMT commands included.
  const std::uint8_t id = r.s.can.drive.plan.node_id;
  for (const std::vector<Logged>* frames : {&r.ctl.sent, &r.ctl.received}) {
    for (const Logged& l : *frames) {
      if (l.f.id == 0x000) {
        EXPECT_TRUE(l.f.data[1] == 0 || l.f.data[1] == id) << "NMT to node " << int{l.f.data[1]};
      } else if (l.f.id != 0x080) {
        const std::uint32_t node = l.f.id & 0x7Fu;
        EXPECT_TRUE(node == id || node == r.s.can.master_node)
            << std::hex << "COB-ID 0x" << l.f.id << " at " << std::dec << l.t;
      }
    }
  }
}

// ---- the emulated drive's own speed loop on the shaft (CSV: a spin-up's mode) ----

// wtsim's emulated drive (emulated_device_config: 0x6502 = CST, CSV, PV) behind the EmulatorNode,
// driven by hand-written CiA 301/402 frames as a master that is not wtsim's would: CSV selected
// by SDO, 0x60FF by SDO, the 402 walk in RPDO1, SYNC every 40 ms. The shaft (EmulatorCore, J_s
// 0.72, at rest) follows the target in the drive's speed loop, its torque in effect at once
// (not on the command delay line), within the drive's 0x6072.
TEST(EmulatorNodeSpeedLoop, CsvBringsTheShaftFromRestToTheTargetVelocity) {
  config::Scenario s = config::load_scenario(source("config/scenarios/table1.yaml"));
  emulator::EmulatorConfig ec = sim::emulator_config(s, sim::initial_operating_point(s));
  ec.initial_speed_radps = 0.0;
  emulator::EmulatorCore core(ec);
  canopen::DriveDevice drive(bench::emulated_device_config(s.can.drive, s.can.master_node, 0,
                                                           std::nullopt, ec.inertia_kgm2));
  can::InProcessFrameBus bus;
  bench::EmulatorNode node(core, drive, nullptr, bus.drive(), 0);
  std::int64_t now = 0;
  node.power_on(now);
  can::Frame f;
  std::int64_t rx = 0;
  auto send = [&](std::uint32_t id, std::initializer_list<std::uint8_t> b) {
    can::Frame out;
    out.id = id;
    out.len = static_cast<std::uint8_t>(b.size());
    std::size_t i = 0;
    for (const std::uint8_t x : b) out.data[i++] = x;
    ASSERT_EQ(bus.controller().send(out), can::SendStatus::kOk);
    node.pump(now, [&] { return now; });
    while (bus.controller().receive(f, 0, rx) == can::RecvStatus::kMessage) {
    }
  };
  const double count = drive.velocity_unit_radps();                           // 0.001 min^-1
  const auto target = static_cast<std::uint32_t>(std::lround(50.0 / count));  // 50 rad/s
  send(0x601, {0x2F, 0x60, 0x60, 0x00, 9, 0, 0, 0});                          // 6060 = 9 (CSV)
  send(0x601, {0x23, 0xFF, 0x60, 0x00, static_cast<std::uint8_t>(target),
               static_cast<std::uint8_t>(target >> 8), static_cast<std::uint8_t>(target >> 16),
               static_cast<std::uint8_t>(target >> 24)});
  send(0x000, {0x01, 0x01});  // NMT start
  double peak = 0.0;
  for (int k = 0; k < 200; ++k) {  // 8 s
    const std::uint16_t cw = k == 0 ? 0x06 : k == 1 ? 0x07 : 0x0F;
    send(0x201, {static_cast<std::uint8_t>(cw), 0, 0, 0});
    send(0x080, {});
    for (int ms = 10; ms <= 40; ms += 10) {  // the physics between SYNCs, at 10 ms polls
      now += 10'000'000;
      node.poll(now);
      peak = std::max(peak, std::abs(core.drive_torque()));
    }
  }
  ASSERT_EQ(drive.drive_state(), canopen::DriveState::kOperationEnabled);
  EXPECT_TRUE(drive.speed_mode());
  // 0x6072 of the drive file: 4000 ‰ of 100 N·m. 50 rad/s on 0.72 kg·m² within 8 s needs
  // 4.5 N·m on average: the loop is well inside it, and settles on the target.
  EXPECT_LE(peak, 400.0);
  EXPECT_GT(peak, 0.72 * 50.0 / 8.0);
  EXPECT_NEAR(core.speed(), 50.0, 0.05);
  EXPECT_EQ(node.stats().watchdog_trips, 0u);
}

// pump() is handle() and poll() for each frame, then poll() once more, except when that last poll
// would be a second one at the same time with the shaft there already (settled): the node run by
// pump() and one run by hand, with every poll, stay exactly alike. In CSV the drive's speed loop
// reads the shaft's speed at each poll: a frame between the SYNCs (a heartbeat, at a time the
// shaft has not reached) leaves a poll that is not settled, and the last one must be made.
TEST(EmulatorNodeSpeedLoop, PumpIsHandleThenPollLeavingOutOnlyASettledRepeat) {
  config::Scenario s = config::load_scenario(source("config/scenarios/table1.yaml"));
  emulator::EmulatorConfig ec = sim::emulator_config(s, sim::initial_operating_point(s));
  ec.initial_speed_radps = 0.0;
  struct Side {
    Side(const config::Scenario& sc, const emulator::EmulatorConfig& c)
        : core(c),
          drive(bench::emulated_device_config(sc.can.drive, sc.can.master_node, 0, std::nullopt,
                                              c.inertia_kgm2)),
          node(core, drive, nullptr, bus.drive(), 0) {}
    void drain() {
      can::Frame f;
      std::int64_t rx = 0;
      while (bus.controller().receive(f, 0, rx) == can::RecvStatus::kMessage) sent.push_back(f.id);
    }
    emulator::EmulatorCore core;
    canopen::DriveDevice drive;
    can::InProcessFrameBus bus;
    bench::EmulatorNode node;
    std::vector<std::uint32_t> sent;
  };
  Side pumped(s, ec), by_hand(s, ec);
  std::int64_t now = 0;
  pumped.node.power_on(now);
  by_hand.node.power_on(now);
  auto send = [&](std::uint32_t id, std::initializer_list<std::uint8_t> b) {
    can::Frame out;
    out.id = id;
    out.len = static_cast<std::uint8_t>(b.size());
    std::size_t i = 0;
    for (const std::uint8_t x : b) out.data[i++] = x;
    ASSERT_EQ(pumped.bus.controller().send(out), can::SendStatus::kOk);
    EXPECT_EQ(pumped.node.pump(now, [&] { return now; }), 1);
    by_hand.node.handle(out, now);
    by_hand.node.poll(now);
    pumped.drain();
    by_hand.drain();
  };
  auto alike = [&](int k) {
    ASSERT_EQ(pumped.core.speed(), by_hand.core.speed()) << k;
    ASSERT_EQ(pumped.core.time(), by_hand.core.time()) << k;
    ASSERT_EQ(pumped.core.drive_torque(), by_hand.core.drive_torque()) << k;
    ASSERT_EQ(pumped.drive.torque_command_nm(), by_hand.drive.torque_command_nm()) << k;
    ASSERT_EQ(pumped.drive.statusword(), by_hand.drive.statusword()) << k;
    ASSERT_EQ(pumped.sent, by_hand.sent) << k;
  };
  const auto target =
      static_cast<std::uint32_t>(std::lround(50.0 / pumped.drive.velocity_unit_radps()));
  send(0x601, {0x2F, 0x60, 0x60, 0x00, 9, 0, 0, 0});  // CSV
  send(0x601, {0x23, 0xFF, 0x60, 0x00, static_cast<std::uint8_t>(target),
               static_cast<std::uint8_t>(target >> 8), static_cast<std::uint8_t>(target >> 16),
               static_cast<std::uint8_t>(target >> 24)});
  send(0x000, {0x01, 0x01});
  for (int k = 0; k < 100; ++k) {
    const std::uint16_t cw = k == 0 ? 0x06 : k == 1 ? 0x07 : 0x0F;
    send(0x080, {});  // the shaft is advanced to the SYNC: the polls after it are settled
    send(0x201, {static_cast<std::uint8_t>(cw), 0, 0, 0});
    alike(k);
    now += 10 * kMs;
    send(0x710, {0x05});  // a heartbeat before any poll at this time: not settled
    alike(k);
    for (int i = 0; i < 2; ++i) {  // the timers between the SYNCs, at 10 ms
      now += 10 * kMs;
      pumped.node.poll(now);
      by_hand.node.poll(now);
    }
    now += 10 * kMs;
    alike(k);
  }
  EXPECT_TRUE(pumped.drive.speed_mode());
  EXPECT_GT(pumped.core.speed(), 10.0);
}

}  // namespace
}  // namespace wtsim
