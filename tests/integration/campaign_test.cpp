#include "wtsim/campaign/campaign.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "../support/process.hpp"
#include "wtsim/config/yaml_reader.hpp"

namespace wtsim::campaign {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

class CampaignTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("wtsim-campaign-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  std::string campaign_file() {
    return write("c.yaml", "name: small\nbase: " + std::string(WTSIM_SOURCE_DIR) +
                               "/config/scenarios/table1.yaml\n"
                               "groups:\n"
                               "  - name: m\n"
                               "    set: {duration_s: 20}\n"
                               "    matrix:\n"
                               "      compensation.strategy: [corrector, suppressor]\n"
                               "      compensation.multiple: [2.5, 5, 10]\n"
                               "      wind: [{type: kaimal, seed: 1}, {type: constant}]\n"
                               "runs:\n"
                               "  - name: single\n"
                               "    set: {duration_s: 10, compensation.strategy: none}\n");
  }
  Options opts(const std::string& out) {
    Options o;
    o.out_dir = (dir_ / out).string();
    o.plots = false;
    o.progress = false;
    o.jobs = 2;
    return o;
  }
  static std::set<std::string> completed(const fs::path& out) {
    std::set<std::string> ids;
    if (!fs::exists(out / "runs")) return ids;
    for (const auto& e : fs::directory_iterator(out / "runs")) {
      if (fs::exists(e.path() / "result.json")) ids.insert(e.path().filename().string());
    }
    return ids;
  }
  fs::path dir_;
};

TEST_F(CampaignTest, MatrixExpansion) {
  const Campaign c = load_campaign(campaign_file());
  ASSERT_EQ(c.runs.size(), 2u * 3u * 2u + 1u);
  EXPECT_EQ(c.runs[0].id, "m__strategy=corrector__multiple=2.5__wind=_0");
  EXPECT_EQ(c.runs[1].id, "m__strategy=corrector__multiple=2.5__wind=_1");
  EXPECT_EQ(c.runs[11].id, "m__strategy=suppressor__multiple=10__wind=_1");
  EXPECT_EQ(c.runs[12].id, "single");
  EXPECT_EQ(c.runs[11].scenario.controller.strategy, control::StrategyKind::kSuppressor);
  EXPECT_EQ(c.runs[11].scenario.controller.design.multiple, 10.0);
  EXPECT_EQ(c.runs[11].scenario.wind.kind, model::WindConfig::Kind::kConstant);
  EXPECT_EQ(c.runs[10].scenario.wind.kind, model::WindConfig::Kind::kKaimal);
  EXPECT_EQ(c.runs[12].scenario.duration_s, 10.0);
  std::set<std::string> fps;
  for (const campaign::Run& r : c.runs) fps.insert(r.fingerprint);
  EXPECT_EQ(fps.size(), c.runs.size());
}

TEST_F(CampaignTest, ResumeSkipsFinishedRunsOnly) {
  const Campaign c = load_campaign(campaign_file());
  std::atomic<bool> stop{true};  // stopped before any run: nothing done, flagged
  Outcome o = run_campaign(c, opts("out"), stop);
  EXPECT_TRUE(o.interrupted);
  EXPECT_EQ(o.completed, 0u);
  stop = false;
  o = run_campaign(c, opts("out"), stop);
  EXPECT_EQ(o.completed, c.runs.size());
  // An interrupted run leaves no result.json (and maybe a temporary file): it alone is redone.
  const fs::path victim = dir_ / "out/runs" / c.runs[3].id;
  const auto before = fs::last_write_time(dir_ / "out/runs" / c.runs[4].id / "result.json");
  fs::remove(victim / "result.json");
  std::ofstream(victim / ".result.json.tmp.abc123") << "{partial";
  o = run_campaign(c, opts("out"), stop);
  EXPECT_EQ(o.completed, 1u);
  EXPECT_EQ(o.skipped, c.runs.size() - 1);
  EXPECT_EQ(fs::last_write_time(dir_ / "out/runs" / c.runs[4].id / "result.json"), before);
  const auto summary = nlohmann::json::parse(std::ifstream(dir_ / "out/summary.json"));
  EXPECT_EQ(summary["runs"].size(), c.runs.size());
}

