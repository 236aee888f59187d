// The identification's outputs: the estimate's JSON (the keys, refused / reason when
// refused), the bench fragment (a scenario's ranges: lambda not negative, friction not negative)
// and the files of an identification run; the span of records a window's estimate takes.
#include "wtsim/sim/identification.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

namespace wtsim::sim {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

ident::Estimate estimate() {
  ident::Estimate e;
  e.k0 = 3;
  e.lambda = 0.7;
  e.inertia_kgm2 = 0.8;
  e.viscous_friction_nms = 0.002;
  e.lambda_ci = {0.69, 0.71};
  e.inertia_ci = {0.79, 0.81};
  e.friction_ci = {0.001, 0.003};
  e.k0_margin = std::numeric_limits<double>::infinity();
  e.k0_next = 4;
  e.cycles = 1400;
  e.period_s = 0.04;
  e.rms_by_k0 = {0.5, 0.1, 0.01, 0.2};
  return e;
}

TEST(IdentificationOutput, TheEstimatesJson) {
  ident::Result r;
  r.estimate = estimate();
  r.excluded.gaps = 7;
  const nlohmann::json j = identify_json(r, "run.csv", 0, 0.1, "ols");
  for (const char* k : {"k0", "lambda", "inertia_kgm2", "viscous_friction_nms", "lambda_ci",
                        "inertia_ci", "friction_ci", "k0_margin", "residual_rms", "cycles"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_EQ(j["run"], "run.csv");
  EXPECT_TRUE(j["k0_margin"].is_null());  // not finite
  EXPECT_EQ(j["residual_rms_by_k0"]["2"].get<double>(), 0.01);
  EXPECT_EQ(j["covariance"], "ols");
  EXPECT_EQ(j["torque_quantum_nm"].get<double>(), 0.1);
  EXPECT_EQ(j["excluded"]["gaps"].get<int>(), 7);
  EXPECT_TRUE(j["determined"].get<bool>());
  EXPECT_FALSE(j.contains("refused"));

  ident::Result refused;
  refused.refusal = ident::Refusal::kTooShort;
  refused.reason = "151 cycles; at least 210 needed";
  const nlohmann::json k = identify_json(refused, "short.csv", 1, 0.0, "newey-west");
  EXPECT_FALSE(k.contains("k0"));
  EXPECT_FALSE(k["determined"].get<bool>());
  EXPECT_EQ(k["refused"], "too_short");
  EXPECT_EQ(k["reason"], refused.reason);
}

TEST(IdentificationOutput, TheFragmentIsAScenarios) {
  ident::Estimate e = estimate();
  e.lambda = -0.03;  // ident answers in [-0.05, 0.95); the scenario takes [0, 1)
  e.viscous_friction_nms = -0.001;
  const std::string text = bench_fragment_yaml(e, "run.csv");
  EXPECT_THAT(text, HasSubstr("# The bench as identified by wtsim identify from run.csv"));
  EXPECT_THAT(text, HasSubstr("(written as 0: friction is not negative)"));
  EXPECT_THAT(text, HasSubstr("# As options: --set bench.delay.k0=3 --set bench.delay.lambda="));
  const YAML::Node y = YAML::Load(text);
  EXPECT_EQ(y["bench"]["delay"]["k0"].as<int>(), 3);
  EXPECT_EQ(y["bench"]["delay"]["lambda"].as<double>(), 0.0);
  EXPECT_EQ(y["bench"]["viscous_friction_nms"].as<double>(), 0.0);
  EXPECT_DOUBLE_EQ(y["bench"]["inertia_kgm2"].as<double>(), 0.8);
}

TEST(IdentificationOutput, TheFilesOfARun) {
  const fs::path dir =
      fs::temp_directory_path() / ("wtsim-ident-out-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  ident::Result ok;
  ok.estimate = estimate();
  write_identification(ok, "run", 1, (dir / "a.json").string(), (dir / "a.yaml").string());
  EXPECT_TRUE(fs::exists(dir / "a.json"));
  EXPECT_TRUE(fs::exists(dir / "a.yaml"));
  std::ifstream in(dir / "a.json");
  EXPECT_EQ(nlohmann::json::parse(in)["covariance"], "newey-west");
  ident::Result refused;
  refused.refusal = ident::Refusal::kGaps;
  write_identification(refused, "run", 1, (dir / "b.json").string(), (dir / "b.yaml").string());
  EXPECT_TRUE(fs::exists(dir / "b.json"));
  EXPECT_FALSE(fs::exists(dir / "b.yaml"));  // no fragment for an estimate refused
  fs::remove_all(dir);
}

TEST(IdentificationOutput, TheSpanOfAWindow) {
  control::ControllerConfig cc;
  cc.design.period_s = 0.04;
  cc.tuning.k0_max = 8;
  cc.excitation.start_s = 10.0;
  cc.excitation.duration_s = 60.0;
  const IdentificationSpan s = identification_span(cc);
  EXPECT_NEAR(s.from_s, 10.0 - 10 * 0.04, 1e-12);
  EXPECT_NEAR(s.to_s, 70.0, 1e-12);
  EXPECT_TRUE(s.holds(9.6));
  EXPECT_TRUE(s.holds(69.96));
  EXPECT_FALSE(s.holds(9.56));
  EXPECT_FALSE(s.holds(70.0));
  cc.excitation.max_duration_s = 90.0;  // extendable: to its latest end
  EXPECT_NEAR(identification_span(cc).to_s, 100.0, 1e-12);
}

}  // namespace
}  // namespace wtsim::sim
