// wtsim view PATH [--http ADDR] [--config SCENARIO [--set k=v]...]: the operator page of
// wtsim-controller --http, for what was recorded:
//   - a telemetry CSV (wtsim simulate --out's, with the references; wtsim-controller
//     --telemetry's, whose references come from --config's scenario when given);
//   - a `wtsim simulate --out` directory (its telemetry.csv and summary.json);
//   - a campaign's output directory (its summary.json): the runs' table, each run's page
//     (?run=ID: its recorded.csv for a real-time run, else its telemetry.csv; beside its
//     prediction when the campaign made one), the report and the figures (/files/).
// Serves until SIGINT or SIGTERM, then exits 0.

#include "view_command.hpp"

#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "wtsim/config/scenario.hpp"
#include "wtsim/web/recorded.hpp"
#include "wtsim/web/server.hpp"

namespace wtsim::apps {
namespace {

namespace fs = std::filesystem;

struct ViewOptions {
  std::string path;
  std::string http = "127.0.0.1:8080";
  std::string config;
  std::vector<std::string> sets;
};

sim::Telemetry read_csv(const fs::path& p) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error(p.string() + ": cannot be read");
  return sim::parse_telemetry_csv(in, p.string());
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error(p.string() + ": cannot be read");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(p.string() + ": not JSON: " + e.what());
  }
}

struct LoadedRun {
  std::string series;
  nlohmann::json status;
};

// A run's page: its telemetry (with the references from the scenario when it has none), its
// metrics, its prediction.
LoadedRun load_run(const fs::path& csv, const nlohmann::json& metrics, const std::string& title,
                   const std::optional<config::Scenario>& scenario, const fs::path& predicted) {
  sim::Telemetry t = read_csv(csv);
  nlohmann::json m = metrics;
  if (t.ref_speed.empty() && scenario) {
    sim::RunResult r = sim::recorded_run(*scenario, std::move(t.records));
    t = std::move(r.telemetry);
    if (m.is_null()) m = r.metrics;
  }
  std::optional<sim::Telemetry> pred;
  if (!predicted.empty() && fs::exists(predicted)) pred = read_csv(predicted);
  LoadedRun out;
  const std::vector<web::Point> points = web::points_of(t, pred ? &*pred : nullptr);
  out.series = web::series_json(points);
  out.status = web::recorded_status(t, m, title);
  return out;
}

// A campaign's output directory: summary.json's rows, loaded run by run when asked for.
class CampaignSite {
 public:
  explicit CampaignSite(fs::path dir) : dir_(std::move(dir)) {
    summary_ = read_json(dir_ / "summary.json");
    if (!summary_.contains("runs") || !summary_["runs"].is_array()) {
      throw std::runtime_error((dir_ / "summary.json").string() +
                               ": expected a campaign's summary (a \"runs\" array)");
    }
    for (const nlohmann::json& r : summary_["runs"]) rows_[r.at("id").get<std::string>()] = r;
  }

  nlohmann::json status(std::string_view run) {
    if (run.empty()) return overview();
    const LoadedRun* r = load(run);
    if (!r) return {{"mode", "run"}, {"error", "no run '" + std::string(run) + "'"}};
    return r->status;
  }
  std::optional<std::string> series(std::string_view run) {
    const LoadedRun* r = load(run);
    if (!r) return std::nullopt;
    return r->series;
  }

