// The master's speed phases (canopen::Master, MasterConfig::speed) on the Table 1 bench, wired as
// the offline bench wires it (ControllerNode, EmulatorNode, wtsim's emulated drives with their
// own speed loop), with the shaft at rest at power-up and running from then on: the spin-up in
// CSV and in PV, the bumpless switch to CST, the refusals, and the ramp to rest at the stop. The
// frames are checked against CiA 301/402's: the SDO requests' bytes, RPDO2 on 0x300 + id, the
// statusword's states; the ramps against their closed forms.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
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

struct Logged {
  can::Frame f;
  std::int64_t t;
};

class Tap final : public can::Transport {
 public:
  Tap(can::Transport& inner, const std::int64_t& now) : inner_(inner), now_(now) {}
  can::SendStatus send(const can::Frame& f) noexcept override {
    sent.push_back({f, now_});
    return inner_.send(f);
  }
  can::RecvStatus receive(can::Frame& f, std::int64_t deadline_ns,
                          std::int64_t& rx_time_ns) noexcept override {
    return inner_.receive(f, deadline_ns, rx_time_ns);
  }
  can::BusStats& stats() noexcept override { return inner_.stats(); }
  std::vector<Logged> sent;

 private:
  can::Transport& inner_;
  const std::int64_t& now_;
};

std::string source(const std::string& rel) {
  return std::string(WTSIM_SOURCE_DIR) + "/" + rel;
}

using DriveEdit = std::function<void(canopen::DriveDeviceConfig&)>;

// Table 1's bench with the shaft at rest at power-up (its physics running from then on: epoch 0)
// and the master's speed phases to the run's start speed.
struct SpinRig {
  explicit SpinRig(const DriveEdit& edit = {}, bool ramp_stop = true)
      : s(config::load_scenario(source("config/scenarios/table1.yaml"), {"duration_s=20"})),
        turbine(s.turbine),
        wind(model::Wind::build(s.wind, s.duration_s)),
        core(s.controller, &turbine, &wind),
        op(sim::initial_operating_point(s)),
        emu(at_rest(sim::emulator_config(s, op))),
        period_ns(std::llround(s.controller.design.period_s * 1e9)),
        ctl(frames.controller(), now),
        master(config(s, op, ramp_stop)),
        node(core, master, ctl, s.can.generator_mode),
        drive(edited(
            bench::emulated_device_config(s.can.drive, s.can.master_node, s.can.drive_consumer_ms,
                                          s.emulator.torque_limit_nm, s.emulator.inertia_kgm2),
            edit)),
        generator(bench::emulated_device_config(*s.can.generator, s.can.master_node,
                                                s.can.drive_consumer_ms, s.emulator.torque_limit_nm,
                                                s.emulator.inertia_kgm2)),
        emulator(emu, drive, &generator, frames.drive(), 0) {
    core.reset(0.0, op.speed_radps);
  }
  static emulator::EmulatorConfig at_rest(emulator::EmulatorConfig e) {
    e.initial_speed_radps = 0.0;
    e.initial_torque_nm = 0.0;
    e.initial_generator_torque_nm = 0.0;
    return e;
  }
  static canopen::DriveDeviceConfig edited(canopen::DriveDeviceConfig c, const DriveEdit& e) {
    if (e) e(c);
    return c;
  }
  static canopen::MasterConfig config(const config::Scenario& s, const sim::OperatingPoint& op,
                                      bool ramp_stop) {
    canopen::MasterConfig m = bench::master_config(s.can);
    m.speed.spin_up = true;
    m.speed.ramp_stop = ramp_stop;
    m.speed.node = bench::kDriveIndex;
    m.speed.target_radps = op.speed_radps;
    m.speed.accel_radps2 = 10.0;
    m.speed.decel_radps2 = 20.0;
    m.speed.tolerance_radps = 0.2;
    m.speed.hold_ns = 1000 * kMs;
    return m;
  }

