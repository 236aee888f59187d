// NREL's 5-MW turbine with its baseline controller on the Table 1 bench (CANopen, the emulated
// drives): its steady states against OpenFAST's, and region 3 under turbulence.
#include <gtest/gtest.h>

#include <gmock/gmock.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "common.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/config/yaml_reader.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim::sim {
namespace {

using test::kSource;
using ::testing::HasSubstr;
const std::string kNrel = kSource + "/config/scenarios/nrel-5mw.yaml";

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The NREL 5-MW turbine file with the project's DISCON test controller (its law:
// support/discon_test_controller.cpp) tuned as the baseline's, written to the test's directory;
// extra: more lines for the controller's input file.
std::string discon_turbine(const std::string& name, const std::string& extra = "") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(::testing::TempDir()) / name;
  fs::create_directories(dir);
  std::ofstream(dir / "discon.in") << "k 2.332287\nrated_torque 43093.6\nref_speed 122.9096\n"
                                   << "kp 0.01882681\nki 0.008068634\nkk 0.1099965\n"
                                   << extra;
  std::string yaml = slurp(kSource + "/config/turbines/nrel-5mw.yaml");
  yaml = std::regex_replace(yaml, std::regex("nrel-5mw/Cp_Ct_Cq"),
                            kSource + "/config/turbines/nrel-5mw/Cp_Ct_Cq");
  yaml += "controller:\n  type: discon\n  library: " + std::string(WTSIM_DISCON_TEST_LIB) +
          "\n  infile: " + (dir / "discon.in").string() + "\n";
  std::ofstream(dir / "turbine.yaml") << yaml;
  return (dir / "turbine.yaml").string();
}

config::Scenario scenario(std::vector<std::string> sets) {
  return config::load_scenario(kNrel, sets);
}

// The mean of the last n records' field.
template <typename F>
double tail_mean(const RunResult& r, std::size_t n, F f) {
  const auto& rec = r.telemetry.records;
  double s = 0.0;
  for (std::size_t i = rec.size() - n; i < rec.size(); ++i) s += f(rec[i]);
  return s / static_cast<double>(n);
}

TEST(TurbineEnvelope, BenchSteadyStatesAgainstOpenFast) {
  // Steady wind, the bench's own run (CANopen, from rest): its last 10 s against OpenFAST's
  // steady states with the same controller. Rotor speed +-1 %, pitch +-1 deg, electrical power
  // (0.944 T_g w_g, at the turbine's scale) +-3 % below rated, +-1 % above.
  struct Point {
    double wind, rpm, pitch, kw, power_tol;
  };
  const std::vector<Point> points = {Point{8.0, 9.00, 0.0, 1681.0, 0.03},
                                     Point{14.0, 12.1, 8.13, 5000.0, 0.01},
                                     Point{25.0, 12.1, 23.05, 5000.0, 0.01}};
  // The turbine file publishes the same, for the figures.
  const auto& published = scenario({}).turbine.published;
  ASSERT_EQ(published.size(), points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ(published[i].wind_mps, points[i].wind);
    EXPECT_EQ(published[i].rotor_rpm, points[i].rpm);
    EXPECT_EQ(published[i].pitch_deg, points[i].pitch);
    EXPECT_EQ(published[i].power_kw, points[i].kw);
  }
  for (const Point& p : points) {
    const RunResult r = run_offline(scenario(
        {"wind.type=constant", "duration_s=120", "wind.mean_mps=" + std::to_string(p.wind)}));
    ASSERT_TRUE(r.metrics.stable()) << p.wind << " m/s: " << r.metrics.stop_reason;
    const std::size_t n = 250;  // 10 s
    const double w = tail_mean(r, n, [](const auto& c) { return c.speed_radps; });
    const double rpm = w / 97.0 * 60.0 / (2.0 * std::numbers::pi);
    const double pitch = tail_mean(r, n, [](const auto& c) { return c.pitch_deg; });
    const double kw = tail_mean(r, n, [](const auto& c) {
      return 0.944 * c.generator_torque_nm * 500.0 * c.speed_radps / 1000.0;
    });
    EXPECT_NEAR(rpm, p.rpm, 0.01 * p.rpm) << p.wind << " m/s";
    EXPECT_NEAR(pitch, p.pitch, 1.0) << p.wind << " m/s";
    EXPECT_NEAR(kw, p.kw, p.power_tol * p.kw) << p.wind << " m/s";
    // The run's metrics give the same means over their window (the power curve's points): the
    // run after its settle_s of 5 s.
    ASSERT_TRUE(r.metrics.turbine);
    const TurbineMeans& tm = *r.metrics.turbine;
    const auto m = static_cast<std::size_t>(r.metrics.evaluated_cycles);
    ASSERT_NEAR(static_cast<double>(m), 115.0 / 0.04, 2.0);
    const double m_rpm = tail_mean(r, m, [](const auto& c) { return c.speed_radps; }) / 97.0 *
                         60.0 / (2.0 * std::numbers::pi);
    EXPECT_NEAR(tm.wind_mps, p.wind, 1e-9);
    EXPECT_NEAR(tm.rotor_rpm, m_rpm, 1e-9 * m_rpm);
    EXPECT_NEAR(tm.pitch_deg, tail_mean(r, m, [](const auto& c) { return c.pitch_deg; }), 1e-9);
    const double m_kw = tail_mean(r, m, [](const auto& c) {
      return 0.944 * c.generator_torque_nm * 500.0 * c.speed_radps / 1000.0;
    });
    EXPECT_NEAR(tm.power_kw, m_kw, 1e-9 * m_kw);
  }
}

