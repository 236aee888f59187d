// Cost of the per-cycle work: a filter step and a strategy step.
// Run: build/release/bench/wtsim_bench_core

#include <benchmark/benchmark.h>

#include <cmath>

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
