// The offline bench against the core library's closed forms and the paper's claims.

#include "wtsim/sim/offline_bench.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <tuple>

#include "wtsim/control/analysis.hpp"

namespace wtsim::sim {
namespace {

const std::string kTable1 = std::string(WTSIM_SOURCE_DIR) + "/config/scenarios/table1.yaml";

config::Scenario sine(const std::string& strategy, double m) {
  return config::load_scenario(
      kTable1, {"bench.bus=ideal", "input.type=torque_sine", "input.frequency_hz=1.0",
                "input.amplitude_nm=1.0", "duration_s=40", "protection.underspeed_radps=-20",
                "compensation.strategy=" + strategy, "compensation.multiple=" + std::to_string(m)});
}

TEST(OfflineBench, LinearInputSuppressorAtRoundingLevel) {
  for (double m : {2.5, 10.0, 20.0}) {
    const RunResult r = run_offline(sine("suppressor", m));
    ASSERT_TRUE(r.metrics.stable);
    EXPECT_GT(r.metrics.ref_acc_rms, 0.01);
    EXPECT_LT(r.metrics.acc_dev_peak, 1e-9 * r.metrics.ref_acc_rms) << "M = " << m;
    EXPECT_LT(r.metrics.speed_dev_peak_radps, 1e-9) << "M = " << m;
  }
}

TEST(OfflineBench, LinearInputCorrectorMatchesClosedFormAndGrows) {
  double previous = 0.0;
  for (double m : {2.0, 5.0, 10.0, 20.0}) {
    const config::Scenario s = sine("corrector", m);
    const RunResult r = run_offline(s);
    ASSERT_TRUE(r.metrics.stable);
    // The core library's closed form: |H_corrector - P/J_t| at 1 Hz.
    const control::DeviationPoint p = control::deviation_at(s.controller.design, 1.0);
    // The peak over the cycles is the sampled sinusoid's peak: within a few % of its amplitude
    // (25 samples per period) and never above it.
    EXPECT_LE(r.metrics.acc_dev_peak, p.corrector_amplitude * (1 + 1e-9));
    EXPECT_GE(r.metrics.acc_dev_peak, 0.95 * p.corrector_amplitude);
    // RMS of a sinusoid of that amplitude.
    EXPECT_NEAR(r.metrics.acc_dev_rms, p.corrector_amplitude / std::sqrt(2.0),
                0.01 * p.corrector_amplitude);
    EXPECT_GT(r.metrics.acc_dev_peak, previous);
    previous = r.metrics.acc_dev_peak;
  }
}

TEST(OfflineBench, KaimalAtM10SuppressorFarBelowCorrector) {
  const std::vector<std::string> m10{"compensation.multiple=10", "duration_s=300"};
  auto with = [&](const std::string& strategy) {
    auto sets = m10;
    sets.push_back("compensation.strategy=" + strategy);
    return run_offline(config::load_scenario(kTable1, sets));
  };
  const RunResult sup = with("suppressor"), cor = with("corrector");
  ASSERT_TRUE(sup.metrics.stable);
  ASSERT_TRUE(cor.metrics.stable);
  // Measured ratio ~51 (seed 1, 300 s); a conservative bound:
  EXPECT_GT(cor.metrics.acc_dev_rms_rel / sup.metrics.acc_dev_rms_rel, 10.0);
  EXPECT_LT(sup.metrics.acc_dev_rms_rel, 0.25);
  // The suppressor's high-frequency speed fluctuation is the real turbine's, the corrector's
  // several times larger.
  EXPECT_LT(sup.metrics.hf_speed_fluct_rms_radps, 1.2 * sup.metrics.ref_hf_speed_fluct_rms_radps);
  EXPECT_GT(cor.metrics.hf_speed_fluct_rms_radps, 5.0 * cor.metrics.ref_hf_speed_fluct_rms_radps);
}

TEST(OfflineBench, ConventionalDivergesAtM25AndStopsEarly) {
  const config::Scenario s = config::load_scenario(
      kTable1,
      {"compensation.strategy=conventional", "compensation.multiple=2.5", "duration_s=120"});
  const RunResult r = run_offline(s);
  EXPECT_FALSE(r.metrics.stable);
  EXPECT_GT(r.metrics.diverged_at_s, 0.0);
  EXPECT_LT(r.metrics.diverged_at_s, 120.0);
  EXPECT_LT(r.telemetry.records.size(), 3001u);  // stopped early
  for (const auto& rec : r.telemetry.records) ASSERT_TRUE(std::isfinite(rec.speed_radps));
  // Below the limit it stays stable.
  const double limit = control::conventional_stability_limit(4, 0.5);
  const RunResult ok = run_offline(config::load_scenario(
      kTable1, {"compensation.strategy=conventional",
                "compensation.multiple=" + std::to_string(0.8 * limit), "duration_s=60"}));
  EXPECT_TRUE(ok.metrics.stable);
}

TEST(OfflineBench, StartsInSteadyStateAtTheMpptPoint) {
  // Ideal bus: exact; through the codec: within its quantization (1e-6 rad/s speed, 1e-4 N m
  // torque) times the loop's gains.
  for (const auto& [bus, speed_tol, torque_tol] :
       {std::tuple{"ideal", 1e-9, 1e-9}, std::tuple{"can", 1e-5, 1e-3}}) {
    const RunResult r = run_offline(
        config::load_scenario(kTable1, {"wind.type=constant", "wind.mean_mps=8", "duration_s=20",
                                        std::string("bench.bus=") + bus}));
    ASSERT_TRUE(r.metrics.stable);
    for (const auto& rec : r.telemetry.records) {
      ASSERT_NEAR(rec.speed_radps, r.initial_speed_radps, speed_tol) << bus;
      ASSERT_NEAR(rec.command_nm, 0.0, torque_tol) << bus;
    }
  }
}

TEST(OfflineBench, TelemetryCsvTimeFirstWithUnits) {
  const RunResult r = run_offline(sine("suppressor", 10.0));
  const std::string csv = telemetry_csv(r.telemetry);
  EXPECT_EQ(csv.rfind("time_s,wind_mps,speed_radps,accel_radps2,", 0), 0u);
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')),
            r.telemetry.records.size() + 1);
}

}  // namespace
}  // namespace wtsim::sim
