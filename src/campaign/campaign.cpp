#include "wtsim/campaign/campaign.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "wtsim/config/yaml_reader.hpp"
#include "wtsim/io/atomic_file.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim::campaign {
namespace fs = std::filesystem;
using config::ConfigError;
using config::MapReader;
using nlohmann::json;

namespace {

std::string mark_of(const std::string& file, const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  return file + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
}

std::string sanitize(const std::string& s) {
  std::string o;
  for (char ch : s) {
    const bool ok = std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '-' ||
                    ch == '_' || ch == '=';
    o += ok ? ch : '_';
  }
  return o;
}

std::string fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char ch : s) {
    h ^= ch;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string show_value(const YAML::Node& v) {
  if (v.IsScalar()) return v.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << v;
  return e.c_str();
}

struct Setting {
  std::string key;
  YAML::Node value;
  std::string origin;
};

struct GroupSpec {
  std::string name;
  std::string description;
  Expectation expect;
  std::vector<Setting> set;
  std::vector<std::pair<std::string, std::vector<Setting>>> matrix;  // key -> choices
};

GroupSpec read_group(const MapReader& g, const std::string& file, bool matrix_allowed) {
  GroupSpec spec;
  spec.name = g.string("name");
  if (spec.name.empty() || sanitize(spec.name) != spec.name) {
    g.fail("name", "a non-empty name of letters, digits, '.', '-' or '_'");
  }
  if (g.has("set")) {
    const YAML::Node set = g.raw("set");
    if (!set.IsMap()) g.fail("set", "a mapping of key paths to values");
    for (const auto& kv : set) {
      spec.set.push_back({kv.first.Scalar(), kv.second, mark_of(file, kv.second)});
    }
  } else {
    g.raw("set");
  }
  spec.description = g.string("description", "");
  if (auto e = g.optional_map("expect")) {
    Expectation& x = spec.expect;
    x.present = true;
    x.outcome = e->choice("outcome", {"completed", "tripped", "diverged"});
    std::vector<std::string> causes;
    for (const control::FaultCause c : control::kAllFaultCauses) {
      causes.emplace_back(control::to_string(c));
    }
    if (e->has("fault")) x.fault = e->choice("fault", causes);
    if (e->has("fault_at_s")) {
      const YAML::Node w = e->raw("fault_at_s");
      const std::string what = "a window [earliest_s, latest_s] with earliest <= latest";
      try {
        if (!w.IsSequence() || w.size() != 2) throw YAML::Exception(YAML::Mark(), "");
        x.fault_min_s = w[0].as<double>();
        x.fault_max_s = w[1].as<double>();
      } catch (const YAML::Exception&) {
        e->fail("fault_at_s", what);
      }
      if (!(x.fault_min_s <= x.fault_max_s)) e->fail("fault_at_s", what);
    }
    if (x.outcome != "tripped" && (e->has("fault") || e->has("fault_at_s"))) {
      e->fail("outcome", "tripped when fault or fault_at_s is given");
    }
    e->finish();
  }
  if (matrix_allowed && g.has("matrix")) {
    const YAML::Node m = g.raw("matrix");
    if (!m.IsMap() || m.size() == 0) g.fail("matrix", "a mapping of key paths to lists");
    for (const auto& kv : m) {
      const std::string key = kv.first.Scalar();
      if (!kv.second.IsSequence() || kv.second.size() == 0) {
        g.fail_node(kv.second, g.key_path("matrix") + "." + key, "a non-empty list of values");
      }
      std::vector<Setting> choices;
      for (std::size_t i = 0; i < kv.second.size(); ++i) {
        const YAML::Node v = kv.second[i];
        choices.push_back({key, v, mark_of(file, v)});
      }
      spec.matrix.emplace_back(key, std::move(choices));
    }
  } else if (matrix_allowed) {
    g.raw("matrix");
  }
  g.finish();
  return spec;
}

}  // namespace

