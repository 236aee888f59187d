// wtsim campaign --realtime: a campaign's runs on the real-time programs, one at a time, their
// results computed from the recorded telemetry by the same metrics as offline.

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "wtsim/campaign/campaign.hpp"
#include "wtsim/control/telemetry.hpp"
#include "wtsim/io/atomic_file.hpp"
#include "wtsim/sim/offline_bench.hpp"

extern char** environ;

namespace wtsim::campaign {
namespace fs = std::filesystem;
using nlohmann::json;

void check_realtime(const Campaign& c, const RealtimeOptions& o) {
  if (o.interface.empty() || o.interface.find('/') != std::string::npos ||
      !fs::exists(fs::path("/sys/class/net") / o.interface)) {
    throw std::invalid_argument("--interface '" + o.interface +
                                "': no such network interface (vcan-setup/setup creates vcan0; "
                                "ip link shows what there is)");
  }
  if (o.emulator) return;
  for (const Run& r : c.runs) {
    for (const auto& [key, value] : r.overrides) {
      const bool plant = key == "plant" || key.rfind("plant.", 0) == 0;
      const bool faults =
          key == "emulator" || key == "emulator.faults" || key.rfind("emulator.faults.", 0) == 0;
      if (plant || faults) {
        throw std::invalid_argument("run " + r.id + ": " + key +
                                    " is only an emulator's to honour (a real drive cannot): "
                                    "run the campaign with --emulator, or leave the key out");
      }
    }
  }
}

namespace {

class Child {
 public:
  Child(const std::string& program, const std::vector<std::string>& args,
        const std::string& log_path) {
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(program.c_str()));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log_path.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
    // A process group of its own: a Ctrl-C at the terminal reaches the campaign alone, which
    // asks the controller for its clean stop and only then stops the emulator (the emulated
    // drives must outlive the controller's stop).
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    posix_spawnattr_setpgroup(&attr, 0);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
    const int rc = posix_spawn(&pid_, program.c_str(), &fa, &attr, argv.data(), environ);
    posix_spawnattr_destroy(&attr);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) {
      throw std::runtime_error("cannot run " + program + ": " + std::strerror(rc));
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      wait();
    }
  }
  // Exit status when it has exited (128 + signal when killed), else -1.
  int poll() {
    if (pid_ <= 0) return status_;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_) {
      pid_ = 0;
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    return pid_ <= 0 ? status_ : -1;
  }
  int wait() {
    while (poll() < 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return status_;
  }
  void signal(int sig) {
    if (pid_ > 0) kill(pid_, sig);
  }

 private:
  pid_t pid_ = 0;
  int status_ = -1;
};

std::vector<std::string> scenario_args(const Campaign& c, const Run& r) {
  std::vector<std::string> a{"--config", fs::absolute(c.base).string()};
  for (const auto& [key, value] : r.overrides) {
    a.emplace_back("--set");
    a.push_back(key + "=" + value);
  }
  return a;
}

std::vector<control::ControlRecord> read_records(const fs::path& csv) {
  std::ifstream in(csv);
  if (!in) throw std::runtime_error(csv.string() + ": no telemetry (the controller left none)");
  return sim::parse_telemetry_csv(in, csv.string()).records;
}

double get_or(const json& j, const char* a, const char* b, double fallback = 0.0) {
  if (!j.contains(a) || !j.at(a).contains(b) || !j.at(a).at(b).is_number()) return fallback;
  return j.at(a).at(b).get<double>();
}

}  // namespace