  // Power on, the start-up in 1 ms steps, then cycles until the master is ready, has failed or
  // `limit` passed. Returns the number of cycles.
  int start_up(std::int64_t limit = 60'000 * kMs) {
    now = 0;
    emulator.power_on(now);
    can::Frame f;
    std::int64_t rx = 0;
    while (frames.controller().receive(f, 0, rx) == can::RecvStatus::kMessage) {
    }
    node.start(now);
    while (!master.failed() && master.phase() < canopen::MasterPhase::kEnabling && now < limit) {
      pump_both();
      now += kMs;
    }
    int n = 0;
    while (!master.failed() && !master.ready() && now < limit) {
      between_cycles();
      control::ControlRecord rec;
      cycle(0.0, rec);
      ++n;
    }
    return n;
  }
  void pump_both() {
    auto clock = [this] { return now; };
    for (int i = 0; i < 4; ++i) {
      emulator.pump(now, clock);
      node.pump(now, clock);
    }
  }
  // The 10 ms polls between two cycles (the physics and the timers), as CanopenBus runs them.
  void between_cycles() {
    const std::int64_t next = now + period_ns;
    for (now += 10 * kMs; now < next; now += 10 * kMs) pump_both();
    now = next;
  }
  bool cycle(double t, control::ControlRecord& rec) {
    auto clock = [this] { return now; };
    node.begin_cycle(now);
    emulator.pump(now, clock);
    node.receive(now, clock);
    const bool stepped = node.finish_cycle(t, rec, now);
    emulator.pump(now, clock);
    return stepped;
  }
  // The stop: begin_stop, then cycles until stopped or failed (at most `cycles`).
  struct Sample {
    std::int64_t t;
    double speed_radps;
    bool enabled;  // the drive motor in Operation enabled
  };
  // The stop; trace (when given) gets the shaft at each cycle's start.
  int stop(int cycles = 2000, std::vector<Sample>* trace = nullptr) {
    node.begin_stop(now);
    int n = 0;
    while (!master.stopped() && !master.failed() && n < cycles) {
      between_cycles();
      if (trace) {
        trace->push_back(
            {now, emu.speed(), drive.drive_state() == canopen::DriveState::kOperationEnabled});
      }
      auto clock = [this] { return now; };
      node.begin_cycle(now);
      emulator.pump(now, clock);
      node.receive(now, clock);
      node.finish_startup_cycle(now);
      emulator.pump(now, clock);
      ++n;
    }
    return n;
  }

  std::uint8_t drive_id() const { return s.can.drive.plan.node_id; }
  double count_radps() const { return drive.velocity_unit_radps(); }
  // The SDO requests to the drive (0x600 + id), their 8 bytes, in order.
  std::vector<std::vector<std::uint8_t>> sdo_requests() const {
    std::vector<std::vector<std::uint8_t>> out;
    for (const Logged& l : ctl.sent) {
      if (l.f.id == 0x600u + drive_id()) out.emplace_back(l.f.data, l.f.data + l.f.len);
    }
    return out;
  }
  std::vector<Logged> sent_on(std::uint32_t id) const {
    std::vector<Logged> out;
    for (const Logged& l : ctl.sent) {
      if (l.f.id == id) out.push_back(l);
    }
    return out;
  }

  config::Scenario s;
  model::Turbine turbine;
  model::Wind wind;
  control::ControllerCore core;
  sim::OperatingPoint op;
  emulator::EmulatorCore emu;
  std::int64_t period_ns;
  std::int64_t now = 0;
  can::InProcessFrameBus frames;
  Tap ctl;
  canopen::Master master;
  bench::ControllerNode node;
  canopen::DriveDevice drive;
  canopen::DriveDevice generator;
  bench::EmulatorNode emulator;
};

std::int32_t le32(const std::uint8_t* p) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(p[0]) | (p[1] << 8) | (p[2] << 16) |
                                   (static_cast<std::uint32_t>(p[3]) << 24));
}
std::int16_t le16s(const std::uint8_t* p) {
  return static_cast<std::int16_t>(p[0] | (p[1] << 8));
}