TEST(TurbineEnvelope, RegionThreeUnderTurbulenceSuppressorFarBelowCorrector) {
  // 18 m/s, Kaimal class B, at the turbine's own multiple: the pitch works all run (region 3),
  // no trip, and the suppressor's aligned deviation is at least 20x below the corrector's.
  auto run = [](const std::string& strategy) {
    return run_offline(scenario({"duration_s=300", "compensation.strategy=" + strategy}));
  };
  const RunResult sup = run("suppressor"), cor = run("corrector");
  ASSERT_TRUE(sup.metrics.stable()) << sup.metrics.stop_reason;
  ASSERT_TRUE(cor.metrics.stable()) << cor.metrics.stop_reason;
  // Region 3 most of the time: the pitch past region 3's 1 deg (the gusts' lulls, down to
  // 12 m/s, reach region 2 1/2).
  std::size_t pitched = 0;
  double mean_pitch = 0.0;
  for (const auto& c : sup.telemetry.records) {
    pitched += c.pitch_deg > 1.0 ? 1 : 0;
    mean_pitch += c.pitch_deg;
  }
  const auto n = static_cast<double>(sup.telemetry.records.size());
  EXPECT_GT(static_cast<double>(pitched) / n, 0.9);
  EXPECT_GT(mean_pitch / n, 8.0);
  const double ratio = cor.metrics.deviations->acc_dev_rms / sup.metrics.deviations->acc_dev_rms;
  RecordProperty("corrector_over_suppressor", std::to_string(ratio));
  EXPECT_GE(ratio, 20.0);
}

TEST(TurbineEnvelope, DisconControllerRunsRegionThree) {
  // The same region-3 run with the turbine's controller in a DISCON library: completed, the
  // pitch at work, and the suppressor still far below the corrector.
  const std::string turbine = discon_turbine("discon_region3");
  auto run = [&](const std::string& strategy) {
    return run_offline(
        scenario({"duration_s=200", "turbine=" + turbine, "compensation.strategy=" + strategy}));
  };
  const RunResult sup = run("suppressor"), cor = run("corrector");
  ASSERT_TRUE(sup.metrics.stable()) << sup.metrics.stop_reason;
  ASSERT_TRUE(cor.metrics.stable()) << cor.metrics.stop_reason;
  double mean_pitch = 0.0;
  for (const auto& c : sup.telemetry.records) mean_pitch += c.pitch_deg;
  mean_pitch /= static_cast<double>(sup.telemetry.records.size());
  EXPECT_GT(mean_pitch, 5.0);
  const double ratio = cor.metrics.deviations->acc_dev_rms / sup.metrics.deviations->acc_dev_rms;
  RecordProperty("discon_corrector_over_suppressor", std::to_string(ratio));
  EXPECT_GE(ratio, 20.0);
}

TEST(TurbineEnvelope, DisconFailureDuringTheRunStopsItWithTheMessage) {
  const std::string turbine = discon_turbine("discon_fails", "fail_after 30\n");
  const RunResult r = run_offline(scenario({"duration_s=60", "turbine=" + turbine}));
  EXPECT_FALSE(r.metrics.stable());
  EXPECT_EQ(r.metrics.fault, control::FaultCause::kTurbineController);
  EXPECT_NEAR(r.metrics.fault_at_s, 30.0, 0.05);
  EXPECT_THAT(r.metrics.stop_reason, HasSubstr("told to fail from t = 30 s"));
}

TEST(TurbineEnvelope, DisconFailureAtInitialisationIsRefused) {
  const std::string turbine = discon_turbine("discon_init", "fail_init 1\n");
  try {
    run_offline(scenario({"turbine=" + turbine}));
    FAIL() << "ran with a controller that failed at initialisation";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("fail at initialisation"));
  }
}

TEST(TurbineEnvelope, BadControllerAndInertiaInputNamesTheKey) {
  auto error = [](const std::vector<std::string>& sets, const std::string& file = kNrel) {
    try {
      config::load_scenario(file, sets);
    } catch (const config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // A multiple that contradicts the turbine's inertia: both values.
  const std::string m = error({"compensation.multiple=10"});
  EXPECT_THAT(m, HasSubstr("compensation.multiple"));
  EXPECT_THAT(m, HasSubstr("J_t = 7.2"));
  EXPECT_THAT(m, HasSubstr("J_t = 9.289"));
  EXPECT_EQ(error({"compensation.multiple=12.95"}), "no error");  // within 1 % of 12.90
  // multiple: turbine on a turbine that gives no inertia.
  EXPECT_THAT(error({"compensation.multiple=turbine"}, test::kTable1),
              HasSubstr("this turbine gives none"));
  // A DISCON library or input file that is not there.
  const std::string turbine = discon_turbine("discon_paths");
  std::string yaml = slurp(turbine);
  const std::string missing = turbine + ".missing.yaml";
  std::ofstream(missing) << std::regex_replace(yaml, std::regex("library: .*"),
                                               "library: /nonexistent/libdiscon.so");
  const std::string e = error({"turbine=" + missing});
  EXPECT_THAT(e, HasSubstr("controller.library"));
  EXPECT_THAT(e, HasSubstr("/nonexistent/libdiscon.so: no such file"));
}

}  // namespace
}  // namespace wtsim::sim
