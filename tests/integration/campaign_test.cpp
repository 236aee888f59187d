#include "wtsim/campaign/campaign.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "../support/process.hpp"
#include "wtsim/config/yaml_reader.hpp"

namespace wtsim::campaign {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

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
  EXPECT_THAT(test::slurp(out / "report.md"), HasSubstr("Corrector over suppressor"));
  r = test::run_process({WTSIM_BIN, "campaign", c, "--out", out.string(), "--no-plots"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("0 run now, 13 already complete"));
}

}  // namespace
}  // namespace wtsim::campaign