// An SDO request's command byte and object: expedited download of n bytes (CiA 301: 0x2F, 0x2B,
// 0x23 for 1, 2, 4 bytes), or an upload request (0x40).
bool is_request(const std::vector<std::uint8_t>& r, std::uint8_t cmd, std::uint16_t index,
                std::uint8_t sub) {
  return r.size() == 8 && r[0] == cmd && r[1] == (index & 0xFF) && r[2] == (index >> 8) &&
         r[3] == sub;
}
std::ptrdiff_t find_request(const std::vector<std::vector<std::uint8_t>>& reqs, std::uint8_t cmd,
                            std::uint16_t index, std::uint8_t sub, std::ptrdiff_t from = 0,
                            int value = -1) {
  for (std::size_t i = static_cast<std::size_t>(from); i < reqs.size(); ++i) {
    if (is_request(reqs[i], cmd, index, sub) && (value < 0 || reqs[i][4] == value))
      return static_cast<std::ptrdiff_t>(i);
  }
  return -1;
}

TEST(MasterSpinUp, CsvBringsTheShaftFromRestToTheStartSpeedAndSwitchesToCstAtIt) {
  SpinRig r;
  const double target = r.op.speed_radps;
  ASSERT_GT(target, 5.0);
  r.start_up();
  ASSERT_TRUE(r.master.ready()) << canopen::describe(r.master.error());
  const canopen::SpeedReport& rep = r.master.speed_report();
  EXPECT_EQ(r.master.supported_modes(), 0x304u);  // CST, CSV, PV (the emulated drive's 0x6502)
  EXPECT_EQ(rep.mode, 9);
  EXPECT_TRUE(rep.spun_up);
  EXPECT_NEAR(rep.start_speed_radps, 0.0, 0.01);
  EXPECT_NEAR(rep.speed_at_t0_radps, target, 0.2);
  EXPECT_NEAR(r.emu.speed(), target, 0.2);
  // At least the ramp and the hold; within the time limit.
  const double ramp_s = target / 10.0;
  EXPECT_GE(rep.spin_up_ns * 1e-9, ramp_s + 1.0);
  EXPECT_LE(rep.spin_up_ns * 1e-9, 1.5 * ramp_s + 1.0 + 2.0);

  // The configuration mapped RPDO2 to 0x60FF by CiA 301's sequence (COB-ID 0x300 + id not valid,
  // type 1, sub0 0, the entry 0x60FF0020, sub0 1, valid), after reading 0x6502.
  const auto reqs = r.sdo_requests();
  const std::uint8_t id = r.drive_id();
  const std::ptrdiff_t modes = find_request(reqs, 0x40, 0x6502, 0);
  ASSERT_GE(modes, 0);
  const std::ptrdiff_t entry = find_request(reqs, 0x23, 0x1601, 1, modes);
  ASSERT_GT(entry, modes);
  EXPECT_EQ(le32(&reqs[entry][4]), 0x60FF0020);
  const std::ptrdiff_t valid = find_request(reqs, 0x23, 0x1401, 1, entry);
  ASSERT_GT(valid, entry);
  EXPECT_EQ(static_cast<std::uint32_t>(le32(&reqs[valid][4])), 0x300u + id);
  // CSV by SDO, confirmed on 0x6061; later CST (10), confirmed.
  const std::ptrdiff_t csv = find_request(reqs, 0x2F, 0x6060, 0, valid, 9);
  ASSERT_GT(csv, valid);
  EXPECT_TRUE(is_request(reqs[csv + 1], 0x40, 0x6061, 0));
  const std::ptrdiff_t cst = find_request(reqs, 0x2F, 0x6060, 0, csv, 10);
  ASSERT_GT(cst, csv);
  EXPECT_TRUE(is_request(reqs[cst + 1], 0x40, 0x6061, 0));

  // RPDO2, every cycle of the spin-up: from the measured speed (0), never a step above
  // accel T (+ one count of rounding), ending on the target.
  const std::vector<Logged> rpdo2 = r.sent_on(0x300u + id);
  ASSERT_GT(rpdo2.size(), static_cast<std::size_t>(ramp_s / 0.04));
  const double step_counts = 10.0 * 0.04 / r.count_radps();
  double prev = 0.0;
  for (const Logged& l : rpdo2) {
    ASSERT_EQ(l.f.len, 4);
    const double v = le32(l.f.data);
    EXPECT_LE(v - prev, step_counts + 1.0);
    EXPECT_GE(v - prev, -1.0);
    prev = v;
  }
  EXPECT_NEAR(prev * r.count_radps(), target, 1e-3);
  // The first 0x60FF is the measured speed: it precedes the request for CSV (acted at a SYNC
  // before the mode changes).
  EXPECT_NEAR(le32(rpdo2.front().f.data) * r.count_radps(), 0.0, 0.01);

  // Nothing but torque 0 in RPDO1 before the hold; the generator's RPDO1 zero throughout.
  const std::vector<Logged> rpdo1 = r.sent_on(0x200u + id);
  const std::int64_t first_v = rpdo2.front().t;
  for (const Logged& l : rpdo1) {
    if (l.t < first_v + static_cast<std::int64_t>(ramp_s * 1e9)) {
      EXPECT_EQ(le16s(&l.f.data[2]), 0);
    }
  }
  for (const Logged& l : r.sent_on(0x200u + r.s.can.generator->plan.node_id)) {
    if (l.t < r.now) {  // before the cycle of t = 0
      EXPECT_EQ(le16s(&l.f.data[2]), 0);
    }
  }

  // The switch: the preset is the compensated loop's steady state at the first Delta T (net;
  // the generator at 0), and it differs from the speed loop's holding torque by less than one
  // cycle's rate limit.
  const double preset = r.core.steady_command(0.0, rep.speed_at_t0_radps);
  EXPECT_NEAR(rep.preset_torque_nm, preset, 0.1);  // one ‰ of 100 N·m
  const double rate_step = r.s.controller.protection.torque_rate_limit_nmps * 0.04;
  EXPECT_LE(std::abs(rep.preset_torque_nm - rep.holding_torque_nm), rate_step);

  // The run from t = 0: the loop starts in its steady state, the shaft with it. Until the first
  // command acts ((k0 + lambda0) T = 4.5 cycles) the shaft turns on the torques in force at the
  // switch (the holding torque, then the preset): the acceleration the loop measures is nil, no
  // kick. (From then on it is the wind's.)
  for (int k = 0; k < 50; ++k) {
    r.between_cycles();
    control::ControlRecord rec;
    ASSERT_TRUE(r.cycle(k * 0.04, rec));
    if (k >= 1 && k <= 4) {
      EXPECT_LT(std::abs(rec.accel_radps2), 0.05) << k;
    }
  }
  EXPECT_FALSE(r.core.faulted());
}