 private:
  nlohmann::json overview() const {
    nlohmann::json j;
    j["mode"] = "campaign";
    j["title"] = summary_.value("campaign", std::string("campaign"));
    nlohmann::json runs = nlohmann::json::array();
    for (const nlohmann::json& r : summary_["runs"]) {
      const nlohmann::json& m = r.value("metrics", nlohmann::json::object());
      const nlohmann::json& rt = r.value("realtime", nlohmann::json());
      runs.push_back({{"id", r.at("id")},
                      {"group", r.value("group", "")},
                      {"outcome", m.value("outcome", nlohmann::json())},
                      {"fault", m.value("fault", nlohmann::json())},
                      {"fault_at_s", m.value("fault_at_s", nlohmann::json())},
                      {"acc_dev_rms", m.value("acc_dev_rms", nlohmann::json())},
                      {"speed_dev_rms_radps", m.value("speed_dev_rms_radps", nlohmann::json())},
                      {"prediction_error_rms_radps",
                       rt.is_object() ? rt.value("prediction_rms_radps", nlohmann::json())
                                      : nlohmann::json()}});
    }
    j["runs"] = runs;
    nlohmann::json figures = nlohmann::json::array();
    std::error_code ec;
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_ / "figures", ec)) {
      if (e.path().extension() == ".png")
        names.push_back("figures/" + e.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    for (const std::string& n : names) figures.push_back(n);
    j["figures"] = figures;
    return j;
  }

  const LoadedRun* load(std::string_view run) {
    std::lock_guard<std::mutex> lock(mu_);
    const auto row = rows_.find(std::string(run));
    if (row == rows_.end()) return nullptr;  // only the summary's ids: no path from the URL
    if (auto it = loaded_.find(row->first); it != loaded_.end()) return &it->second;
    const fs::path rundir = dir_ / "runs" / row->first;
    fs::path csv = rundir / "recorded.csv";
    if (!fs::exists(csv))
      csv = dir_ / row->second.value("telemetry", "runs/" + row->first + "/telemetry.csv");
    LoadedRun r = load_run(csv, row->second.value("metrics", nlohmann::json()), row->first,
                           std::nullopt, rundir / "predicted.csv");
    return &loaded_.emplace(row->first, std::move(r)).first->second;
  }

  fs::path dir_;
  nlohmann::json summary_;
  std::map<std::string, nlohmann::json> rows_;
  std::mutex mu_;
  std::map<std::string, LoadedRun> loaded_;
};

int run_view(const ViewOptions& o) {
  const web::Address address = [&] {
    try {
      return web::parse_address(o.http);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(std::string("--http: ") + e.what());
    }
  }();
  std::optional<config::Scenario> scenario;
  if (!o.config.empty()) scenario = config::load_scenario(o.config, o.sets);
  const fs::path path(o.path);
  web::Site site;
  std::shared_ptr<CampaignSite> campaign;
  std::shared_ptr<LoadedRun> single;
  if (fs::is_directory(path) && fs::exists(path / "summary.json") &&
      read_json(path / "summary.json").contains("runs")) {
    campaign = std::make_shared<CampaignSite>(path);
    site.status = [campaign](std::string_view run) { return campaign->status(run); };
    site.series = [campaign](std::string_view run) { return campaign->series(run); };
    site.files = path;
  } else {
    fs::path csv = path;
    nlohmann::json metrics;
    if (fs::is_directory(path)) {
      csv = path / "telemetry.csv";
      if (!fs::exists(csv)) {
        throw std::runtime_error(
            o.path +
            ": expected a telemetry CSV, a `wtsim simulate --out` directory (telemetry.csv) or "
            "a campaign's output directory (summary.json)");
      }
      if (fs::exists(path / "summary.json")) metrics = read_json(path / "summary.json");
      site.files = path;
    } else if (!fs::is_regular_file(path)) {
      throw std::runtime_error(o.path + ": no such file or directory");
    }
    single =
        std::make_shared<LoadedRun>(load_run(csv, metrics, path.filename().string(), scenario, {}));
    site.status = [single](std::string_view run) {
      return run.empty() ? single->status : nlohmann::json{{"error", "no runs here"}};
    };
    site.series = [single](std::string_view run) -> std::optional<std::string> {
      if (!run.empty()) return std::nullopt;
      return single->series;
    };
  }
  // SIGINT and SIGTERM are waited for here, blocked in every thread the server starts.
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGINT);
  sigaddset(&stop, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop, nullptr);
  web::ServerOptions so;
  so.address = address;
  web::Server server(so, site);
  server.start();
  std::printf("wtsim view: %s at %s\n", o.path.c_str(), server.url().c_str());
  std::fflush(stdout);
  int sig = 0;
  sigwait(&stop, &sig);
  server.stop();
  return 0;
}

}  // namespace

void add_view_command(CLI::App& app) {
  auto o = std::make_shared<ViewOptions>();
  CLI::App* cmd = app.add_subcommand(
      "view", "Serve the operator page for a recorded run or a campaign's output directory");
  cmd->add_option("path", o->path,
                  "a telemetry CSV, a `wtsim simulate --out` directory or a campaign's output "
                  "directory")
      ->required();
  cmd->add_option("--http", o->http, "address to serve on: HOST:PORT, or PORT on 127.0.0.1")
      ->capture_default_str();
  cmd->add_option("--config", o->config,
                  "the run's scenario: the references for a wtsim-controller telemetry CSV")
      ->check(CLI::ExistingFile);
  cmd->add_option("--set", o->sets, "override a key of --config's scenario (repeatable)");
  cmd->callback([o] {
    if (run_view(*o) != 0) throw CLI::RuntimeError(1);
  });
}

}  // namespace wtsim::apps
