// Running a campaign: the shard's unfinished runs on a pool of threads, each run's record
// written atomically (its presence marks it complete), then the summaries over every finished
// run and the figures.

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <thread>

#include "plot.hpp"
#include "report.hpp"
#include "wtsim/campaign/campaign.hpp"
#include "wtsim/io/atomic_file.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim::campaign {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The run's record, when it is complete with the run's fingerprint (a changed run is redone; an
// unreadable record counts as not complete). A record from before the plant was recorded gets
// it from the run (the fingerprint pins the scenario it was run with).
std::optional<RunRecord> read_result(const fs::path& p, const Run& run) {
  std::ifstream in(p);
  if (!in) return std::nullopt;
  try {
    RunRecord r = json::parse(in).get<RunRecord>();
    if (r.fingerprint != run.fingerprint) return std::nullopt;
    if (!r.plant) r.plant = plant_record(run.scenario);
    return r;
  } catch (const json::exception&) {
    return std::nullopt;
  }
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
    if (read_result(out / "runs" / r.id / "result.json", r)) {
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
  std::set<std::string> warned;  // each warning once per campaign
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
        const json record = make_record(r, res.metrics, wall);
        io::write_file_atomically(dir / "result.json", record.dump(2) + "\n");
        std::lock_guard<std::mutex> lock(mu);
        ++oc.completed;
        for (const std::string& w : res.warnings) {
          if (warned.insert(w).second) std::fprintf(stderr, "warning: %s\n", w.c_str());
        }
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
  // The real-time pair: one bench, one run at a time, in order; the clean stop and a settle time
  // between runs; a trip ends the campaign unless the group expects it (with the emulator) or
  // --continue-after-trip says so (a real drive).
  auto realtime = [&] {
    const RealtimeOptions& ro = *o.realtime;
    double done_s = 0.0, left_s = 0.0;
    for (std::size_t i : todo) left_s += c.runs[i].scenario.duration_s;
    for (std::size_t n = 0; n < todo.size() && !stop.load(); ++n) {
      const Run& r = c.runs[todo[n]];
      if (n > 0) std::this_thread::sleep_for(std::chrono::duration<double>(ro.settle_s));
      const auto start = std::chrono::steady_clock::now();
      std::optional<RunRecord> rec;
      try {
        rec = run_realtime(c, r, ro, (out / "runs" / r.id).string(), stop);
      } catch (const std::exception& e) {
        ++oc.failed;
        std::fprintf(stderr, "run %s failed: %s\n", r.id.c_str(), e.what());
        oc.stopped_early = true;
        return;
      }
      if (!rec) return;  // stopped: not complete, resumed next time
      // Written last: its presence (with a matching fingerprint) marks the run complete.
      io::write_file_atomically(out / "runs" / r.id / "result.json", json(*rec).dump(2) + "\n");
      ++oc.completed;
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      done_s += r.scenario.duration_s;
      left_s -= r.scenario.duration_s;
      if (o.progress) {
        const double elapsed =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::fprintf(stderr, "[%zu/%zu] %s  %.1f s of wall time for %.1f s  (about %.0f s left)\n",
                     n + 1, todo.size(), r.id.c_str(), wall, r.scenario.duration_s,
                     done_s > 0.0 ? elapsed / done_s * left_s : left_s);
      }
      // (After the last run there is nothing left to stop.)
      if (rec->metrics.outcome != sim::Outcome::kCompleted && n + 1 < todo.size()) {
        const bool expected = r.expect.present && meets(r.expect, rec->metrics, nullptr);
        const bool go_on = ro.emulator ? expected : ro.continue_after_trip;
        if (!go_on) {
          std::fprintf(stderr, "run %s %s%s: the campaign stops here%s\n", r.id.c_str(),
                       std::string(sim::to_string(rec->metrics.outcome)).c_str(),
                       expected ? " as expected" : ", which its group does not expect",
                       ro.emulator ? "" : " (a real drive: --continue-after-trip goes on)");
          oc.stopped_early = true;
          return;
        }
      }
    }
  };
  if (o.realtime) {
    realtime();
  } else {
    std::vector<std::thread> pool;
    for (int i = 0;
         i < std::min<int>(jobs, static_cast<int>(std::max<std::size_t>(1, todo.size()))); ++i) {
      pool.emplace_back(worker);
    }
    for (auto& t : pool) t.join();
  }
  oc.interrupted = stop.load() && oc.completed + oc.failed < todo.size();

  // Summaries over every complete run of the campaign in out_dir (all shards).
  std::vector<RunRecord> rows;
  for (const Run& r : c.runs) {
    if (auto rec = read_result(out / "runs" / r.id / "result.json", r)) {
      std::string why;
      if (!meets(r.expect, rec->metrics, &why) || !meets_prediction(r.expect, *rec, &why)) {
        ++oc.unexpected;
        std::fprintf(stderr, "run %s does not behave as expected: %s\n", r.id.c_str(), why.c_str());
      }
      rows.push_back(std::move(*rec));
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