bool meets(const Expectation& e, const json& m, std::string* why) {
  if (!e.present) return true;
  const std::string outcome = m.value("outcome", "");
  const std::string fault = m["fault"].is_string() ? m["fault"].get<std::string>() : "";
  std::string w;
  if (outcome != e.outcome) {
    w = "expected " + e.outcome + ", got " + outcome;
  } else if (!e.fault.empty() && fault != e.fault) {
    w = "expected fault " + e.fault + ", got " + (fault.empty() ? "none" : fault);
  } else if (e.outcome == "tripped") {
    const double at = m["fault_at_s"].is_number() ? m["fault_at_s"].get<double>() : -1.0;
    if (at < e.fault_min_s || at > e.fault_max_s) {
      w = "fault at " + std::to_string(at) + " s, outside the expected window";
    }
  }
  if (why) *why = w;
  return w.empty();
}

std::pair<int, int> parse_shard(const std::string& s) {
  const auto slash = s.find('/');
  int i = 0, n = 0;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    std::size_t p1 = 0, p2 = 0;
    i = std::stoi(s.substr(0, slash), &p1);
    n = std::stoi(s.substr(slash + 1), &p2);
    if (p1 != slash || p2 != s.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument("--shard '" + s + "': expected i/N with 1 <= i <= N");
  }
  if (n < 1 || i < 1 || i > n) {
    throw std::invalid_argument("--shard '" + s + "': expected i/N with 1 <= i <= N");
  }
  return {i, n};
}

std::vector<std::size_t> shard(std::size_t runs, int i, int n) {
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < runs; ++k) {
    if (static_cast<int>(k % static_cast<std::size_t>(n)) == i - 1) out.push_back(k);
  }
  return out;
}

Campaign load_campaign(const std::string& path) {
  const YAML::Node root = config::load_yaml_file(path);
  const MapReader doc = MapReader::document(root, path);
  Campaign c;
  c.file = path;
  c.name = doc.string("name");
  doc.string("description", "");
  c.base = doc.path_value("base");
  std::vector<GroupSpec> groups;
  // groups: and runs: are lists of the same mappings; a run has no matrix.
  for (const auto& [key, matrix_allowed] : {std::pair{"groups", true}, std::pair{"runs", false}}) {
    const YAML::Node list = doc.raw(key);
    if (!list.IsDefined() || list.IsNull()) continue;
    if (!list.IsSequence()) doc.fail(key, std::string("a list of ") + key);
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string kp = std::string(key) + "[" + std::to_string(i) + "]";
      if (!list[i].IsMap()) doc.fail_node(list[i], kp, "a mapping");
      groups.push_back(
          read_group(MapReader(list[i], kp,
                               std::make_shared<MapReader::Context>(MapReader::Context{path, {}})),
                     path, matrix_allowed));
    }
  }
  doc.finish();
  if (groups.empty()) doc.fail("groups", "at least one group or run");

  const YAML::Node base_root = config::load_yaml_file(c.base);
  std::set<std::string> ids, group_names;
  for (const GroupSpec& g : groups) {
    if (!group_names.insert(g.name).second) {
      throw ConfigError(path + ": two groups or runs are named '" + g.name + "'");
    }
    // Cartesian product, the last key varying fastest.
    std::size_t total = 1;
    for (const auto& m : g.matrix) total *= m.second.size();
    for (std::size_t n = 0; n < total; ++n) {
      std::vector<std::size_t> idx(g.matrix.size());
      for (std::size_t k = g.matrix.size(), rest = n; k-- > 0;) {
        idx[k] = rest % g.matrix[k].second.size();
        rest /= g.matrix[k].second.size();
      }
      YAML::Node d = YAML::Clone(base_root);
      config::Overrides ov;
      Run run;
      run.group = g.name;
      run.description = g.description;
      run.expect = g.expect;
      for (const Setting& s : g.set) config::apply_override(d, s.key, s.value, s.origin, ov);
      std::string id = g.name;
      for (std::size_t k = 0; k < g.matrix.size(); ++k) {
        const Setting& s = g.matrix[k].second[idx[k]];
        config::apply_override(d, s.key, s.value, s.origin, ov);
        run.params.emplace_back(s.key, show_value(s.value));
        const auto dot = s.key.rfind('.');
        id += "__" + (dot == std::string::npos ? s.key : s.key.substr(dot + 1)) + "=" +
              (s.value.IsScalar() ? s.value.Scalar() : "_" + std::to_string(idx[k]));
      }
      run.id = sanitize(id);
      if (!ids.insert(run.id).second) {
        throw ConfigError(path + ": two runs would share the directory name '" + run.id + "'");
      }
      run.scenario = config::read_scenario(d, c.base, ov);
      YAML::Emitter e;
      e << d;
      run.fingerprint = fnv1a(e.c_str());
      c.runs.push_back(std::move(run));
    }
  }
  return c;
}