TEST_F(CampaignTest, ShardUnionEqualsFullCampaign) {
  const Campaign c = load_campaign(campaign_file());
  std::atomic<bool> stop{false};
  run_campaign(c, opts("full"), stop);
  std::set<std::string> uni;
  std::size_t total = 0;
  for (int i = 1; i <= 3; ++i) {
    Options o = opts("shard" + std::to_string(i));
    o.shard_index = i;
    o.shard_count = 3;
    const Outcome oc = run_campaign(c, o, stop);
    const auto ids = completed(o.out_dir);
    EXPECT_EQ(ids.size(), oc.completed);
    total += ids.size();
    uni.insert(ids.begin(), ids.end());
    for (const auto& id : ids) {  // the same numbers as in the full campaign
      const auto a =
          nlohmann::json::parse(std::ifstream(fs::path(o.out_dir) / "runs" / id / "result.json"));
      const auto b = nlohmann::json::parse(std::ifstream(dir_ / "full/runs" / id / "result.json"));
      EXPECT_EQ(a["metrics"], b["metrics"]) << id;
    }
  }
  EXPECT_EQ(total, c.runs.size());  // disjoint
  EXPECT_EQ(uni, completed(dir_ / "full"));
  // Shards written into one directory add up to the full summary.
  for (int i = 1; i <= 2; ++i) {
    Options o = opts("joint");
    o.shard_index = i;
    o.shard_count = 2;
    run_campaign(c, o, stop);
  }
  const auto joint = nlohmann::json::parse(std::ifstream(dir_ / "joint/summary.json"));
  EXPECT_EQ(joint["runs"].size(), c.runs.size());
}

TEST_F(CampaignTest, ShardSpecParsing) {
  EXPECT_EQ(parse_shard("2/4"), (std::pair<int, int>{2, 4}));
  for (const char* bad : {"0/4", "5/4", "1", "a/b", "1/0", "1/2x"}) {
    EXPECT_THROW(parse_shard(bad), std::invalid_argument) << bad;
  }
  EXPECT_EQ(shard(7, 2, 3), (std::vector<std::size_t>{1, 4}));
}

