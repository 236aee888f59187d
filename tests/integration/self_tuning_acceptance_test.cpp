// The self-tuning's offline acceptance on the Table 1 bench (config/scenarios/table1.yaml): the
// CANopen bus, Kaimal wind, 1 % of the feedback frames lost.
//
//   1. the plant (3, 0.7, 0.80) against the design (4, 0.5, 0.72): the batch estimate of 60 s of
//      normal operation, and of a 10 s window of a 2 N m PRBS (2 % of the drive's 100 N m rated
//      torque), find it (k0 = 3, lambda +- 0.02, J_s +- 1 %)
//   2. compensation.design identified on that PRBS: the aligned acceleration deviation within
//      1.2 times that of the design with the true values (J_t = 7.2 kept), same metrics window
//   3. tracking through a delay change (4, 0.5) -> (5, 0.2) at 150 s: the deviation in 10 s
//      windows back within 1.2 times that of the plant and design at (5, 0.2) throughout from a
//      window ending within 30 s of the change on; the command never steps by more than the rate
//      limit, nor at a redesign by more than its largest normal cycle-to-cycle change
//
// The figures are printed (and recorded as test properties).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "common.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/control/telemetry.hpp"
#include "wtsim/ident/identify.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim {
namespace {

using test::kTable1;

const std::vector<std::string> kBench = {"emulator.faults.drop_feedback_fraction=0.01"};
const std::vector<std::string> kMismatchedPlant = {"plant.inertia_kgm2=0.8", "plant.delay.k0=3",
                                                   "plant.delay.lambda=0.7"};
const std::vector<std::string> kPrbs = {"identification.excitation=prbs",
                                        "identification.amplitude_nm=2",
                                        "identification.duration_s=10"};

sim::RunResult run(std::vector<std::string> sets) {
  sets.insert(sets.begin(), kBench.begin(), kBench.end());
  const config::Scenario s = config::load_scenario(kTable1, sets);
  sim::RunResult r = sim::run_offline(s);
  EXPECT_EQ(r.metrics.outcome, sim::Outcome::kCompleted) << r.metrics.stop_reason;
  return r;
}

std::vector<std::string> operator+(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::string fmt(double v, int digits = 4) {
  std::ostringstream os;
  os << std::setprecision(digits) << v;
  return os.str();
}

void report(const std::string& key, const std::string& value) {
  std::cout << "[acceptance] " << key << ": " << value << "\n";
  ::testing::Test::RecordProperty(key, value);
}

void expect_table1_plant(const ident::Result& r, const std::string& what) {
  ASSERT_TRUE(r.ok()) << what << ": " << r.reason;
  const ident::Estimate& e = *r.estimate;
  EXPECT_EQ(e.k0, 3) << what;
  EXPECT_LE(std::abs(e.lambda - 0.7), 0.02) << what;
  EXPECT_LE(std::abs(e.inertia_kgm2 / 0.8 - 1.0), 0.01) << what;
  report(what, "k0 " + std::to_string(e.k0) + ", lambda " + fmt(e.lambda, 5) + " [" +
                   fmt(e.lambda_ci.low, 5) + ", " + fmt(e.lambda_ci.high, 5) + "], J_s " +
                   fmt(e.inertia_kgm2, 5) + " [" + fmt(e.inertia_ci.low, 5) + ", " +
                   fmt(e.inertia_ci.high, 5) + "] kg m^2, b " + fmt(e.viscous_friction_nms, 3) +
                   " N m s, " + std::to_string(e.cycles) + " rows");
}

TEST(SelfTuningAcceptance, BatchEstimateFindsTheMismatchedPlant) {
  // 60 s of normal operation, as `wtsim identify` reads the telemetry.
  const sim::RunResult normal = run(kMismatchedPlant + std::vector<std::string>{"duration_s=60"});
  std::vector<ident::CycleSample> samples;
  for (const control::ControlRecord& r : normal.telemetry.records) {
    samples.push_back(control::cycle_sample(r));
  }
  EXPECT_EQ(samples.size(), 1501u);  // t = 0 .. 60 s
  expect_table1_plant(ident::identify(samples), "batch, 60 s of normal operation");
  EXPECT_FALSE(normal.identification.has_value());

  // A 2 N m PRBS for 10 s: the run's identification of its window.
  const sim::RunResult prbs =
      run(kMismatchedPlant + kPrbs + std::vector<std::string>{"duration_s=30"});
  ASSERT_TRUE(prbs.identification.has_value());
  expect_table1_plant(*prbs.identification, "batch, the 10 s PRBS window");
  std::size_t excited = 0;
  for (const control::ControlRecord& r : prbs.telemetry.records) {
    excited += (r.flags & control::kRecordExcited) != 0 ? 1 : 0;
  }
  EXPECT_EQ(excited, 250u);
}

TEST(SelfTuningAcceptance, IdentifiedDesignDeviatesAsTheTrueOne) {
  const std::vector<std::string> common = {"duration_s=120", "metrics.settle_s=12"};
  const sim::RunResult identified = run(common + kMismatchedPlant + kPrbs +
                                        std::vector<std::string>{"compensation.design=identified"});
  // The design with the true values: J_s 0.8, M 9 (J_t = 7.2 kept), (3, 0.7); the plant follows.
  const sim::RunResult truth =
      run(common + std::vector<std::string>{"bench.inertia_kgm2=0.8", "compensation.multiple=9",
                                            "bench.delay.k0=3", "bench.delay.lambda=0.7"});
  ASSERT_TRUE(identified.metrics.deviations.has_value());
  ASSERT_TRUE(truth.metrics.deviations.has_value());
  EXPECT_EQ(identified.metrics.evaluated_cycles, truth.metrics.evaluated_cycles);
  EXPECT_GT(identified.metrics.evaluated_cycles, 2600);
  const double a = identified.metrics.deviations->acc_dev_rms;
  const double b = truth.metrics.deviations->acc_dev_rms;
  ASSERT_TRUE(identified.metrics.tuning.has_value());
  const sim::Tuning& t = *identified.metrics.tuning;
  EXPECT_EQ(t.mode, "identified");
  EXPECT_EQ(t.redesigns, 1u);
  ASSERT_EQ(t.redesigned_at_s.size(), 1u);
  EXPECT_NEAR(t.redesigned_at_s[0], 10.0, 1e-9);
  EXPECT_EQ(t.used.k0, 3);
  EXPECT_LE(std::abs(t.used.lambda - 0.7), 0.02);
  EXPECT_LE(std::abs(t.used.inertia_kgm2 / 0.8 - 1.0), 0.01);
  EXPECT_NEAR(t.used.multiple * t.used.inertia_kgm2, 7.2, 1e-9);
  report("identified design", "k0 " + std::to_string(t.used.k0) + ", lambda " +
                                  fmt(t.used.lambda, 5) + ", J_s " + fmt(t.used.inertia_kgm2, 5) +
                                  ", M " + fmt(t.used.multiple, 5) +
                                  ", at t = " + fmt(t.redesigned_at_s[0]) + " s");
  report("acc_dev_rms identified / true design",
         fmt(a) + " / " + fmt(b) + " rad/s^2 = " + fmt(a / b));
  EXPECT_LE(a, 1.2 * b);
}

struct Windowed {
  std::vector<double> t0, rms;
};

// The RMS of the aligned acceleration deviation in 10 s windows [t0, t0 + 10), t0 = from, from +
// 5, ... while the window fits the run.
Windowed windowed_deviation(const sim::Telemetry& tel, double from, double run_s) {
  Windowed w;
  for (double t0 = from; t0 + 10.0 <= run_s + 1e-9; t0 += 5.0) {
    double ss = 0.0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < tel.records.size(); ++i) {
      const double t = tel.records[i].time_s;
      if (t < t0 - 1e-9 || t >= t0 + 10.0 - 1e-9) continue;
      const double d = tel.records[i].accel_radps2 - tel.ref_aligned_accel[i];
      ss += d * d;
      ++n;
    }
    EXPECT_EQ(n, 250u) << "window at " << t0;
    w.t0.push_back(t0);
    w.rms.push_back(std::sqrt(ss / static_cast<double>(n)));
  }
  return w;
}

TEST(SelfTuningAcceptance, TrackingRecoversFromADelayChange) {
  const double run_s = 240.0, change_s = 150.0;
  const sim::RunResult tracking =
      run({"duration_s=240", "compensation.design=tracking", "plant.delay_change.at_s=150",
           "plant.delay_change.k0=5", "plant.delay_change.lambda=0.2"});
  const sim::RunResult matched =
      run({"duration_s=240", "bench.delay.k0=5", "bench.delay.lambda=0.2"});
  const sim::Telemetry& tel = tracking.telemetry;
  ASSERT_EQ(tel.records.size(), 6001u);  // t = 0 .. 240 s
  ASSERT_EQ(tel.ref_aligned_accel.size(), tel.records.size());
  ASSERT_EQ(matched.telemetry.records.size(), tel.records.size());

  const Windowed a = windowed_deviation(tel, change_s, run_s);
  const Windowed b = windowed_deviation(matched.telemetry, change_s, run_s);
  ASSERT_EQ(a.rms.size(), b.rms.size());
  ASSERT_FALSE(a.rms.empty());
  std::vector<double> ratio(a.rms.size());
  std::string ratios;
  for (std::size_t i = 0; i < ratio.size(); ++i) {
    ratio[i] = a.rms[i] / b.rms[i];
    ratios += (i ? ", " : "") + fmt(a.t0[i]) + ": " + fmt(ratio[i], 3);
  }
  // The first window from which every later one is within 1.2.
  std::size_t from = ratio.size();
  while (from > 0 && ratio[from - 1] <= 1.2) --from;
  ASSERT_LT(from, ratio.size()) << ratios;
  const double recovered_t0 = a.t0[from];
  EXPECT_LE(recovered_t0, change_s + 20.0 + 1e-9) << ratios;
  report("windowed deviation ratios (t0: tracking / matched)", ratios);
  report("recovered: windows from t0", fmt(recovered_t0) + " s (window end " +
                                           fmt(recovered_t0 + 10.0 - change_s) +
                                           " s after the change)");

  // The command: never a step beyond the rate limit, and none at a redesign beyond the largest
  // normal cycle-to-cycle change.
  const config::Scenario sc = config::load_scenario(kTable1, {"duration_s=240"});
  const double rate_step =
      sc.controller.protection.torque_rate_limit_nmps * sc.controller.design.period_s;
  double max_step = 0.0, max_redesign_step = 0.0;
  std::size_t redesign_cycles = 0;
  std::string at;
  for (std::size_t k = 1; k < tel.records.size(); ++k) {
    const double step = std::abs(tel.records[k].command_nm - tel.records[k - 1].command_nm);
    EXPECT_LE(step, rate_step + 1e-9) << "cycle " << k;
    if ((tel.records[k].flags & control::kRecordRedesigned) != 0) {
      ++redesign_cycles;
      max_redesign_step = std::max(max_redesign_step, step);
      at += (at.empty() ? "" : ", ") + fmt(tel.records[k].time_s) + " s (step " + fmt(step, 3) +
            " N m)";
    } else {
      max_step = std::max(max_step, step);
    }
  }
  ASSERT_TRUE(tracking.metrics.tuning.has_value());
  const sim::Tuning& t = *tracking.metrics.tuning;
  EXPECT_EQ(redesign_cycles, t.redesigns);
  ASSERT_GE(t.redesigns, 1u);
  // A redesign after the change, to the new plant.
  ASSERT_FALSE(t.redesigned_at_s.empty());
  EXPECT_GT(t.redesigned_at_s.back(), change_s);
  EXPECT_EQ(t.used.k0, 5);
  EXPECT_LE(std::abs(t.used.lambda - 0.2), 0.05);
  EXPECT_LE(max_redesign_step, max_step);
  report("command steps", "largest normal " + fmt(max_step, 3) + " N m, at the redesigns " +
                              fmt(max_redesign_step, 3) + " N m, rate limit " + fmt(rate_step, 3) +
                              " N m");
  report("redesigns", std::to_string(t.redesigns) + ": " + at);
  report("design in effect at the end",
         "k0 " + std::to_string(t.used.k0) + ", lambda " + fmt(t.used.lambda, 5) + ", J_s " +
             fmt(t.used.inertia_kgm2, 5) + ", M " + fmt(t.used.multiple, 5));
  if (t.estimate) {
    report("recursive estimate at the end",
           "k0 " + std::to_string(t.estimate->k0) + ", lambda " + fmt(t.estimate->lambda, 5) +
               " +- " + fmt(t.estimate->lambda_half_width, 3) + ", J_s " +
               fmt(t.estimate->inertia_kgm2, 5) + " +- " + fmt(t.estimate->inertia_half_width, 3));
  }
}

}  // namespace
}  // namespace wtsim