namespace {

json run_json(const Run& r, const sim::RunResult& res, double wall_s) {
  const auto& d = r.scenario.controller.design;
  json j;
  j["id"] = r.id;
  j["group"] = r.group;
  j["description"] = r.description;
  j["fingerprint"] = r.fingerprint;
  j["params"] = json::object();
  for (const auto& [k, v] : r.params) j["params"][k] = v;
  j["strategy"] = std::string(control::to_string(r.scenario.controller.strategy));
  j["multiple"] = d.multiple;
  j["k0"] = d.delay_cycles;
  j["lambda"] = d.delay_fraction;
  j["period_s"] = d.period_s;
  j["inertia_kgm2"] = d.shaft_inertia_kgm2;
  j["input"] = r.scenario.controller.input == control::ControllerConfig::Input::kWind
                   ? "wind"
                   : "torque_sine";
  j["duration_s"] = r.scenario.duration_s;
  j["metrics"] = sim::metrics_json(res.metrics);
  j["wall_s"] = wall_s;
  j["telemetry"] = "runs/" + r.id + "/telemetry.csv";
  return j;
}

std::optional<json> read_result(const fs::path& p, const std::string& fingerprint) {
  std::ifstream in(p);
  if (!in) return std::nullopt;
  try {
    json j = json::parse(in);
    if (j.value("fingerprint", "") != fingerprint) return std::nullopt;
    return j;
  } catch (const json::exception&) {
    return std::nullopt;
  }
}

std::string fmt(double v, int digits = 4) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

const std::vector<std::string>& metric_columns() {
  static const std::vector<std::string> cols = {"acc_dev_rms_rel",
                                                "acc_dev_rms_rel_raw",
                                                "acc_dev_rms",
                                                "acc_dev_peak",
                                                "acc_dev_rms_raw",
                                                "acc_dev_peak_raw",
                                                "ref_acc_rms",
                                                "speed_dev_rms_radps",
                                                "speed_dev_peak_radps",
                                                "speed_dev_rms_radps_raw",
                                                "speed_dev_peak_radps_raw",
                                                "hf_speed_fluct_rms_radps",
                                                "ref_hf_speed_fluct_rms_radps",
                                                "ref_hf_speed_fluct_rms_radps_raw",
                                                "hf_speed_dev_rms_radps",
                                                "hf_speed_dev_rms_radps_raw"};
  return cols;
}

std::string csv_number(const json& v) {
  if (v.is_null()) return "";
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number()) return fmt(v.get<double>(), 12);
  return v.get<std::string>();
}

