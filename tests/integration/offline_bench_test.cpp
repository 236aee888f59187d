// The offline bench against the core library's closed forms and the paper's claims.

#include "wtsim/sim/offline_bench.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "common.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/control/analysis.hpp"
#include "wtsim/control/telemetry.hpp"
#include "wtsim/model/reference_turbine.hpp"
#include "wtsim/model/turbine.hpp"

namespace wtsim::sim {
namespace {

using test::kTable1;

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
  // The paper's idealised start (bench.start: at_speed): the shaft at the MPPT speed at t = 0.
  // Ideal bus: exact; CANopen: within its quantisation (0.001 min^-1 = 1.05e-4 rad/s speed, 1 per
  // thousand of 100 N m = 0.1 N m torque) times the loop's gains.
  for (const auto& [bus, speed_tol, torque_tol] :
       {std::tuple{"ideal", 1e-9, 1e-9}, std::tuple{"canopen", 2e-4, 0.1}}) {
    const RunResult r = run_offline(
        config::load_scenario(kTable1, {"wind.type=constant", "wind.mean_mps=8", "duration_s=20",
                                        "bench.start=at_speed", std::string("bench.bus=") + bus}));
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

// From rest with a measured generator (the equipment under test makes its torque, by the
// turbine's generator law at the speed it measures): through the hold the drive motor's speed
// loop holds the start speed against that torque, and the preset adds it to the compensated
// loop's steady state, so the switch is bumpless there too.
TEST(OfflineBench, FromRestTheSpeedLoopHoldsTheStartSpeedAgainstAMeasuredGenerator) {
  const config::Scenario s =
      config::load_scenario(kTable1, {"can.generator_mode=measured", "duration_s=30"});
  const RunResult r = run_offline(s);
  EXPECT_EQ(r.metrics.outcome, Outcome::kCompleted);
  ASSERT_TRUE(r.spin_up.has_value());
  const canopen::SpeedReport& sp = *r.spin_up;
  EXPECT_TRUE(sp.spun_up);
  EXPECT_EQ(sp.start_speed_radps, 0.0);
  const double w0 = initial_operating_point(s).speed_radps;
  EXPECT_NEAR(sp.speed_at_t0_radps, w0, 0.2);  // startup.speed_tolerance_radps
  // The generator's torque at that speed, from the turbine's law itself (a load: it brakes).
  const double load_nm =
      model::Turbine(s.turbine).generator_torque_bench(sp.speed_at_t0_radps, 0.0);
  ASSERT_GT(load_nm, 1.0);
  EXPECT_NEAR(sp.holding_torque_nm, load_nm, 0.3) << "the speed loop holds against the load";
  EXPECT_GT(sp.preset_torque_nm, 0.5 * load_nm) << "the preset carries the measured torque";
}

// The RMS of the bench's speed minus the delay-aligned reference's over [from_s, to_s).
double aligned_speed_dev_rms(const RunResult& r, double from_s, double to_s) {
  double sum = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < r.telemetry.records.size(); ++k) {
    const double t = r.telemetry.records[k].time_s;
    if (t < from_s || t >= to_s) continue;
    const double e = r.telemetry.records[k].speed_radps - r.telemetry.ref_aligned_speed[k];
    sum += e * e;
    ++n;
  }
  if (n == 0) throw std::runtime_error("no cycle in the window");
  return std::sqrt(sum / n);
}

// plant.delay_change with a design that matches the plant after the change: from a few seconds
// after it, the bench follows its aligned reference as closely as a bench whose plant has the
// new delay throughout (same wind), the delay longer (4.5 T to 5.2 T) or shorter (5 T to 4.5 T)
// than before.
TEST(OfflineBench, DelayChangeToTheDesignFollowsAsAPlantWithTheNewDelayThroughout) {
  struct Case {
    const char *old_k0, *old_lambda, *new_k0, *new_lambda;
  };
  for (const Case& x : {Case{"4", "0.5", "5", "0.2"}, Case{"5", "0", "4", "0.5"}}) {
    const std::vector<std::string> design{"duration_s=60",
                                          std::string("bench.delay.k0=") + x.new_k0,
                                          std::string("bench.delay.lambda=") + x.new_lambda};
    std::vector<std::string> changed = design;
    changed.insert(changed.end(),
                   {std::string("plant.delay.k0=") + x.old_k0,
                    std::string("plant.delay.lambda=") + x.old_lambda, "plant.delay_change.at_s=20",
                    std::string("plant.delay_change.k0=") + x.new_k0,
                    std::string("plant.delay_change.lambda=") + x.new_lambda});
    const RunResult c = run_offline(config::load_scenario(kTable1, changed));
    const RunResult t = run_offline(config::load_scenario(kTable1, design));
    ASSERT_TRUE(c.metrics.stable()) << x.old_k0;
    ASSERT_TRUE(t.metrics.stable()) << x.old_k0;
    const double after_c = aligned_speed_dev_rms(c, 25.0, 60.0);
    const double after_t = aligned_speed_dev_rms(t, 25.0, 60.0);
    EXPECT_GT(after_t, 0.05) << x.old_k0;  // the turbulent run's own deviation, not rounding
    EXPECT_NEAR(after_c, after_t, 0.1 * after_t) << x.old_k0;
    // Before the change the two plants differ, and so do the runs.
    EXPECT_GT(std::abs(aligned_speed_dev_rms(c, 5.0, 20.0) - aligned_speed_dev_rms(t, 5.0, 20.0)),
              1e-3)
        << x.old_k0;
  }
}

// The aligned reference follows the plant's delay: up to the change plus the shorter of the two
// delays it is the reference turbine with the old delay (to rounding), and from a few seconds
// after the change on it is the one with the new delay throughout, the difference decaying.
TEST(OfflineBench, DelayChangeAlignedReferenceFollowsThePlantsDelay) {
  for (const auto& [k0, lambda] : {std::pair{5, 0.2}, std::pair{3, 0.25}}) {
    const double at = 20.0, d_old = 4.5 * 0.04, d_new = (k0 + lambda) * 0.04;
    const config::Scenario s =
        config::load_scenario(kTable1, {"duration_s=60", "plant.delay_change.at_s=20",
                                        "plant.delay_change.k0=" + std::to_string(k0),
                                        "plant.delay_change.lambda=" + std::to_string(lambda)});
    const RunResult r = run_offline(s);
    ASSERT_TRUE(r.metrics.stable());
    const model::Turbine turbine(s.turbine);
    const model::Wind wind = model::Wind::build(s.wind, s.duration_s);
    const double jt = s.controller.design.target_inertia_kgm2();
    model::ReferenceTurbine old_ref(turbine, wind, jt, d_old, s.reference_step_s,
                                    r.initial_speed_radps);
    model::ReferenceTurbine new_ref(turbine, wind, jt, d_new, s.reference_step_s,
                                    r.initial_speed_radps);
    double max_before = 0.0, max_early = 0.0, max_late = 0.0, max_old_new = 0.0;
    for (std::size_t k = 0; k < r.telemetry.records.size(); ++k) {
      const double t = static_cast<double>(k) * 0.04;
      old_ref.advance_to(t);
      new_ref.advance_to(t);
      const double w = r.telemetry.ref_aligned_speed[k];
      if (t < at + std::min(d_old, d_new)) {
        max_before = std::max(max_before, std::abs(w - old_ref.speed()));
      } else if (t >= at + 5.0 && t < at + 10.0) {
        max_early = std::max(max_early, std::abs(w - new_ref.speed()));
        max_old_new = std::max(max_old_new, std::abs(old_ref.speed() - new_ref.speed()));
      } else if (t >= at + 30.0) {
        max_late = std::max(max_late, std::abs(w - new_ref.speed()));
      }
    }
    EXPECT_LT(max_before, 1e-12) << k0;  // the same computation: equal
    // The two delays' references differ by much more than the aligned one differs from the new
    // delay's, and that difference (the state at the change) decays.
    EXPECT_GT(max_old_new, 0.05) << k0;
    EXPECT_LT(max_early, 0.5 * max_old_new) << k0;
    EXPECT_LT(max_late, 0.1 * max_early) << k0;
    EXPECT_LT(max_late, 0.01) << k0;
  }
}

// The linear input's aligned reference with a delay change: Delta T_k held from
// k T + d(k T), the newest cycle's due in effect (a shorter delay supersedes), integrated by
// P/J_t: w(t) = w0 + (1/J_t) integral of the held Delta T, against the telemetry's, segment by
// segment.
TEST(OfflineBench, DelayChangeLinearAlignedReferenceHoldsEachCyclesDeltaTFromItsDelay) {
  for (const auto& [k0, lambda] : {std::pair{5, 0.0}, std::pair{3, 0.25}}) {
    const double at = 5.0, d_old = 4.5 * 0.04, d_new = (k0 + lambda) * 0.04;
    config::Scenario s = sine("suppressor", 10.0);
    s.emulator.delay_change = model::DelayChange{at, d_new};
    const RunResult r = run_offline(s);
    ASSERT_TRUE(r.metrics.stable()) << k0 << ": " << r.metrics.stop_reason;
    const auto& recs = r.telemetry.records;
    const double jt = s.controller.design.target_inertia_kgm2();
    std::vector<double> acts(recs.size());  // when each cycle's Delta T takes effect
    for (std::size_t k = 0; k < recs.size(); ++k) {
      const double tk = static_cast<double>(k) * 0.04;
      acts[k] = tk + (tk >= at - 1e-9 ? d_new : d_old);
    }
    auto held = [&](double t) {  // the newest cycle's Delta T due at t; Delta T(0) before
      double v = recs[0].delta_torque_nm;
      for (std::size_t k = 0; k < recs.size() && static_cast<double>(k) * 0.04 < t; ++k) {
        if (acts[k] <= t) v = recs[k].delta_torque_nm;
      }
      return v;
    };
    std::vector<double> breaks(acts);
    for (std::size_t k = 0; k < recs.size(); ++k) breaks.push_back(static_cast<double>(k) * 0.04);
    std::sort(breaks.begin(), breaks.end());
    double w = r.initial_speed_radps, from = 0.0, worst = 0.0;
    std::size_t b = 0;
    for (std::size_t k = 0; k < recs.size(); ++k) {
      const double tk = static_cast<double>(k) * 0.04;
      for (; b < breaks.size() && breaks[b] <= tk; ++b) {
        w += held(0.5 * (from + breaks[b])) * (breaks[b] - from) / jt;
        from = breaks[b];
      }
      const double expected = w + held(0.5 * (from + tk)) * (tk - from) / jt;
      worst = std::max(worst, std::abs(r.telemetry.ref_aligned_speed[k] - expected));
    }
    EXPECT_LT(worst, 1e-9) << k0;
    // And it differs from the reference without the change.
    const RunResult plain = run_offline(sine("suppressor", 10.0));
    double apart = 0.0;
    for (std::size_t k = 0; k < recs.size(); ++k) {
      apart = std::max(
          apart, std::abs(r.telemetry.ref_aligned_speed[k] - plain.telemetry.ref_aligned_speed[k]));
    }
    EXPECT_GT(apart, 1e-3) << k0;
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

namespace wtsim::sim {
namespace {

// A run read back from its telemetry (as a real-time run's is): the control records through the
// CSV codec, then the references and the deviations by recorded_run. The offline bench computed
// both in the loop: they must agree (the records to the CSV's printed precision).
TEST(RecordedRun, TelemetryReadBackGivesTheOfflineReferencesAndMetrics) {
  const config::Scenario s = config::load_scenario(
      kTable1, {"duration_s=30", "plant.delay.k0=3", "plant.delay.lambda=0.7"});
  const RunResult offline = run_offline(s);
  const std::string csv = telemetry_csv(offline.telemetry);
  std::vector<control::ControlRecord> back;
  std::size_t from = csv.find('\n') + 1;  // past the header
  while (from < csv.size()) {
    const std::size_t nl = csv.find('\n', from);
    std::string error;
    const auto rec = control::parse_control_record(csv.substr(from, nl - from), &error);
    ASSERT_TRUE(rec) << error;
    back.push_back(*rec);
    from = nl + 1;
  }
  ASSERT_EQ(back.size(), offline.telemetry.records.size());
  for (std::size_t k = 0; k < back.size(); k += 97) {
    const control::ControlRecord& a = offline.telemetry.records[k];
    EXPECT_NEAR(back[k].time_s, a.time_s, 1e-6);
    EXPECT_NEAR(back[k].speed_radps, a.speed_radps, 1e-9 * std::abs(a.speed_radps));
    EXPECT_EQ(back[k].flags, a.flags);
    EXPECT_EQ(back[k].fault, a.fault);
  }
  const RunResult rec = recorded_run(s, back);
  ASSERT_EQ(rec.telemetry.ref_aligned_speed.size(), offline.telemetry.ref_aligned_speed.size());
  for (std::size_t k = 0; k < back.size(); ++k) {
    // The wind reference depends on the records' times only (printed to the microsecond).
    EXPECT_NEAR(rec.telemetry.ref_speed[k], offline.telemetry.ref_speed[k],
                1e-9 * offline.telemetry.ref_speed[k])
        << k;
    EXPECT_NEAR(rec.telemetry.ref_aligned_speed[k], offline.telemetry.ref_aligned_speed[k],
                1e-9 * offline.telemetry.ref_aligned_speed[k])
        << k;
  }
  ASSERT_TRUE(rec.metrics.deviations && offline.metrics.deviations);
  EXPECT_NEAR(rec.metrics.deviations->acc_dev_rms, offline.metrics.deviations->acc_dev_rms,
              1e-6 * offline.metrics.deviations->acc_dev_rms);
  EXPECT_NEAR(rec.metrics.deviations->speed_dev_rms_radps,
              offline.metrics.deviations->speed_dev_rms_radps,
              1e-6 * offline.metrics.deviations->speed_dev_rms_radps);
  EXPECT_EQ(rec.metrics.feedback_held, offline.metrics.feedback_held);
  EXPECT_EQ(rec.metrics.limited_cycles, offline.metrics.limited_cycles);
}

TEST(RecordedRun, ParseControlRecordNamesTheBadColumn) {
  std::string error;
  EXPECT_FALSE(control::parse_control_record("0.04,8,100", &error));
  EXPECT_NE(error.find("13 columns"), std::string::npos) << error;
  EXPECT_FALSE(control::parse_control_record("0.04,8,abc,0,0,0,0,0,0,0,0,none,0", &error));
  EXPECT_NE(error.find("speed_radps"), std::string::npos) << error;
  EXPECT_FALSE(control::parse_control_record("0.04,8,1,0,0,0,0,0,0,0,300,none,0", &error));
  EXPECT_NE(error.find("flags"), std::string::npos) << error;
  EXPECT_FALSE(control::parse_control_record("0.04,8,1,0,0,0,0,0,0,0,4,melted,0", &error));
  EXPECT_NE(error.find("fault"), std::string::npos) << error;
  EXPECT_FALSE(control::parse_control_record("0.04,8,1,0,0,0,0,0,0,0,4,none,steep", &error));
  EXPECT_NE(error.find("column pitch_deg: a number, found 'steep'"), std::string::npos) << error;
  const auto ok =
      control::parse_control_record("0.04,8,1,0,0,0,0,0,0,0,4,overspeed,12.5,2", &error);
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->pitch_deg, 12.5);
  EXPECT_EQ(ok->fault, control::FaultCause::kOverspeed);
  EXPECT_EQ(ok->flags, 4);
}

// compensation.preview: wind on the Table 1 bench (CANopen, from rest), Kaimal class A at 8 m/s,
// 300 s (issue 24's acceptance): the suppressor follows the undelayed turbine, so its raw
// deviations fall below the bounds, from above 0.4 without preview; the run says it is held
// against the raw reference.
TEST(OfflineBench, PreviewFollowsTheUndelayedTurbine) {
  struct Case {
    double multiple, max_acc_rel, max_speed_radps;
  };
  for (const Case c : {Case{10.0, 0.04, 0.05}, Case{2.5, 0.06, 1e9}}) {
    SCOPED_TRACE(c.multiple);
    auto run = [&](const char* preview) {
      return run_offline(config::load_scenario(
          kTable1, {"compensation.multiple=" + std::to_string(c.multiple), "duration_s=300",
                    std::string("compensation.preview=") + preview}));
    };
    const RunResult none = run("none"), wind = run("wind");
    ASSERT_TRUE(none.metrics.stable());
    ASSERT_TRUE(wind.metrics.stable());
    EXPECT_EQ(none.metrics.reference, "aligned");
    EXPECT_EQ(wind.metrics.reference, "raw");
    EXPECT_EQ(wind.metrics.preview, "wind");
    EXPECT_GT(*dev(none).acc_dev_rms_rel_raw, 0.4);
    EXPECT_LE(*dev(wind).acc_dev_rms_rel_raw, c.max_acc_rel);
    EXPECT_LE(dev(wind).speed_dev_rms_radps_raw, c.max_speed_radps);
    EXPECT_LT(dev(wind).speed_dev_rms_radps_raw, 0.1 * dev(none).speed_dev_rms_radps_raw);
    // What preview gives up: the delayed turbine is no longer the one followed.
    EXPECT_GT(*dev(wind).acc_dev_rms_rel, *dev(wind).acc_dev_rms_rel_raw);
    // The generator's own controller (measured): its torque held over the delay costs accuracy,
    // and still far better than no preview.
    const RunResult measured = run_offline(config::load_scenario(
        kTable1, {"compensation.multiple=" + std::to_string(c.multiple), "duration_s=300",
                  "compensation.preview=wind", "can.generator_mode=measured"}));
    ASSERT_TRUE(measured.metrics.stable());
    EXPECT_LT(*dev(measured).acc_dev_rms_rel_raw, 0.25 * *dev(none).acc_dev_rms_rel_raw);
  }
}

// With the plant off the design (k0 off by one, J_s off by 10 %) preview does no worse than no
// preview on either raw deviation.
TEST(OfflineBench, PreviewNoWorseUnderPlantMismatch) {
  for (const char* multiple : {"2.5", "10"}) {
    for (const char* mismatch : {"plant.delay.k0=3", "plant.delay.k0=5", "plant.inertia_kgm2=0.648",
                                 "plant.inertia_kgm2=0.792"}) {
      SCOPED_TRACE(std::string(multiple) + " " + mismatch);
      auto run = [&](const char* preview) {
        return run_offline(config::load_scenario(
            kTable1, {std::string("compensation.multiple=") + multiple, "duration_s=300", mismatch,
                      std::string("compensation.preview=") + preview}));
      };
      const RunResult none = run("none"), wind = run("wind");
      ASSERT_TRUE(none.metrics.stable());
      ASSERT_TRUE(wind.metrics.stable());
      EXPECT_LE(*dev(wind).acc_dev_rms_rel_raw, *dev(none).acc_dev_rms_rel_raw);
      EXPECT_LE(dev(wind).speed_dev_rms_radps_raw, dev(none).speed_dev_rms_radps_raw);
    }
  }
}

// The self-tuning redesigns the loop on a mismatched plant (3, 0.7, 0.8 against the design's
// 4, 0.5, 0.72); the preview then predicts with the design in effect, and the raw deviation
// falls to that of a matched plant's bound, from several times it with the configured design.
TEST(OfflineBench, PreviewPredictsWithTheRedesignedLoop) {
  auto run = [&](const char* design) {
    return run_offline(config::load_scenario(
        kTable1, {"duration_s=300", "compensation.preview=wind",
                  std::string("compensation.design=") + design, "identification.excitation=prbs",
                  "identification.amplitude_nm=2", "identification.start_s=2",
                  "identification.duration_s=20", "plant.inertia_kgm2=0.8", "plant.delay.k0=3",
                  "plant.delay.lambda=0.7"}));
  };
  const RunResult configured = run("configured"), tracking = run("tracking");
  ASSERT_TRUE(configured.metrics.stable());
  ASSERT_TRUE(tracking.metrics.stable());
  ASSERT_TRUE(tracking.metrics.tuning);
  EXPECT_GE(tracking.metrics.tuning->redesigns, 1u);
  EXPECT_EQ(tracking.metrics.tuning->used.k0, 3);
  EXPECT_LE(*dev(tracking).acc_dev_rms_rel_raw, 0.04);
  EXPECT_GT(*dev(configured).acc_dev_rms_rel_raw, 2.0 * *dev(tracking).acc_dev_rms_rel_raw);
  // No bump in the previewed Delta T where the prediction switches to the new design (its
  // horizon one cycle shorter): the step into the cycle after the redesign is no larger than
  // the run's 99th percentile step.
  const auto& rec = tracking.telemetry.records;
  std::vector<double> steps;
  std::size_t switched = 0;
  for (std::size_t k = 1; k < rec.size(); ++k) {
    steps.push_back(std::abs(rec[k].delta_torque_nm - rec[k - 1].delta_torque_nm));
    if ((rec[k].flags & control::kRecordRedesigned) != 0 && switched == 0) switched = k;
  }
  ASSERT_GT(switched, 0u);
  ASSERT_LT(switched + 1, rec.size());
  const double at_switch =
      std::abs(rec[switched + 1].delta_torque_nm - rec[switched].delta_torque_nm);
  std::sort(steps.begin(), steps.end());
  EXPECT_LE(at_switch, steps[steps.size() * 99 / 100]);
}

}  // namespace
}  // namespace wtsim::sim