std::optional<RunRecord> run_realtime(const Campaign& c, const Run& r, const RealtimeOptions& o,
                                      const std::string& dir_s, const std::atomic<bool>& stop) {
  const fs::path dir(dir_s);
  fs::create_directories(dir);
  const std::vector<std::string> scen = scenario_args(c, r);
  const fs::path programs(o.program_dir);
  const auto start = std::chrono::steady_clock::now();
  std::optional<Child> emulator;
  if (o.emulator) {
    std::vector<std::string> a = scen;
    a.insert(a.end(),
             {"--interface", o.interface, "--summary-json", (dir / "emulator.json").string()});
    emulator.emplace((programs / "wtsim-emulator").string(), a, (dir / "emulator.log").string());
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // listening before the NMT
  }
  std::vector<std::string> a = scen;
  a.insert(a.end(), {"--interface", o.interface, "--telemetry", (dir / "telemetry.csv").string(),
                     "--summary-json", (dir / "controller.json").string()});
  Child controller((programs / "wtsim-controller").string(), a, (dir / "controller.log").string());
  bool asked = false;
  int rc = -1;
  while ((rc = controller.poll()) < 0) {
    if (stop.load() && !asked) {  // the clean stop: ramp to zero, the drives disabled
      controller.signal(SIGTERM);
      asked = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (emulator) {
    emulator->signal(SIGTERM);
    emulator->wait();
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (asked || stop.load()) return std::nullopt;
  if (rc != 0 && rc != 3) {
    throw std::runtime_error("wtsim-controller exited " + std::to_string(rc) + " (see " +
                             (dir / "controller.log").string() + ")");
  }
  json summary;
  {
    std::ifstream in(dir / "controller.json");
    if (!in) throw std::runtime_error((dir / "controller.json").string() + ": missing");
    summary = json::parse(in);
  }
  // The metrics from the telemetry, as offline; the outcome from the controller.
  sim::RunResult real = sim::recorded_run(r.scenario, read_records(dir / "telemetry.csv"));
  sim::Metrics& m = real.metrics;
  m.cycles = static_cast<int>(real.telemetry.records.size());
  if (rc == 3) {
    m.outcome = sim::Outcome::kTripped;
    const json& f = summary.at("fault");
    if (f.is_object()) {
      if (auto cause = control::parse_fault_cause(f.at("cause").get<std::string>()))
        m.fault = *cause;
      m.fault_at_s = f.at("at_s").get<double>();
    }
    m.stopped_at_s = real.telemetry.records.empty() ? 0.0 : real.telemetry.records.back().time_s;
    m.stop_reason = "controller tripped: " + std::string(control::to_string(m.fault));
  }
  // The design and the estimates, as the controller recorded them (the same codec as offline).
  if (summary.contains("tuning") && summary.at("tuning").is_object()) {
    m.tuning = summary.at("tuning").get<sim::Tuning>();
  }
  m.feedback_late = summary.value("feedback_late", std::uint64_t{0});
  m.frames_rejected = summary.value("frames_rejected", std::uint64_t{0});
  m.commands_refused = summary.value("drive_limited_cycles", std::uint64_t{0});
  RunRecord rec = make_record(r, m, wall);
  RealtimeRecord& rt = rec.realtime.emplace();
  rt.interface = o.interface;
  rt.emulator = o.emulator;
  rt.controller_exit = rc;
  rt.wakeup_p50_us = get_or(summary, "wakeup_latency_us", "p50");
  rt.wakeup_p99_us = get_or(summary, "wakeup_latency_us", "p99");
  rt.wakeup_max_us = get_or(summary, "wakeup_latency_us", "max");
  rt.sync_to_command_p99_us = get_or(summary, "sync_to_command_us", "p99");
  rt.overruns = summary.value("overruns", std::uint64_t{0});
  rt.feedback_missing = summary.value("feedback_missing", std::uint64_t{0});
  rt.telemetry_dropped = summary.value("telemetry_dropped", std::uint64_t{0});
  if (summary.contains("bus")) {
    const json& b = summary.at("bus");
    for (const char* k : {"send_errors", "error_frames", "bus_off", "rx_overflow_drops"}) {
      rt.bus_errors += b.value(k, std::uint64_t{0});
    }
  }
  // The prediction: the offline bench on the same scenario, cycle by cycle over the metrics
  // window (the cycle index from the record's time: a record the ring dropped is skipped).
  // A prediction that cannot be computed is missing, with its reason; the run itself stands.
  sim::RunResult predicted;
  try {
    predicted = sim::run_offline(r.scenario);
  } catch (const std::exception& e) {
    rt.prediction_missing = std::string("the offline bench could not run it: ") + e.what();
  }
  const double period = r.scenario.controller.design.period_s;
  const std::size_t from = sim::metrics_settle_samples(r.scenario);
  double sum = 0.0, peak = 0.0;
  std::size_t n = 0;
  for (const control::ControlRecord& x : real.telemetry.records) {
    const auto k = static_cast<std::size_t>(std::llround(x.time_s / period));
    if (k < from || k >= predicted.telemetry.records.size()) continue;
    const double d = x.speed_radps - predicted.telemetry.records[k].speed_radps;
    sum += d * d;
    peak = std::max(peak, std::abs(d));
    ++n;
  }
  rt.prediction_cycles = n;
  if (n > 0) {
    rt.prediction_rms_radps = std::sqrt(sum / static_cast<double>(n));
    rt.prediction_peak_radps = peak;
  } else if (rt.prediction_missing.empty()) {
    rt.prediction_missing = "no cycle of the real run in the metrics window";
  }
  for (const std::string& w : predicted.warnings) {
    std::fprintf(stderr, "run %s: prediction: %s\n", r.id.c_str(), w.c_str());
  }
  // The overlay's data: the prediction's telemetry beside the real one.
  io::write_file_atomically(dir / "predicted.csv", sim::telemetry_csv(predicted.telemetry));
  // The real run beside its references, in the offline format (what wtsim view shows).
  io::write_file_atomically(dir / "recorded.csv", sim::telemetry_csv(real.telemetry));
  return rec;
}

}  // namespace wtsim::campaign