std::string summary_csv(const std::vector<json>& rows) {
  std::ostringstream os;
  os << "id,group,strategy,multiple,k0,lambda,input,duration_s,stable,diverged_at_s,outcome,fault,"
        "fault_at_s";
  for (const auto& c : metric_columns()) os << ',' << c;
  os << ",wall_s\n";
  for (const json& r : rows) {
    const json& m = r["metrics"];
    os << r["id"].get<std::string>() << ',' << r["group"].get<std::string>() << ','
       << r["strategy"].get<std::string>() << ',' << csv_number(r["multiple"]) << ','
       << r["k0"].get<int>() << ',' << csv_number(r["lambda"]) << ','
       << r["input"].get<std::string>() << ',' << csv_number(r["duration_s"]) << ','
       << csv_number(m["stable"]) << ',' << csv_number(m["diverged_at_s"]) << ','
       << m.value("outcome", "") << ',' << csv_number(m["fault"]) << ','
       << csv_number(m["fault_at_s"]);
    for (const auto& c : metric_columns()) os << ',' << csv_number(m[c]);
    os << ',' << csv_number(r["wall_s"]) << '\n';
  }
  return os.str();
}

// "completed", "tripped (cause) at t s", "diverged at t s (reason)".
std::string what_happened(const json& m) {
  const std::string outcome = m.value("outcome", "completed");
  if (outcome == "tripped") {
    return "tripped (" + m["fault"].get<std::string>() + ") at " + fmt(m["fault_at_s"], 4) + " s";
  }
  if (outcome == "diverged") {
    return "diverged at " + fmt(m["diverged_at_s"], 4) + " s (" + m.value("stop_reason", "") + ")";
  }
  return "completed";
}

// The protective-behaviour table: every run with an expectation, against it.
void protection_table(std::ostringstream& os, const Campaign& c, const std::vector<json>& rows) {
  std::map<std::string, const Run*> by_id;
  for (const Run& r : c.runs) by_id[r.id] = &r;
  bool any = false;
  for (const json& r : rows) any = any || by_id.at(r["id"].get<std::string>())->expect.present;
  if (!any) return;
  os << "## Protective behaviour\n\n";
  os << "What the controller did under each injected fault, against what the campaign file "
        "expects. Deviation metrics are those of the run up to its end (a tripped run's only "
        "until its trip; – when that was within the settling time); counters: cycles on held "
        "feedback, feedback rejected as stale, frames "
        "rejected by the codec, cycles torque-limited, the drive's watchdog trips.\n\n";
  os << "| run | fault injected | expected | controller | as expected | acc. dev. RMS rel. "
        "(aligned) | speed dev. peak aligned (rad/s) | held | stale | rejected | limited | drive "
        "watchdog |\n";
  os << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const json& r : rows) {
    const Run& run = *by_id.at(r["id"].get<std::string>());
    if (!run.expect.present) continue;
    const json& m = r["metrics"];
    const json& n = m["counters"];
    std::string why;
    const bool ok = meets(run.expect, m, &why);
    const bool evaluated = m.value("evaluated_cycles", 0) > 0;  // it ran past the settling time
    std::string expected = run.expect.outcome;
    if (!run.expect.fault.empty()) expected += " (" + run.expect.fault + ")";
    if (run.expect.fault_min_s > -1e299) {
      expected +=
          " in [" + fmt(run.expect.fault_min_s) + ", " + fmt(run.expect.fault_max_s) + "] s";
    }
    os << "| " << run.id << " | " << (run.description.empty() ? "–" : run.description) << " | "
       << expected << " | " << what_happened(m) << " | " << (ok ? "yes" : "**NO**: " + why) << " | "
       << (evaluated ? fmt(m["acc_dev_rms_rel"]) : "–") << " | "
       << (evaluated ? fmt(m["speed_dev_peak_radps"]) : "–") << " | "
       << n["feedback_held"].get<std::uint64_t>() << " | "
       << n["feedback_stale"].get<std::uint64_t>() << " | "
       << n["frames_rejected"].get<std::uint64_t>() << " | "
       << n["limited_cycles"].get<std::uint64_t>() << " | "
       << n["watchdog_trips"].get<std::uint64_t>() << " |\n";
  }
  os << "\n";
}