TEST(MasterSpinUp, ItsCyclesAllocateNothing) {
  SpinRig r;
  r.now = 0;
  r.emulator.power_on(0);
  can::Frame f;
  std::int64_t rx = 0;
  while (r.frames.controller().receive(f, 0, rx) == can::RecvStatus::kMessage) {
  }
  r.node.start(0);
  while (r.master.phase() < canopen::MasterPhase::kEnabling && r.now < 10'000 * kMs) {
    r.pump_both();
    r.now += kMs;
  }
  r.ctl.sent.reserve(100000);
  std::size_t allocations = 0;
  int spin_cycles = 0;
  while (!r.master.ready() && !r.master.failed() && r.now < 60'000 * kMs) {
    r.between_cycles();
    control::ControlRecord rec;
    const bool spinning = r.master.phase() == canopen::MasterPhase::kSpinningUp;
    const test::AllocationGuard g;
    auto clock = [&r] { return r.now; };
    r.node.begin_cycle(r.now);
    r.emulator.pump(r.now, clock);
    r.node.receive(r.now, clock);
    r.node.finish_cycle(0.0, rec, r.now);
    r.emulator.pump(r.now, clock);
    if (spinning) {
      allocations += g.count();
      ++spin_cycles;
    }
  }
  ASSERT_TRUE(r.master.ready());
  EXPECT_GT(spin_cycles, 50);
  EXPECT_EQ(allocations, 0u);
}