TEST_F(CampaignTest, MalformedFileNamesLineAndKeyAndWritesNothing) {
  const std::string bad =
      write("bad.yaml", "name: bad\nbase: " + std::string(WTSIM_SOURCE_DIR) +
                            "/config/scenarios/table1.yaml\ngroups:\n  - name: g\n    matrix:\n"
                            "      compensation.multiple: [2.5, 0.5]\n");
  try {
    load_campaign(bad);
    FAIL() << "accepted M = 0.5";
  } catch (const config::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.yaml:6:36: key 'compensation.multiple': found '0.5'"));
  }
  const std::string typo =
      write("typo.yaml", "name: t\nbase: nowhere.yaml\ngroups: []\nmatirx: {}\n");
  try {
    load_campaign(typo);
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("typo.yaml:4:1: unknown key 'matirx'"));
  }
  const auto out = dir_ / "never";
  const auto r = test::run_process({WTSIM_BIN, "campaign", bad, "--out", out.string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("bad.yaml:6:36"));
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CampaignTest, CliWritesReportSummaryAndResumes) {
  const std::string c = campaign_file();
  const auto out = dir_ / "cli";
  auto r = test::run_process({WTSIM_BIN, "campaign", c, "--out", out.string(), "--no-plots"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("[13/13]"));
  EXPECT_THAT(r.err, HasSubstr("left)"));
  for (const char* f : {"summary.csv", "summary.json", "report.md"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  const std::string report = test::slurp(out / "report.md");
  EXPECT_THAT(report, HasSubstr("Corrector over suppressor"));
  // Without tuning, the paper's columns alone.
  EXPECT_THAT(report, HasSubstr("| run | strategy | M | delay (k0, λ0) | controller |"));
  EXPECT_THAT(report, Not(HasSubstr("identified (k0")));
  EXPECT_THAT(report, Not(HasSubstr("Design against the plant")));
  const std::string csv = test::slurp(out / "summary.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "id,group,strategy,multiple,k0,lambda,input,duration_s,stable,diverged_at_s,outcome,"
            "fault,fault_at_s,acc_dev_rms_rel,acc_dev_rms_rel_raw,acc_dev_rms,acc_dev_peak,"
            "acc_dev_rms_raw,acc_dev_peak_raw,ref_acc_rms,speed_dev_rms_radps,speed_dev_peak_radps,"
            "speed_dev_rms_radps_raw,speed_dev_peak_radps_raw,hf_speed_fluct_rms_radps,"
            "ref_hf_speed_fluct_rms_radps,ref_hf_speed_fluct_rms_radps_raw,hf_speed_dev_rms_radps,"
            "hf_speed_dev_rms_radps_raw,wall_s");
  r = test::run_process({WTSIM_BIN, "campaign", c, "--out", out.string(), "--no-plots"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("0 run now, 13 already complete"));
}

// The fault campaign: each run behaves as its expect says, and the behaviour is checked here
// once more against what the protection documents, from the telemetry and independent figures.
TEST_F(CampaignTest, FaultCampaignBehavesAsItDocuments) {
  const std::string file = std::string(WTSIM_SOURCE_DIR) + "/config/campaigns/faults.yaml";
  const auto out = dir_ / "faults";
  const auto r =
      test::run_process({WTSIM_BIN, "campaign", file, "--out", out.string(), "--no-plots"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string report = test::slurp(out / "report.md");
  EXPECT_THAT(report, HasSubstr("## Protective behaviour"));
  EXPECT_THAT(report, Not(HasSubstr("**NO**")));

  const Campaign c = load_campaign(file);
  const double T = 0.04;
  std::map<std::string, nlohmann::json> m;
  for (const campaign::Run& run : c.runs) {
    std::ifstream in(out / "runs" / run.id / "result.json");
    const auto j = nlohmann::json::parse(in);
    std::string why;
    EXPECT_TRUE(meets(run.expect, j["metrics"], &why)) << run.id << ": " << why;
    m[run.id] = j["metrics"];

    // Every run: held cycles use the previous cycle's speed; a tripped run's last commands are
    // the linear ramp from the torque before its trip to zero (0.2 s, five cycles), the last
    // with the drive disabled; nothing non-finite is ever commanded.
    std::ifstream tel(out / "runs" / run.id / "telemetry.csv");
    std::string line;
    std::getline(tel, line);
    std::vector<std::vector<std::string>> rows;
    while (std::getline(tel, line)) {
      std::vector<std::string> f;
      std::stringstream ss(line);
      for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
      rows.push_back(f);
    }
    ASSERT_FALSE(rows.empty()) << run.id;
    // Columns: time 0, speed 2, drive 8, flags 10, fault 11.
    for (std::size_t k = 1; k < rows.size(); ++k) {
      ASSERT_TRUE(std::isfinite(std::stod(rows[k][8]))) << run.id << " " << k;
      if (std::stoi(rows[k][10]) & 1) {
        ASSERT_EQ(rows[k][2], rows[k - 1][2]) << run.id << " " << k;
      }
    }
    if (j["metrics"]["outcome"] == "tripped") {
      const std::size_t n = rows.size();
      ASSERT_GE(n, 6u);
      const double d0 = std::stod(rows[n - 6][8]);
      for (int i = 1; i <= 5; ++i) {
        EXPECT_NEAR(std::stod(rows[n - 6 + i][8]), d0 * (1.0 - i * T / 0.2), 1e-6)
            << run.id << " ramp step " << i;
        EXPECT_EQ(rows[n - 6 + i][11], j["metrics"]["fault"].get<std::string>()) << run.id;
      }
    }
  }
  // The trip times the configuration implies: the 25th missing feedback of a burst starting at
  // 20 s; a frozen sensor needs 25 unchanged readings after its freeze.
  EXPECT_NEAR(m["burst-30"]["fault_at_s"].get<double>(), 20.0 + 24 * T, 1e-9);
  EXPECT_GE(m["frozen-sensor"]["fault_at_s"].get<double>(), 20.0 + 25 * T - 1e-9);
  // Bursts at 20, 25, ... 55 s, and the first cycle of the one at 60 s, the run's last.
  EXPECT_EQ(m["burst-10"]["counters"]["feedback_held"].get<int>(), 10 * 8 + 1);
  // Random losses: held cycles near the fraction of 1501 cycles (binomial, 4 sigma).
  EXPECT_NEAR(m["feedback-loss-10pct"]["counters"]["feedback_held"].get<double>(), 150.1,
              4 * std::sqrt(1501 * 0.1 * 0.9));
  // Corrupted frames are rejected (the master: a TPDO of the wrong length, an identifier none
  // of its nodes use), never acted on, and cost held cycles (a TPDO corrupted or destroyed).
  for (const char* id : {"corrupted-frames", "corrupted-frames-10pct"}) {
    const auto& cf = m[id]["counters"];
    EXPECT_GT(cf["frames_corrupted"].get<int>(), 0) << id;
    EXPECT_GT(cf["frames_rejected"].get<int>(), 0) << id;
    EXPECT_LE(cf["frames_rejected"].get<int>(), cf["frames_corrupted"].get<int>()) << id;
    EXPECT_GT(cf["feedback_held"].get<int>(), 0) << id;
    EXPECT_LE(cf["feedback_held"].get<int>(), cf["frames_corrupted"].get<int>()) << id;
  }
  // 10 %: about a tenth of the drives' frames (three per cycle and the heartbeats) up to the
  // trip; the run lasted long enough for a few hundred.
  EXPECT_GT(m["corrupted-frames-10pct"]["counters"]["frames_corrupted"].get<int>(), 200);
  // The unstable loop rides its limits before it trips.
  EXPECT_GE(m["unstable-loop"]["counters"]["limited_cycles"].get<int>(), 25);
  // Mismatch does not cost stability, and the deviation stays within a few times the matched
  // baseline's (a shorter delay may even do slightly better against its own reference).
  const double base = m["baseline"]["acc_dev_rms_rel"];
  for (const char* id :
       {"delay-cycles-mismatch__k0=3", "delay-cycles-mismatch__k0=5",
        "delay-fraction-mismatch__lambda=0.3", "delay-fraction-mismatch__lambda=0.7",
        "inertia-mismatch__inertia_kgm2=0.648", "inertia-mismatch__inertia_kgm2=0.792"}) {
    EXPECT_LT(m[id]["acc_dev_rms_rel"].get<double>(), 3.0 * base) << id;
  }
}

// A small identification campaign (config/campaigns/identification.yaml's shape): two plants
// (k0 3 and 5, lambda0 0.3, J_s 0.8) under the design (4, 0.5, 0.72) configured, identified and
// tracking, and the matched design. The report and the summary carry the plant, the design and
// what was identified, and the identified plant is the one the file sets.
TEST_F(CampaignTest, IdentificationCampaignReportsTheIdentifiedPlant) {
  const std::string common =
      "      duration_s: 25\n"
      "      metrics.settle_s: 12\n"
      "      emulator.faults.drop_feedback_fraction: 0.01\n"
      "      plant.inertia_kgm2: 0.8\n"
      "      identification: {excitation: prbs, amplitude_nm: 2, duration_s: 10}\n";
  const std::string c = write("id.yaml", "name: id-small\nbase: " + std::string(WTSIM_SOURCE_DIR) +
                                             "/config/scenarios/table1.yaml\n"
                                             "groups:\n"
                                             "  - name: mismatched\n"
                                             "    set:\n" +
                                             common +
                                             "      plant.delay.lambda: 0.3\n"
                                             "    matrix:\n"
                                             "      compensation.design: [configured, identified, "
                                             "tracking]\n"
                                             "      plant.delay.k0: [3, 5]\n"
                                             "  - name: matched\n"
                                             "    set:\n" +
                                             common +
                                             "      bench.inertia_kgm2: 0.8\n"
                                             "      compensation.multiple: 9\n"
                                             "      bench.delay.lambda: 0.3\n"
                                             "    matrix:\n"
                                             "      bench.delay.k0: [3, 5]\n");
  const Campaign camp = load_campaign(c);
  ASSERT_EQ(camp.runs.size(), 8u);
  const auto out = dir_ / "id";
  auto r = test::run_process({WTSIM_BIN, "campaign", c, "--out", out.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;

  // The plant's k0 and the design each run has, as the file writes them.
  const auto param = [](const campaign::Run& run, const std::string& key) {
    for (const auto& [k, v] : run.params) {
      if (k == key) return v;
    }
    return std::string();
  };
  std::map<std::string, std::pair<int, std::string>> expected;  // id -> (plant k0, design)
  for (const campaign::Run& run : camp.runs) {
    expected[run.id] =
        run.group == "matched"
            ? std::pair{std::stoi(param(run, "bench.delay.k0")), "matched"}
            : std::pair{std::stoi(param(run, "plant.delay.k0")), param(run, "compensation.design")};
  }

  // summary.csv: the new columns, by name.
  std::ifstream csv(out / "summary.csv");
  std::string line;
  std::getline(csv, line);
  std::map<std::string, std::size_t> col;
  {
    std::stringstream ss(line);
    std::size_t i = 0;
    for (std::string x; std::getline(ss, x, ',');) col[x] = i++;
  }
  for (const char* k : {"plant_k0", "plant_lambda", "plant_inertia_kgm2", "design", "ident_source",
                        "ident_k0", "ident_lambda", "ident_inertia_kgm2", "used_k0", "used_lambda",
                        "used_inertia_kgm2", "used_multiple"}) {
    ASSERT_TRUE(col.count(k)) << k << " not in " << line;
  }
  std::size_t rows = 0;
  while (std::getline(csv, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    const std::string& id = f[col["id"]];
    ASSERT_TRUE(expected.count(id)) << id;
    const auto& [k0, design] = expected[id];
    ++rows;
    EXPECT_EQ(f[col["design"]], design) << id;
    EXPECT_EQ(std::stoi(f[col["plant_k0"]]), k0) << id;
    EXPECT_NEAR(std::stod(f[col["plant_lambda"]]), 0.3, 1e-9) << id;
    EXPECT_NEAR(std::stod(f[col["plant_inertia_kgm2"]]), 0.8, 1e-9) << id;
    // Every run has the identification window: its batch estimate is the plant.
    EXPECT_EQ(f[col["ident_source"]], "batch") << id;
    EXPECT_EQ(std::stoi(f[col["ident_k0"]]), k0) << id;
    EXPECT_NEAR(std::stod(f[col["ident_lambda"]]), 0.3, 0.02) << id;
    EXPECT_NEAR(std::stod(f[col["ident_inertia_kgm2"]]), 0.8, 0.02) << id;
    // The identified design switches to the plant; the configured one stays (4, 0.5, 0.72).
    if (design == "identified") {
      EXPECT_EQ(std::stoi(f[col["used_k0"]]), k0) << id;
      EXPECT_NEAR(std::stod(f[col["used_inertia_kgm2"]]), 0.8, 0.02) << id;
    } else if (design == "configured") {
      EXPECT_EQ(std::stoi(f[col["used_k0"]]), 4) << id;
      EXPECT_EQ(std::stod(f[col["used_inertia_kgm2"]]), 0.72) << id;
    }
  }
  EXPECT_EQ(rows, 8u);

  // result.json through its codec: the plant and the identified estimate.
  for (const campaign::Run& run : camp.runs) {
    const RunRecord rec =
        nlohmann::json::parse(std::ifstream(out / "runs" / run.id / "result.json"))
            .get<RunRecord>();
    ASSERT_TRUE(rec.plant.has_value()) << run.id;
    EXPECT_EQ(rec.plant->k0, expected[run.id].first) << run.id;
    const sim::EstimateRecord* e = identified(rec);
    ASSERT_NE(e, nullptr) << run.id;
    EXPECT_EQ(e->k0, expected[run.id].first) << run.id;
    EXPECT_EQ(design_label(rec), expected[run.id].second) << run.id;
  }

  // report.md: the group tables' new columns and the table per plant, its rows the file's
  // plants, the identified k0 the plant's; the figure.
  const std::string report = test::slurp(out / "report.md");
  EXPECT_THAT(report, HasSubstr("| plant (k0, λ0, J_s) | design | identified (k0, λ0, J_s) | "
                                "design used (k0, λ0, J_s, M) |"));
  EXPECT_THAT(report, HasSubstr("## Design against the plant"));
  EXPECT_THAT(report, HasSubstr("| configured | identified | tracking | matched | configured / "
                                "matched | identified / matched | tracking / matched |"));
  EXPECT_THAT(report, HasSubstr("\n| (3, 0.3, 0.8) | (3, "));
  EXPECT_THAT(report, HasSubstr("\n| (5, 0.3, 0.8) | (5, "));
  EXPECT_TRUE(fs::exists(out / "figures/id-small_deviation_ratio.png"));
  EXPECT_THAT(report, HasSubstr("(figures/id-small_deviation_ratio.png)"));

  // A record from before the plant was recorded is still complete: the plant comes from the run.
  const fs::path old = out / "runs" / camp.runs[0].id / "result.json";
  auto j = nlohmann::json::parse(std::ifstream(old));
  j.erase("plant");
  std::ofstream(old) << j.dump(2);
  r = test::run_process({WTSIM_BIN, "campaign", c, "--out", out.string(), "--no-plots"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("0 run now, 8 already complete"));
  const auto summary = nlohmann::json::parse(std::ifstream(out / "summary.json"));
  EXPECT_EQ(summary["runs"][0]["plant"]["k0"].get<int>(), expected[camp.runs[0].id].first);
}

TEST_F(CampaignTest, AnUnmetExpectationFailsTheCampaign) {
  const std::string c = write("e.yaml", "name: e\nbase: " + std::string(WTSIM_SOURCE_DIR) +
                                            "/config/scenarios/table1.yaml\n"
                                            "runs:\n"
                                            "  - name: wrong\n"
                                            "    set: {duration_s: 10}\n"
                                            "    expect: {outcome: tripped, fault: overspeed}\n");
  const auto out = dir_ / "e";
  const auto r = test::run_process({WTSIM_BIN, "campaign", c, "--out", out.string(), "--no-plots"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err,
              HasSubstr("run wrong does not behave as expected: expected tripped, got completed"));
  EXPECT_THAT(test::slurp(out / "report.md"), HasSubstr("**NO**: expected tripped"));
  const std::string bad = write("b.yaml", "name: b\nbase: " + std::string(WTSIM_SOURCE_DIR) +
                                              "/config/scenarios/table1.yaml\n"
                                              "runs:\n"
                                              "  - name: x\n"
                                              "    expect: {outcome: tripped, fault: gremlins}\n");
  const auto r2 = test::run_process({WTSIM_BIN, "campaign", bad, "--out", (dir_ / "b").string()});
  EXPECT_EQ(r2.exit_code, 2);
  EXPECT_THAT(r2.err, HasSubstr("b.yaml:5:39"));
  EXPECT_THAT(r2.err, HasSubstr("fault"));
}

}  // namespace
}  // namespace wtsim::campaign

namespace wtsim::campaign {
namespace {

// wtsim campaign --realtime's refusals, each a one-line error before anything is written (no VM
// needed: each comes before a program would be started).
TEST(RealtimeCampaign, RefusalsAreOneLineAndWriteNothing) {
  const fs::path out = fs::temp_directory_path() / "wtsim-rt-refusals";
  fs::remove_all(out);
  const std::string faults = std::string(WTSIM_SOURCE_DIR) + "/config/campaigns/faults.yaml";
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"--realtime", "--interface", "lo", "--shard", "1/2"},
       "--shard 1/2 with --realtime: one bench runs one test at a time"},
      {{"--realtime", "--interface", "nosuch0"},
       "--interface 'nosuch0': no such network interface"},
      // lo exists: the run's emulator-only key is what is refused, named with the run.
      {{"--realtime", "--interface", "lo"},
       "run feedback-loss-1pct: emulator.faults.drop_feedback_fraction is only an emulator's to "
       "honour"},
      {{"--emulator"}, "--interface, --emulator and --continue-after-trip need --realtime"},
      {{"--realtime"}, "--realtime needs --interface IFACE"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> argv = {WTSIM_BIN, "campaign", faults, "--out", out.string()};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const auto r = test::run_process(argv);
    EXPECT_EQ(r.exit_code, 2) << c.says;
    EXPECT_THAT(r.err, HasSubstr(c.says));
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.says;
  }
}

}  // namespace
}  // namespace wtsim::campaign

namespace wtsim::campaign {
namespace {

// The shipped bench-acceptance campaign is for a real drive: no key only an emulator honours
// (the faults campaign has them, and is refused without --emulator).
TEST(RealtimeCampaign, BenchAcceptanceNeedsNoEmulator) {
  const std::string dir = std::string(WTSIM_SOURCE_DIR) + "/config/campaigns/";
  RealtimeOptions o;
  o.interface = "lo";
  EXPECT_NO_THROW(check_realtime(load_campaign(dir + "bench-acceptance.yaml"), o));
  EXPECT_THROW(check_realtime(load_campaign(dir + "faults.yaml"), o), std::invalid_argument);
  o.emulator = true;
  EXPECT_NO_THROW(check_realtime(load_campaign(dir + "faults.yaml"), o));
}

}  // namespace
}  // namespace wtsim::campaign

namespace wtsim::campaign {
namespace {

// --set on a campaign: the base for every run, before the groups' own keys; in the runs'
// fingerprints (a changed setting redoes them) and in what the real-time programs are given.
TEST(CampaignSets, ApplyToEveryRunBeforeTheGroups) {
  const std::string file = std::string(WTSIM_SOURCE_DIR) + "/config/campaigns/faults.yaml";
  const Campaign plain = load_campaign(file);
  const Campaign set = load_campaign(file, {"realtime.feedback_timeout_s=0.03", "duration_s=7"});
  ASSERT_EQ(plain.runs.size(), set.runs.size());
  for (std::size_t i = 0; i < set.runs.size(); ++i) {
    const campaign::Run& r = set.runs[i];
    EXPECT_EQ(r.scenario.realtime.feedback_timeout_s, 0.03) << r.id;
    // Every group of the faults campaign sets its own duration: the group's wins.
    EXPECT_EQ(r.scenario.duration_s, plain.runs[i].scenario.duration_s) << r.id;
    EXPECT_NE(r.fingerprint, plain.runs[i].fingerprint) << r.id;
    ASSERT_GE(r.overrides.size(), 2u);
    EXPECT_EQ(r.overrides[0],
              (std::pair<std::string, std::string>{"realtime.feedback_timeout_s", "0.03"}));
  }
  try {
    load_campaign(file, {"realtime.feedback_timeout_s=0.5"});  // beyond the period
    FAIL() << "accepted a timeout beyond the period";
  } catch (const config::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("feedback_timeout_s"));
  }
}

}  // namespace
}  // namespace wtsim::campaign