std::string report_md(const Campaign& c, const std::vector<json>& rows, std::size_t missing,
                      const fs::path& out) {
  std::ostringstream os;
  os << "# Campaign " << c.name << "\n\n";
  os << "Base scenario `" << c.base << "`; " << rows.size() << " of " << c.runs.size()
     << " runs complete" << (missing ? " (the rest are in other shards or not yet run)" : "")
     << ".\n\n";
  os << "Acceleration deviation RMS is relative to the reference's own acceleration RMS; "
        "*aligned* compares with the real turbine fed the wind delayed by (k0 + lambda0) T "
        "(what eq. 9 promises), *raw* with the undelayed turbine. HF = speed minus its "
        "zero-phase low-pass.\n\n";
  protection_table(os, c, rows);
  std::map<std::string, std::vector<const json*>> by_group;
  std::vector<std::string> order;
  for (const json& r : rows) {
    const std::string g = r["group"];
    if (!by_group.count(g)) order.push_back(g);
    by_group[g].push_back(&r);
  }
  for (const std::string& g : order) {
    os << "## " << g << "\n\n";
    os << "| run | strategy | M | delay (k0, λ0) | controller | acc. dev. RMS rel. (aligned) | "
          "acc. dev. RMS rel. (raw) | speed dev. RMS aligned (rad/s) | speed dev. RMS raw "
          "(rad/s) | HF speed fluct. RMS (rad/s) | reference HF (rad/s) |\n";
    os << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const json* r : by_group[g]) {
      const json& m = (*r)["metrics"];
      const bool stable = m["stable"];
      os << "| " << (*r)["id"].get<std::string>() << " | " << (*r)["strategy"].get<std::string>()
         << " | " << fmt((*r)["multiple"]) << " | (" << (*r)["k0"].get<int>() << ", "
         << fmt((*r)["lambda"]) << ") | " << what_happened(m);
      if (stable) {
        os << " | " << fmt(m["acc_dev_rms_rel"]) << " | " << fmt(m["acc_dev_rms_rel_raw"]) << " | "
           << fmt(m["speed_dev_rms_radps"]) << " | " << fmt(m["speed_dev_rms_radps_raw"]) << " | "
           << fmt(m["hf_speed_fluct_rms_radps"]) << " | "
           << fmt(m["ref_hf_speed_fluct_rms_radps_raw"]) << " |\n";
      } else {
        os << " | – | – | – | – | – | – |\n";
      }
    }
    // Corrector against suppressor at the same other parameters.
    std::map<std::string, std::pair<double, double>> pairs;  // key -> (corrector, suppressor)
    for (const json* r : by_group[g]) {
      if (!(*r)["metrics"]["stable"].get<bool>()) continue;
      std::string key;
      for (const auto& [k, v] : (*r)["params"].items()) {
        if (k != "compensation.strategy") key += k + "=" + v.get<std::string>() + " ";
      }
      const std::string s = (*r)["strategy"];
      const double v = (*r)["metrics"]["acc_dev_rms_rel"];
      if (s == "corrector") pairs[key].first = v;
      if (s == "suppressor") pairs[key].second = v;
    }
    bool header = false;
    for (const auto& [k, p] : pairs) {
      if (p.first > 0 && p.second > 0) {
        if (!header) {
          os << "\nCorrector over suppressor, aligned acceleration deviation:\n\n";
          header = true;
        }
        os << "- " << (k.empty() ? "(all)" : k) << ": " << fmt(p.first / p.second, 3) << "×\n";
      }
    }
    os << "\n";
  }
  if (fs::exists(out / "figures")) {
    os << "## Figures\n\n";
    std::vector<std::string> figs;
    for (const auto& e : fs::directory_iterator(out / "figures")) {
      if (e.path().extension() == ".png") figs.push_back(e.path().filename().string());
    }
    std::sort(figs.begin(), figs.end());
    for (const auto& f : figs) os << "![" << f << "](figures/" << f << ")\n\n";
  }
  return os.str();
}

int run_plot_script(const Options& o) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl(o.python.c_str(), o.python.c_str(), o.plot_script.c_str(), o.out_dir.c_str(),
            static_cast<char*>(nullptr));
    std::perror(("cannot run " + o.python).c_str());
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace

Outcome run_campaign(const Campaign& c, const Options& o, const std::atomic<bool>& stop) {
  const fs::path out(o.out_dir);
  fs::create_directories(out / "runs");
  Outcome oc;
  const std::vector<std::size_t> mine = shard(c.runs.size(), o.shard_index, o.shard_count);
  oc.selected = mine.size();
  std::vector<std::size_t> todo;
  for (std::size_t i : mine) {
    const Run& r = c.runs[i];
    if (read_result(out / "runs" / r.id / "result.json", r.fingerprint)) {
      ++oc.skipped;
    } else {
      todo.push_back(i);
    }
  }
  if (o.progress && oc.skipped) {
    std::fprintf(stderr, "campaign %s: %zu of %zu runs already complete, skipped\n", c.name.c_str(),
                 oc.skipped, oc.selected);
  }

  const int jobs = o.jobs > 0 ? o.jobs : std::max(1u, std::thread::hardware_concurrency());
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    while (!stop.load()) {
      const std::size_t n = next.fetch_add(1);
      if (n >= todo.size()) return;
      const Run& r = c.runs[todo[n]];
      const auto start = std::chrono::steady_clock::now();
      try {
        const sim::RunResult res = sim::run_offline(r.scenario);
        const double wall =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        const fs::path dir = out / "runs" / r.id;
        fs::create_directories(dir);
        io::write_file_atomically(dir / "telemetry.csv", sim::telemetry_csv(res.telemetry));
        // Written last: its presence (with a matching fingerprint) marks the run complete.
        io::write_file_atomically(dir / "result.json", run_json(r, res, wall).dump(2) + "\n");
        std::lock_guard<std::mutex> lock(mu);
        ++oc.completed;
        if (o.progress) {
          const double elapsed =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          const std::size_t done = oc.completed + oc.failed;
          const double eta =
              elapsed / static_cast<double>(done) * static_cast<double>(todo.size() - done);
          std::fprintf(stderr, "[%zu/%zu] %s  %.2f s  (about %.1f s left)\n", done, todo.size(),
                       r.id.c_str(), wall, eta);
        }
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mu);
        ++oc.failed;
        std::fprintf(stderr, "run %s failed: %s\n", r.id.c_str(), e.what());
      }
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < std::min<int>(jobs, static_cast<int>(std::max<std::size_t>(1, todo.size())));
       ++i) {
    pool.emplace_back(worker);
  }
  for (auto& t : pool) t.join();
  oc.interrupted = stop.load() && oc.completed + oc.failed < todo.size();

  // Summaries over every complete run of the campaign in out_dir (all shards).
  std::vector<json> rows;
  for (const Run& r : c.runs) {
    if (auto j = read_result(out / "runs" / r.id / "result.json", r.fingerprint)) {
      std::string why;
      if (!meets(r.expect, (*j)["metrics"], &why)) {
        ++oc.unexpected;
        std::fprintf(stderr, "run %s does not behave as expected: %s\n", r.id.c_str(), why.c_str());
      }
      rows.push_back(std::move(*j));
    }
  }
  json summary;
  summary["campaign"] = c.name;
  summary["base"] = c.base;
  summary["runs_total"] = c.runs.size();
  summary["runs"] = rows;
  io::write_file_atomically(out / "summary.json", summary.dump(2) + "\n");
  io::write_file_atomically(out / "summary.csv", summary_csv(rows));
  if (o.plots && !oc.interrupted && !o.plot_script.empty()) {
    const int rc = run_plot_script(o);
    if (rc != 0) {
      throw std::runtime_error("the plotting script " + o.plot_script + " failed (exit " +
                               std::to_string(rc) + ")");
    }
  }
  io::write_file_atomically(out / "report.md",
                            report_md(c, rows, c.runs.size() - rows.size(), out));
  return oc;
}

}  // namespace wtsim::campaign