TEST(MasterSpinUp, PvWhenTheDriveHasNoCsvTheDrivesProfileRamps) {
  SpinRig r([](canopen::DriveDeviceConfig& c) { c.drive.supported_modes = 0x204; });  // CST, PV
  r.start_up();
  ASSERT_TRUE(r.master.ready()) << canopen::describe(r.master.error());
  EXPECT_EQ(r.master.speed_report().mode, 3);
  EXPECT_NEAR(r.emu.speed(), r.op.speed_radps, 0.2);
  const auto reqs = r.sdo_requests();
  // No RPDO2 mapping, no RPDO2: 6083, 6084 = 10 rad/s² in counts per second; 60FF the target;
  // 6060 = 3; 6061 read.
  EXPECT_LT(find_request(reqs, 0x23, 0x1601, 1), 0);
  EXPECT_TRUE(r.sent_on(0x300u + r.drive_id()).empty());
  const std::ptrdiff_t a = find_request(reqs, 0x23, 0x6083, 0);
  ASSERT_GE(a, 0);
  EXPECT_NEAR(le32(&reqs[a][4]), 10.0 / r.count_radps(), 1.0);
  EXPECT_TRUE(is_request(reqs[a + 1], 0x23, 0x6084, 0));
  EXPECT_TRUE(is_request(reqs[a + 2], 0x23, 0x60FF, 0));
  EXPECT_NEAR(le32(&reqs[a + 2][4]) * r.count_radps(), r.op.speed_radps, 1e-3);
  EXPECT_TRUE(is_request(reqs[a + 3], 0x2F, 0x6060, 0));
  EXPECT_EQ(reqs[a + 3][4], 3);
  EXPECT_TRUE(is_request(reqs[a + 4], 0x40, 0x6061, 0));
}

TEST(MasterSpinUp, ADriveWithNeitherCsvNorPvIsRefusedNaming6502AndLeftDisabled) {
  SpinRig r([](canopen::DriveDeviceConfig& c) { c.drive.supported_modes = 0x200; });  // CST
  r.start_up();
  ASSERT_TRUE(r.master.failed());
  EXPECT_EQ(r.master.error().kind, canopen::MasterErrorKind::kNoSpeedMode);
  const std::string msg = canopen::describe(r.master.error());
  EXPECT_NE(msg.find("6502:00"), std::string::npos) << msg;
  EXPECT_NE(msg.find("0x00000200"), std::string::npos) << msg;
  // Nothing but torque 0, then the power stage off (0x0000).
  for (const Logged& l : r.sent_on(0x200u + r.drive_id())) EXPECT_EQ(le16s(&l.f.data[2]), 0);
  for (int k = 0; k < 5; ++k) {
    r.between_cycles();
    r.node.begin_cycle(r.now);
    r.emulator.pump(r.now, [&r] { return r.now; });
    r.node.finish_startup_cycle(r.now);
    r.emulator.pump(r.now, [&r] { return r.now; });
  }
  EXPECT_NE(r.drive.drive_state(), canopen::DriveState::kOperationEnabled);
  EXPECT_LT(std::abs(r.emu.speed()), 0.01);
}

TEST(MasterSpinUp, ADriveTooWeakForTheStartSpeedInTimeFailsAtTheTimeLimit) {
  // 0x6072 = 2 ‰ of 100 N·m: 0.2 N·m on 0.72 kg·m² (less friction) cannot reach the start speed
  // within 1.5 x its ramp + hold + margin.
  SpinRig r([](canopen::DriveDeviceConfig& c) { c.max_torque_permille = 2; });
  r.start_up();
  ASSERT_TRUE(r.master.failed());
  const canopen::MasterError& e = r.master.error();
  EXPECT_EQ(e.kind, canopen::MasterErrorKind::kSpeedTimeout);
  EXPECT_EQ(e.step, canopen::StartupStep::kSpinUp);
  const double limit_s = 1.5 * r.op.speed_radps / 10.0 + 1.0 + 2.0;
  EXPECT_NEAR(e.timeout_ns * 1e-9, limit_s, 1e-6);
  EXPECT_LT(e.speed_radps, r.op.speed_radps - 0.2);
  const std::string msg = canopen::describe(e);
  EXPECT_NE(msg.find("spin-up"), std::string::npos) << msg;
  EXPECT_NE(msg.find("606C:00"), std::string::npos) << msg;
  for (const Logged& l : r.sent_on(0x200u + r.drive_id())) EXPECT_EQ(le16s(&l.f.data[2]), 0);
}

