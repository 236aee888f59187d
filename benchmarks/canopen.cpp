// Cost of one 40 ms cycle on the CANopen bus, the Table 1 bench (drive motor and generator,
// commanded): the controller's master and the emulated CiA 402 drives over the in-process frame
// bus, as the offline bench runs them (src/sim/offline_bench.cpp) and as wtsim-controller and
// wtsim-emulator do between and in their cycles.
//   BM_CanopenCycle    the offline bench's whole cycle: the timers of both sides at 10 ms between
//                      the cycles, SYNC, the TPDOs, the core's step, the RPDOs, the shaft's 40 sub-
//                      steps (what the ideal bus does too: BM_CoreAndShaftCycle)
//   BM_CoreAndShaftCycle  the same cycle without a bus: the core's step and the shaft's (the
//                      difference to BM_CanopenCycle is the frame path)
//   BM_FrameCycle      the frame path alone: the master's cycle (targets fixed, no core) and the
//                      drives' (the emulator node with its shaft)
//   BM_DriveDevicePoll one drive's timers and state publication (a poll, as between the cycles)
// Run: build/release/benchmarks/wtsim_benchmark_canopen

#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>

#include "wtsim/bench/bus_config.hpp"
#include "wtsim/bench/controller_node.hpp"
#include "wtsim/bench/emulator_node.hpp"
#include "wtsim/can/in_process_bus.hpp"
#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/emulator/emulator_core.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace {

using namespace wtsim;

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kPollNs = 10 * kMs;  // the offline bench's timers between the cycles

config::Scenario table1() {
  // At speed: the start-up is the shortest (no spin-up); the cycle is the same.
  return config::load_scenario(WTSIM_SOURCE_DIR "/config/scenarios/table1.yaml",
                               {"duration_s=3000", "bench.start=at_speed"});
}

