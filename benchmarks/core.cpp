// Cost of the per-cycle work: a filter step, a strategy step, a whole controller-core cycle
// (turbine, wind, strategy and protection) and an emulator cycle of the shaft.
// Run: build/release/benchmarks/wtsim_benchmark_core

#include <benchmark/benchmark.h>

#include <cmath>
#include <string>
#include <vector>

#include "wtsim/config/scenario.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/control/strategy.hpp"
#include "wtsim/dsp/iir_filter.hpp"
#include "wtsim/model/plant.hpp"

namespace {

using wtsim::control::Strategy;
using wtsim::control::StrategyKind;

void BM_IirFilterStep(benchmark::State& state) {
  wtsim::model::CompensationDesign d;
  d.multiple = 10.0;
  wtsim::dsp::IirFilter f(wtsim::control::deviation_filter(d));  // order 6, Table 1
  double x = 0.0;
  for (auto _ : state) {
    x += 1e-3;
    benchmark::DoNotOptimize(f.step(x));
  }
}
BENCHMARK(BM_IirFilterStep);

void BM_StrategyStep(benchmark::State& state) {
  wtsim::model::CompensationDesign d;
  d.multiple = 10.0;
  const auto kind = static_cast<StrategyKind>(state.range(0));
  Strategy s(kind, d);
  s.reset(0.0, 0.0);
  double w = 0.0;
  for (auto _ : state) {
    w += 1e-4;
    benchmark::DoNotOptimize(s.step(std::sin(w), w));
  }
  state.SetLabel(std::string(wtsim::control::to_string(kind)));
}
BENCHMARK(BM_StrategyStep)->DenseRange(0, 3);

void BM_ControllerCoreCycle(benchmark::State& state) {
  // The Table 1 scenario's core: Kaimal wind, MPPT turbine, suppressor at M = 10, protection on;
  // arg 0: compensation.design configured, 1: tracking (the RLS bank over k0 = 1..8 and its
  // estimate every cycle).
  const bool tracking = state.range(0) == 1;
  std::vector<std::string> sets;
  if (tracking) sets.emplace_back("compensation.design=tracking");
  const wtsim::config::Scenario s =
      wtsim::config::load_scenario(WTSIM_SOURCE_DIR "/config/scenarios/table1.yaml", sets);
  const wtsim::model::Turbine turbine(s.turbine);
  const wtsim::model::Wind wind = wtsim::model::Wind::build(s.wind, s.duration_s);
  wtsim::control::ControllerCore core(s.controller, &turbine, &wind);
  const double w0 = wtsim::sim::initial_operating_point(s).speed_radps;
  core.reset(0.0, w0);
  wtsim::control::ControlRecord rec;
  int k = 0;
  for (auto _ : state) {
    const double t = 0.04 * (k % 7000);
    const wtsim::model::FeedbackMsg fb{w0 + 1e-3 * std::sin(0.1 * k), 1.0, 1, 1};
    benchmark::DoNotOptimize(core.step(fb, true, t, rec));
    ++k;
  }
  if (core.faulted()) state.SkipWithError("the core tripped");
  state.SetLabel(tracking ? "tracking" : "configured");
}
BENCHMARK(BM_ControllerCoreCycle)->Arg(0)->Arg(1);

void BM_ContinuousPlantCycle(benchmark::State& state) {
  // One 40 ms cycle of the shaft with 1 ms sub-steps and one command scheduled.
  wtsim::model::ContinuousPlant p(0.72, 0.01, 1e-3);
  double t = 0.0;
  for (auto _ : state) {
    p.schedule(t + 0.18, std::sin(t));
    t += 0.04;
    p.advance_to(t);
    benchmark::DoNotOptimize(p.speed());
  }
}
BENCHMARK(BM_ContinuousPlantCycle);

}  // namespace

BENCHMARK_MAIN();