TEST(MasterSpinUp, TheRampStopBringsTheShaftBelowTheToleranceThenDisablesTheDrive) {
  SpinRig r;
  r.start_up();
  ASSERT_TRUE(r.master.ready());
  for (int k = 0; k < 25; ++k) {
    r.between_cycles();
    control::ControlRecord rec;
    r.cycle(k * 0.04, rec);
  }
  const double w = r.emu.speed();
  const std::size_t before = r.sent_on(0x300u + r.drive_id()).size();
  std::vector<SpinRig::Sample> trace;
  const int n = r.stop(2000, &trace);
  ASSERT_TRUE(r.master.stopped()) << canopen::describe(r.master.error());
  // The drive is disabled only after the shaft has stayed within the tolerance for the hold
  // (1 s, as before the switch): the speed loop's overshoot past 0 as the ramp ends has settled.
  const auto off =
      std::find_if(trace.begin(), trace.end(), [](const auto& x) { return !x.enabled; });
  ASSERT_NE(off, trace.end());
  const std::int64_t hold = 1000 * kMs;  // SpinRig::config's hold_ns
  int held = 0;
  for (auto it = trace.begin(); it != off; ++it) {
    if (it->t >= off->t - hold) {
      EXPECT_LE(std::abs(it->speed_radps), 0.2) << "at " << (off->t - it->t) * 1e-9 << " s before";
      ++held;
    }
  }
  EXPECT_GE(held, static_cast<int>(hold / 40'000'000) - 1);
  const canopen::SpeedReport& rep = r.master.speed_report();
  EXPECT_TRUE(rep.ramp_stopped);
  EXPECT_TRUE(rep.disabled);
  EXPECT_LE(std::abs(rep.disable_speed_radps), 0.2);
  EXPECT_LE(std::abs(r.emu.speed()), 0.25);
  const canopen::DriveState st = r.drive.drive_state();
  EXPECT_TRUE(st == canopen::DriveState::kReadyToSwitchOn ||
              st == canopen::DriveState::kSwitchOnDisabled);
  // At least the ramp w/decel; RPDO2 ramps down from the measured speed by decel T a cycle.
  EXPECT_GE(n * 0.04, w / 20.0);
  const std::vector<Logged> rpdo2 = r.sent_on(0x300u + r.drive_id());
  ASSERT_GT(rpdo2.size(), before);
  double prev = le32(rpdo2[before].f.data);
  EXPECT_NEAR(prev * r.count_radps(), w, 0.3);
  for (std::size_t i = before + 1; i < rpdo2.size(); ++i) {
    const double v = le32(rpdo2[i].f.data);
    EXPECT_LE(prev - v, 20.0 * 0.04 / r.count_radps() + 1.0);
    EXPECT_LE(v, prev + 1.0);
    prev = v;
  }
  EXPECT_EQ(prev, 0.0);
}

TEST(MasterSpinUp, AfterAFrozenSensorTripTheStopDoesNotRampOnTheFrozenSpeed) {
  // The protection latched sensor_frozen: the speed the TPDO reports is not the shaft's, and a
  // ramp to rest held against it would never end. The drive is disabled at once, and coasts.
  SpinRig r;
  r.start_up();
  ASSERT_TRUE(r.master.ready());
  r.core.raise_fault(control::FaultCause::kSensorFrozen, 0.0);
  const std::size_t rpdo2_before = r.sent_on(0x300u + r.drive_id()).size();
  r.stop();
  ASSERT_TRUE(r.master.stopped()) << canopen::describe(r.master.error());
  EXPECT_FALSE(r.master.speed_report().ramp_stopped);
  EXPECT_GT(r.master.speed_report().disable_speed_radps, r.op.speed_radps - 1.0);
  EXPECT_EQ(r.sent_on(0x300u + r.drive_id()).size(), rpdo2_before);  // no velocity sent
  const auto reqs = r.sdo_requests();
  EXPECT_EQ(
      std::count_if(reqs.begin(), reqs.end(),
                    [](const auto& q) { return is_request(q, 0x2F, 0x6060, 0) && q[4] == 9; }),
      1);  // the spin-up's only
}

TEST(MasterSpinUp, WithoutTheRampStopTheDriveIsDisabledAtSpeedAndCoasts) {
  SpinRig r({}, false);
  r.start_up();
  ASSERT_TRUE(r.master.ready());
  r.stop();
  ASSERT_TRUE(r.master.stopped());
  EXPECT_FALSE(r.master.speed_report().ramp_stopped);
  EXPECT_GT(r.master.speed_report().disable_speed_radps, r.op.speed_radps - 1.0);
}

}  // namespace
}  // namespace wtsim
