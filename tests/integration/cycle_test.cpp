// The controller's cycle and the emulated drives, driven through the in-process frame bus the way
// wtsim-controller and wtsim-emulator drive them (bench::ControllerNode: begin_cycle, receive,
// finish_cycle; bench::EmulatorNode: pump, poll): no allocation in the cycle, and the offline
// bench's trajectory exactly.

#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

#include "../support/alloc_counter.hpp"
#include "common.hpp"
#include "wtsim/bench/controller_node.hpp"
#include "wtsim/bench/emulator_node.hpp"
#include "wtsim/can/in_process_bus.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim {
namespace {

using test::kMs;
using test::kTable1;

struct Pair {
  explicit Pair(const config::Scenario& s)
      : scenario(s),
        turbine(s.turbine),
        wind(model::Wind::build(s.wind, s.duration_s)),
        op(sim::initial_operating_point(s)),
        core(s.controller, &turbine, &wind),
        emu(sim::emulator_config(s, op)),
        master(bench::master_config(s.can)),
        node(core, master, bus.controller(), s.can.generator_mode),
        drive(
            bench::emulated_device_config(s.can.drive, s.can.master_node, s.can.drive_consumer_ms)),
        generator(bench::emulated_generator_config(s.can)),
        emulator(emu, drive, &generator, bus.drive(), std::numeric_limits<std::int64_t>::max()),
        period_ns(std::llround(s.controller.design.period_s * 1e9)) {
    core.reset(0.0, op.speed_radps);
    // The programs' start-up: the emulator powers on, the controller starts the master and pumps
    // its SDO exchanges, then cycles until the drives are in Operation enabled.
    emulator.power_on(now);
    can::Frame f;
    std::int64_t rx = 0;
    while (bus.controller().receive(f, 0, rx) == can::RecvStatus::kMessage) {
    }
    node.start(now);
    while (master.phase() < canopen::MasterPhase::kEnabling && !master.failed()) {
      now += kMs;
      emulator.pump(now, [this] { return now; });
      node.pump(now, [this] { return now; });
    }
    while (!master.ready() && !master.failed()) {
      now += period_ns;
      auto clock = [this] { return now; };
      node.begin_cycle(now);
      emulator.pump(now, clock);
      node.receive(now, clock);
      node.finish_startup_cycle(now);
      emulator.pump(now, clock);
    }
    now += period_ns;
    epoch = now;
    emulator.set_epoch(epoch);
  }
  // One cycle, as wtsim-controller and wtsim-emulator take it.
  void cycle(double t, control::ControlRecord& rec) {
    auto clock = [this] { return now; };
    node.begin_cycle(now);
    emulator.pump(now, clock);
    node.receive(now, clock);
    node.finish_cycle(t, rec, now);
    emulator.pump(now, clock);
  }
  void cycle_k(std::size_t k, control::ControlRecord& rec) {
    now = epoch + static_cast<std::int64_t>(k) * period_ns;
    cycle(static_cast<double>(k) * scenario.controller.design.period_s, rec);
  }
  // Cycle 0 to warm, then the allocations of cycles 1 .. n - 1 (rec: the last one's record).
  std::size_t allocations_in(std::size_t n, control::ControlRecord& rec) {
    cycle_k(0, rec);
    test::AllocationGuard guard;
    for (std::size_t k = 1; k < n; ++k) cycle_k(k, rec);
    return guard.count();
  }
  config::Scenario scenario;
  model::Turbine turbine;
  model::Wind wind;
  sim::OperatingPoint op;
  control::ControllerCore core;
  emulator::EmulatorCore emu;
  can::InProcessFrameBus bus;
  canopen::Master master;
  bench::ControllerNode node;
  canopen::DriveDevice drive, generator;
  bench::EmulatorNode emulator;
  std::int64_t period_ns;
  std::int64_t now = 0;
  std::int64_t epoch = 0;
};

TEST(ControllerCycle, AllocatesNothing) {
  Pair p(config::load_scenario(kTable1, {"duration_s=60", "bench.start=at_speed"}));
  ASSERT_TRUE(p.master.ready()) << canopen::describe(p.master.error());
  control::ControlRecord rec;
  EXPECT_EQ(p.allocations_in(1500, rec), 0u);
  EXPECT_EQ(p.node.stats().feedback_missing, 0u);
  EXPECT_EQ(p.node.stats().cycles, 1500u);
  EXPECT_GT(rec.speed_radps, 10.0);
}

// The same with the turbine's own control at work: NREL's 5-MW turbine in region 3, the baseline
// controller and the pitch actuator stepped every cycle.
TEST(ControllerCycle, AllocatesNothingWithTheTurbinesController) {
  Pair p(config::load_scenario(test::kSource + "/config/scenarios/nrel-5mw.yaml",
                               {"duration_s=60", "bench.start=at_speed"}));
  ASSERT_TRUE(p.master.ready()) << canopen::describe(p.master.error());
  ASSERT_NE(p.core.turbine_control(), nullptr);
  control::ControlRecord rec;
  EXPECT_EQ(p.allocations_in(1500, rec), 0u);
  EXPECT_FALSE(p.core.faulted());
  EXPECT_GT(rec.pitch_deg, 5.0);  // 18 m/s: the pitch at work
}

// The same with the self-tuning at work: the identification's PRBS, the estimator every cycle
// and at least one redesign (Strategy::redesign, the bumpless transfer) inside the counted
// cycles, on the Table 1 mismatched plant (3, 0.7, 0.80) against the design (4, 0.5, 0.72).
TEST(ControllerCycle, AllocatesNothingWhileSelfTuning) {
  for (const char* mode : {"tracking", "identified"}) {
    SCOPED_TRACE(mode);
    Pair p(config::load_scenario(
        kTable1,
        {"duration_s=60", "bench.start=at_speed", std::string("compensation.design=") + mode,
         "identification.excitation=prbs", "identification.amplitude_nm=2",
         "identification.start_s=2", "identification.duration_s=20", "plant.inertia_kgm2=0.8",
         "plant.delay.k0=3", "plant.delay.lambda=0.7"}));
    ASSERT_TRUE(p.master.ready()) << canopen::describe(p.master.error());
    control::ControlRecord rec;
    p.cycle_k(0, rec);  // warm
    std::size_t redesigned = 0, excited = 0;
    test::AllocationGuard guard;
    for (std::size_t k = 1; k < 1500; ++k) {
      p.cycle_k(k, rec);
      redesigned += (rec.flags & control::kRecordRedesigned) != 0 ? 1 : 0;
      excited += (rec.flags & control::kRecordExcited) != 0 ? 1 : 0;
    }
    EXPECT_EQ(guard.count(), 0u);
    const control::SelfTuningStats& st = p.core.tuning().stats();
    EXPECT_GE(st.redesigns, 1u);
    EXPECT_EQ(redesigned, st.redesigns);
    EXPECT_GT(st.log[0].time_s, 0.0);
    EXPECT_EQ(excited, 500u);
    EXPECT_EQ(p.core.strategy().design().delay_cycles, 3);
    if (std::string(mode) == "identified") {
      EXPECT_TRUE(st.identification_applied);
      EXPECT_EQ(st.redesigns, 1u);
    }
    EXPECT_FALSE(p.core.faulted());
    EXPECT_GT(rec.speed_radps, 10.0);
  }
}

// The same with compensation.preview: wind (the in-flight ring, the wind read ahead, the
// prediction), with the generator law and with the measured generator, and through a redesign.
TEST(ControllerCycle, AllocatesNothingWithPreview) {
  const std::vector<std::vector<std::string>> cases = {
      {"can.generator_mode=commanded"},
      {"can.generator_mode=measured"},
      {"compensation.design=tracking", "identification.excitation=prbs",
       "identification.amplitude_nm=2", "identification.start_s=2", "identification.duration_s=20",
       "plant.inertia_kgm2=0.8", "plant.delay.k0=3", "plant.delay.lambda=0.7"}};
  for (const auto& extra : cases) {
    SCOPED_TRACE(extra.front());
    std::vector<std::string> sets = {"duration_s=60", "bench.start=at_speed",
                                     "compensation.preview=wind"};
    sets.insert(sets.end(), extra.begin(), extra.end());
    Pair p(config::load_scenario(kTable1, sets));
    ASSERT_TRUE(p.master.ready()) << canopen::describe(p.master.error());
    control::ControlRecord rec;
    EXPECT_EQ(p.allocations_in(1500, rec), 0u);
    EXPECT_FALSE(p.core.faulted());
    EXPECT_GT(rec.speed_radps, 10.0);
    if (extra.size() > 1) {
      EXPECT_GE(p.core.tuning().stats().redesigns, 1u);
    }
  }
}

TEST(ControllerCycle, ReproducesTheOfflineBenchExactly) {
  for (const char* strategy : {"suppressor", "corrector", "suppressor-preview"}) {
    const bool preview = std::string(strategy) == "suppressor-preview";
    const config::Scenario s = config::load_scenario(
        kTable1, {"duration_s=60", "bench.start=at_speed",
                  std::string("compensation.strategy=") + (preview ? "suppressor" : strategy),
                  std::string("compensation.preview=") + (preview ? "wind" : "none")});
    const sim::RunResult offline = sim::run_offline(s);
    Pair p(s);
    control::ControlRecord rec;
    for (std::size_t k = 0; k < offline.telemetry.records.size(); ++k) {
      p.cycle_k(k, rec);
      const auto& o = offline.telemetry.records[k];
      ASSERT_EQ(rec.speed_radps, o.speed_radps) << strategy << " cycle " << k;
      ASSERT_EQ(rec.command_nm, o.command_nm) << strategy << " cycle " << k;
      ASSERT_EQ(rec.drive_torque_nm, o.drive_torque_nm);
    }
  }
}

}  // namespace
}  // namespace wtsim
