// Speed of the offline bench: simulated seconds per wall-clock second for one run of the
// Table 1 scenario (Kaimal wind, suppressor, M = 10) with 1 ms shaft sub-steps, references
// included. Run: build/release/benchmarks/wtsim_benchmark_offline

#include <benchmark/benchmark.h>

#include "wtsim/config/scenario.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace {

void BM_OfflineRun(benchmark::State& state) {
  const double duration = static_cast<double>(state.range(0));
  const wtsim::config::Scenario s = wtsim::config::load_scenario(
      WTSIM_SOURCE_DIR "/config/scenarios/table1.yaml",
      {"duration_s=" + std::to_string(duration), "bench.substep_s=0.001"});
  for (auto _ : state) {
    benchmark::DoNotOptimize(wtsim::sim::run_offline(s).metrics.evaluated_cycles);
  }
  state.counters["sim_s_per_wall_s"] = benchmark::Counter(
      duration * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_OfflineRun)->Arg(300)->Arg(3000)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  wtsim::sim::keep_freed_memory_between_runs();  // as wtsim simulate and campaign do
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
