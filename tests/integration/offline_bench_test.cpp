// The offline bench against the core library's closed forms and the paper's claims.

#include "wtsim/sim/offline_bench.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <tuple>

#include "wtsim/config/scenario.hpp"
#include "wtsim/control/analysis.hpp"

namespace wtsim::sim {
namespace {

const std::string kTable1 = std::string(WTSIM_SOURCE_DIR) + "/config/scenarios/table1.yaml";

// The deviations of a run that has them (fails the test otherwise).
const Deviations& dev(const RunResult& r) {
  if (!r.metrics.deviations) throw std::runtime_error("the run has no deviation metrics");
  return *r.metrics.deviations;
}

config::Scenario sine(const std::string& strategy, double m) {
  return config::load_scenario(
      kTable1, {"bench.bus=ideal", "input.type=torque_sine", "input.frequency_hz=1.0",
                "input.amplitude_nm=1.0", "duration_s=40", "protection.underspeed_radps=-20",
                "compensation.strategy=" + strategy, "compensation.multiple=" + std::to_string(m)});
}

TEST(OfflineBench, LinearInputSuppressorAtRoundingLevel) {
  for (double m : {2.5, 10.0, 20.0}) {
    const RunResult r = run_offline(sine("suppressor", m));
    ASSERT_TRUE(r.metrics.stable());
    EXPECT_GT(dev(r).ref_acc_rms, 0.01);
    EXPECT_LT(dev(r).acc_dev_peak, 1e-9 * dev(r).ref_acc_rms) << "M = " << m;
    EXPECT_LT(dev(r).speed_dev_peak_radps, 1e-9) << "M = " << m;
  }
}

TEST(OfflineBench, LinearInputCorrectorMatchesClosedFormAndGrows) {
  double previous = 0.0;
  for (double m : {2.0, 5.0, 10.0, 20.0}) {
    const config::Scenario s = sine("corrector", m);
    const RunResult r = run_offline(s);
    ASSERT_TRUE(r.metrics.stable());
    // The core library's closed form: |H_corrector - P/J_t| at 1 Hz.
    const control::DeviationPoint p = control::deviation_at(s.controller.design, 1.0);
    // The peak over the cycles is the sampled sinusoid's peak: within a few % of its amplitude
    // (25 samples per period) and never above it.
    EXPECT_LE(dev(r).acc_dev_peak, p.corrector_amplitude * (1 + 1e-9));
    EXPECT_GE(dev(r).acc_dev_peak, 0.95 * p.corrector_amplitude);
    // RMS of a sinusoid of that amplitude.
    EXPECT_NEAR(dev(r).acc_dev_rms, p.corrector_amplitude / std::sqrt(2.0),
                0.01 * p.corrector_amplitude);
    EXPECT_GT(dev(r).acc_dev_peak, previous);
    previous = dev(r).acc_dev_peak;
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
  ASSERT_TRUE(sup.metrics.stable());
  ASSERT_TRUE(cor.metrics.stable());
  // Measured ratio ~51 (seed 1, 300 s); a conservative bound:
  EXPECT_GT(*dev(cor).acc_dev_rms_rel / *dev(sup).acc_dev_rms_rel, 10.0);
  EXPECT_LT(*dev(sup).acc_dev_rms_rel, 0.25);
  // The suppressor's high-frequency speed fluctuation is the real turbine's, the corrector's
  // several times larger.
  EXPECT_LT(dev(sup).hf_speed_fluct_rms_radps, 1.2 * dev(sup).ref_hf_speed_fluct_rms_radps);
  EXPECT_GT(dev(cor).hf_speed_fluct_rms_radps, 5.0 * dev(cor).ref_hf_speed_fluct_rms_radps);
}

TEST(OfflineBench, ConventionalDivergesAtM25AndStopsEarly) {
  const config::Scenario s = config::load_scenario(
      kTable1,
      {"compensation.strategy=conventional", "compensation.multiple=2.5", "duration_s=120"});
  const RunResult r = run_offline(s);
  EXPECT_FALSE(r.metrics.stable());
  EXPECT_GT(r.metrics.stopped_at_s, 0.0);
  EXPECT_LT(r.metrics.stopped_at_s, 120.0);
  EXPECT_LT(r.telemetry.records.size(), 3001u);  // stopped early
  for (const auto& rec : r.telemetry.records) ASSERT_TRUE(std::isfinite(rec.speed_radps));
  // Below the limit it stays stable.
  const double limit = control::conventional_stability_limit(4, 0.5);
  const RunResult ok = run_offline(config::load_scenario(
      kTable1, {"compensation.strategy=conventional",
                "compensation.multiple=" + std::to_string(0.8 * limit), "duration_s=60"}));
  EXPECT_TRUE(ok.metrics.stable());
}

TEST(OfflineBench, StartsInSteadyStateAtTheMpptPoint) {
  // Ideal bus: exact; CANopen: within its quantisation (0.001 min^-1 = 1.05e-4 rad/s speed, 1 per
  // thousand of 100 N m = 0.1 N m torque) times the loop's gains.
  for (const auto& [bus, speed_tol, torque_tol] :
       {std::tuple{"ideal", 1e-9, 1e-9}, std::tuple{"canopen", 2e-4, 0.1}}) {
    const RunResult r = run_offline(
        config::load_scenario(kTable1, {"wind.type=constant", "wind.mean_mps=8", "duration_s=20",
                                        std::string("bench.bus=") + bus}));
    ASSERT_TRUE(r.metrics.stable());
    for (const auto& rec : r.telemetry.records) {
      ASSERT_NEAR(rec.speed_radps, r.initial_speed_radps, speed_tol) << bus;
      ASSERT_NEAR(rec.command_nm, 0.0, torque_tol) << bus;
    }
  }
}

// A run that starts out of balance starts in the steady state of the compensated loop (filters
// primed with a = Delta T/J_t, the drive holding u = Delta T/M): the suppressor then follows the
// delay-aligned turbine from t = 0, as it does from a balanced start.
TEST(OfflineBench, OffBalanceStartFollowsTheAlignedTurbineAsABalancedOne) {
  const std::vector<std::string> base{"duration_s=60", "compensation.strategy=suppressor",
                                      "bench.bus=ideal"};
  const config::Scenario balanced_s = config::load_scenario(kTable1, base);
  const double mppt = initial_operating_point(balanced_s).speed_radps;
  auto off = base;
  off.push_back("bench.initial_speed_radps=" + std::to_string(0.8 * mppt));
  const config::Scenario off_s = config::load_scenario(kTable1, off);
  // Out of balance indeed: the aerodynamic torque exceeds the generator's at 80 % speed.
  const OperatingPoint op = initial_operating_point(off_s);
  ASSERT_GT(op.delta_torque_nm, 5.0);
  EXPECT_NEAR(op.command_nm, op.delta_torque_nm / 10.0, 1e-12);  // u = Delta T/M
  const RunResult balanced = run_offline(balanced_s), offset = run_offline(off_s);
  ASSERT_TRUE(balanced.metrics.stable());
  ASSERT_TRUE(offset.metrics.stable());
  EXPECT_LE(dev(offset).speed_dev_rms_radps, 1.1 * dev(balanced).speed_dev_rms_radps);
  EXPECT_LE(dev(offset).speed_dev_peak_radps, 1.1 * dev(balanced).speed_dev_peak_radps);
}

// The linear loop under a constant Delta T from t = 0: every compensating strategy's steady
// state is a = Delta T/J_t (for none Delta T/J_s), so the bench follows the aligned reference
// (P/J_t, its hold primed with Delta T) to rounding error from the first cycle, with no settling.
TEST(OfflineBench, ConstantDeltaTFromTheStartAtRoundingLevel) {
  for (const char* strategy : {"suppressor", "corrector", "conventional"}) {
    const config::Scenario s = config::load_scenario(
        kTable1,
        {"bench.bus=ideal", "input.type=torque_sine", "input.amplitude_nm=0", "input.offset_nm=5",
         "duration_s=20", "metrics.settle_s=0", "bench.initial_speed_radps=50",
         "compensation.multiple=2", std::string("compensation.strategy=") + strategy});
    const RunResult r = run_offline(s);
    ASSERT_TRUE(r.metrics.stable()) << strategy;
    const double jt = s.controller.design.target_inertia_kgm2();
    const double a = 5.0 / jt;
    for (std::size_t k = 0; k < r.telemetry.records.size(); ++k) {
      const auto& rec = r.telemetry.records[k];
      // The closed form: w_k = w_0 + k T Delta T/J_t, and the aligned reference with it.
      const double expected = 50.0 + static_cast<double>(k) * 0.04 * a;
      ASSERT_NEAR(rec.speed_radps, expected, 1e-9 * expected) << strategy << " k " << k;
      ASSERT_NEAR(r.telemetry.ref_aligned_speed[k], expected, 1e-9 * expected) << k;
      ASSERT_NEAR(rec.accel_radps2, a, 1e-6 * a) << strategy << " k " << k;
      ASSERT_NEAR(rec.command_nm, 5.0 / 2.0, 1e-9) << strategy << " k " << k;  // Delta T/M
    }
    EXPECT_LT(dev(r).speed_dev_peak_radps, 1e-9);
  }
}

// A run that trips before its metrics window has no score: null deviations, not zeros.
TEST(OfflineBench, RunStoppedBeforeItsMetricsWindowHasNoDeviations) {
  const RunResult r = run_offline(config::load_scenario(
      kTable1, {"duration_s=20", "protection.overspeed_radps=1", "protection.underspeed_radps=0"}));
  EXPECT_EQ(r.metrics.outcome, Outcome::kTripped);
  EXPECT_EQ(r.metrics.fault, control::FaultCause::kOverspeed);
  EXPECT_EQ(r.metrics.evaluated_cycles, 0);
  EXPECT_FALSE(r.metrics.deviations.has_value());
  const nlohmann::json j = r.metrics;
  for (const DeviationField& f : deviation_fields()) EXPECT_TRUE(j[f.key].is_null()) << f.key;
  EXPECT_EQ(j["outcome"], "tripped");
  EXPECT_EQ(j["fault"], "overspeed");
  // The JSON codec is the inverse of itself, deviations or none.
  const Metrics back = j.get<Metrics>();
  EXPECT_EQ(nlohmann::json(back), j);
  const RunResult ok = run_offline(sine("suppressor", 10.0));
  const nlohmann::json jk = ok.metrics;
  EXPECT_EQ(nlohmann::json(jk.get<Metrics>()), jk);
  EXPECT_TRUE(jk["acc_dev_rms"].is_number());
}

// The linear test about standstill runs with the default protection (its speed trips are not
// armed: README), where it used to trip underspeed at t = 0.
TEST(OfflineBench, TorqueSineRunsWithTheDefaultProtection) {
  const RunResult r =
      run_offline(config::load_scenario(kTable1, {"input.type=torque_sine", "duration_s=20"}));
  EXPECT_EQ(r.metrics.outcome, Outcome::kCompleted);
  EXPECT_EQ(r.metrics.fault, control::FaultCause::kNone);
  ASSERT_TRUE(r.metrics.deviations.has_value());
  EXPECT_GT(dev(r).ref_acc_rms, 0.0);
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