// The controller and the emulator on one in-process bus, started up to the first cycle.
struct Rig {
  explicit Rig(const config::Scenario& s)
      : turbine(s.turbine),
        wind(model::Wind::build(s.wind, s.duration_s)),
        op(sim::initial_operating_point(s)),
        core(s.controller, &turbine, &wind),
        emu(sim::emulator_config(s, op)),
        master(bench::master_config(s.can)),
        node(core, master, bus.controller(), s.can.generator_mode),
        drive(bench::emulated_device_config(s.can.drive, s.can.master_node, s.can.drive_consumer_ms,
                                            s.emulator.torque_limit_nm, s.emulator.inertia_kgm2)),
        generator(bench::emulated_generator_config(s.can, s.emulator.torque_limit_nm,
                                                   s.emulator.inertia_kgm2)),
        emulator(emu, drive, &generator, bus.drive(), std::numeric_limits<std::int64_t>::max()),
        period_ns(std::llround(s.controller.design.period_s * 1e9)),
        period_s(s.controller.design.period_s) {
    core.reset(0.0, op.speed_radps);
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
  bool ok() const { return master.ready() && !core.faulted() && !emulator.any_fault(); }

  // The timers of both sides between the cycles, as the offline bench runs them.
  void between_cycles() {
    for (std::int64_t at = now - period_ns + kPollNs; at < now; at += kPollNs) {
      auto clock = [at] { return at; };
      emulator.pump(at, clock);
      node.pump(at, clock);
    }
  }
  // The offline bench's cycle k (k > 0).
  void cycle(control::ControlRecord& rec) {
    ++k;
    now = epoch + k * period_ns;
    between_cycles();
    auto clock = [this] { return now; };
    node.begin_cycle(now);
    emulator.pump(now, clock);
    node.receive(now, clock);
    node.finish_cycle(static_cast<double>(k) * period_s, rec, now);
    emulator.pump(now, clock);
  }
  // The frame path alone: the master's cycle with fixed targets (no core), the drives' and the
  // shaft's.
  void frame_cycle(std::span<const std::int16_t> targets) {
    ++k;
    now = epoch + k * period_ns;
    between_cycles();
    auto clock = [this] { return now; };
    node.begin_cycle(now);
    emulator.pump(now, clock);
    node.receive(now, clock);
    master.finish_cycle(targets, now);
    can::Frame f;
    while (master.pop_frame(f)) (void)bus.controller().send(f);
    emulator.pump(now, clock);
  }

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
  double period_s;
  std::int64_t now = 0;
  std::int64_t epoch = 0;
  std::int64_t k = 0;
};

// Cycles of a 3000 s run, then the rig starts again (its wind is 3000 s long).
constexpr std::int64_t kCyclesPerRig = 70'000;

void BM_CanopenCycle(benchmark::State& state) {
  const config::Scenario s = table1();
  auto rig = std::make_unique<Rig>(s);
  control::ControlRecord rec;
  for (auto _ : state) {
    if (rig->k == kCyclesPerRig) {
      state.PauseTiming();
      rig = std::make_unique<Rig>(s);
      state.ResumeTiming();
    }
    rig->cycle(rec);
    benchmark::DoNotOptimize(rec.speed_radps);
  }
  if (!rig->ok()) state.SkipWithError("the bench tripped");
}
BENCHMARK(BM_CanopenCycle);

void BM_CoreAndShaftCycle(benchmark::State& state) {
  const config::Scenario s = table1();
  const model::Turbine turbine(s.turbine);
  const model::Wind wind = model::Wind::build(s.wind, s.duration_s);
  const sim::OperatingPoint op = sim::initial_operating_point(s);
  control::ControllerCore core(s.controller, &turbine, &wind);
  core.reset(0.0, op.speed_radps);
  std::optional<emulator::EmulatorCore> emu(std::in_place, sim::emulator_config(s, op));
  control::ControlRecord rec;
  model::CommandMsg cmd;
  const double period = s.controller.design.period_s;
  std::int64_t k = 0;
  for (auto _ : state) {
    const double t = static_cast<double>(k % kCyclesPerRig) * period;
    if (k % kCyclesPerRig == 0 && k > 0) {
      state.PauseTiming();
      core.reset(0.0, op.speed_radps);
      emu.emplace(sim::emulator_config(s, op));
      state.ResumeTiming();
    }
    // As the ideal bus (commanded generator): the command of the cycle before actuated now.
    const auto sample = emu->on_sync(t);
    if (k > 0) {
      emu->on_actuated(cmd.drive_torque_nm, cmd.generator_torque_nm,
                       emulator::kDrive | emulator::kGenerator, t);
    }
    model::FeedbackMsg fb;
    if (sample) {
      fb.speed_radps = sample->speed_radps;
      fb.applied_torque_nm = sample->drive_torque_nm - sample->generator_torque_nm;
      fb.generator_torque_nm = emu->generator_torque();
      fb.status = model::kStatusEnabled;
    }
    cmd = core.step(fb, sample.has_value(), t, rec);
    benchmark::DoNotOptimize(rec.speed_radps);
    ++k;
  }
}
BENCHMARK(BM_CoreAndShaftCycle);

void BM_FrameCycle(benchmark::State& state) {
  const config::Scenario s = table1();
  auto rig = std::make_unique<Rig>(s);
  // A steady pair of targets near the run's: 10 % of the drive's rating, the generator's 9 %.
  const std::array<std::int16_t, 2> targets{100, 90};
  for (auto _ : state) {
    if (rig->k == kCyclesPerRig) {
      state.PauseTiming();
      rig = std::make_unique<Rig>(s);
      state.ResumeTiming();
    }
    rig->frame_cycle(targets);
    benchmark::DoNotOptimize(rig->master.feedback(0).velocity_raw);
  }
  if (!rig->master.ready()) state.SkipWithError("the master left kReady");
}
BENCHMARK(BM_FrameCycle);

void BM_DriveDevicePoll(benchmark::State& state) {
  const config::Scenario s = table1();
  Rig rig(s);
  std::int64_t at = rig.now;
  can::Frame f;
  for (auto _ : state) {
    at += kMs;
    rig.drive.poll(at);
    while (rig.drive.pop(f)) benchmark::DoNotOptimize(f.id);
  }
}
BENCHMARK(BM_DriveDevicePoll);

}  // namespace

BENCHMARK_MAIN();
