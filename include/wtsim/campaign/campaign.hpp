#pragma once
// YAML test campaigns: groups of runs over a base scenario, each group a fixed set of overrides
// and/or a matrix (the cartesian product of its keys' values), run in parallel on the offline
// bench, resumable, shardable.
//
//   name: paper
//   base: ../scenarios/table1.yaml          # relative to the campaign file
//   groups:
//     - name: turbulent
//       set: {duration_s: 300}
//       matrix:
//         compensation.strategy: [corrector, suppressor]
//         compensation.multiple: [2.5, 10]
//   runs:                                   # single runs (a group each), optional
//     - name: conventional-2.5
//       description: the conventional loop beyond its limit M*
//       set: {compensation.strategy: conventional, compensation.multiple: 2.5}
//       expect: {outcome: tripped, fault: torque_saturated, fault_at_s: [0, 10]}
//
// A group's expect states the behaviour it documents: the outcome (completed, tripped,
// diverged), optionally the latched fault and the window its time falls in. The report's
// "Protective behaviour" table holds every run against it, and the campaign fails (exit 1)
// when one does not match.

#include <yaml-cpp/yaml.h>

#include <nlohmann/json_fwd.hpp>

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "wtsim/config/scenario.hpp"
#include "wtsim/sim/metrics.hpp"

namespace wtsim::campaign {

struct Expectation {
  bool present = false;
  sim::Outcome outcome = sim::Outcome::kCompleted;
  control::FaultCause fault = control::FaultCause::kNone;  // kNone: any
  double fault_min_s = -1e300, fault_max_s = 1e300;
  // A real-time run's speed within this RMS of the offline bench's prediction (rad/s).
  std::optional<double> prediction_error_radps;
};

// Whether a run's metrics meet e; why not in *why.
bool meets(const Expectation& e, const sim::Metrics& m, std::string* why);

struct Run {
  std::string id;  // unique, a directory name
  std::string group;
  std::string description;
  Expectation expect;
  std::vector<std::pair<std::string, std::string>> params;  // key path -> value, as written
  // Every override of the base, the group's set and the matrix's, in order (flow YAML): what
  // the real-time programs are given as --set key=value on the base scenario.
  std::vector<std::pair<std::string, std::string>> overrides;
  config::Scenario scenario;
  std::string fingerprint;  // of the resolved scenario document: a changed run is redone
};

// The plant as emulated (plant.*, else the design's): its delay split into (k0, lambda0) (the
// delay before a plant.delay_change), its J_s.
struct PlantRecord {
  int k0 = 0;
  double lambda = 0.0;
  double inertia_kgm2 = 0.0;
};
PlantRecord plant_record(const config::Scenario& s);

// A run on the real-time pair (wtsim campaign --realtime): its loop's figures, from
// wtsim-controller's summary, and the prediction error against the offline bench.
struct RealtimeRecord {
  std::string interface;
  bool emulator = false;
  int controller_exit = 0;
  double wakeup_p50_us = 0.0, wakeup_p99_us = 0.0, wakeup_max_us = 0.0;
  double sync_to_command_p99_us = 0.0;
  std::uint64_t overruns = 0, feedback_missing = 0, bus_errors = 0, telemetry_dropped = 0;
  // The RMS and the peak of (real speed - the offline bench's) over the metrics window; none,
  // with the reason in prediction_missing, when the prediction could not be computed (the offline
  // bench refused the scenario, or no cycle of the real run is in its window): never 0.
  std::optional<double> prediction_rms_radps, prediction_peak_radps;
  std::size_t prediction_cycles = 0;
  std::string prediction_missing;
};

// A finished run as its result.json holds it: what ran, and its metrics. Its presence, with the
// run's fingerprint, marks the run complete.
struct RunRecord {
  std::string id;
  std::string group;
  std::string description;
  std::string fingerprint;
  std::vector<std::pair<std::string, std::string>> params;
  std::string strategy;
  double multiple = 0.0;
  int k0 = 0;
  double lambda = 0.0;
  double period_s = 0.0;
  double inertia_kgm2 = 0.0;
  // The plant; none in records written before it (the campaign fills it in from the run).
  std::optional<PlantRecord> plant;
  std::string input;
  double duration_s = 0.0;
  sim::Metrics metrics;
  double wall_s = 0.0;
  std::string telemetry;  // relative to the campaign's output directory
  std::optional<RealtimeRecord> realtime;
  // The turbine file's published steady states (wind runs whose turbine has them), for the
  // power-curve figures: JSON "published": null or {source, steady_states: [{wind_mps,
  // rotor_rpm, pitch_deg, power_kw}]}.
  std::string published_source;
  std::vector<model::TurbineParams::PublishedState> published;
};
RunRecord make_record(const Run& r, const sim::Metrics& m, double wall_s);
// Whether a real-time run's prediction error meets e's prediction_error_radps (true without
// one, or for an offline run); why not in *why.
bool meets_prediction(const Expectation& e, const RunRecord& r, std::string* why);

// The design a run compares: its tuning's mode (configured, identified, tracking; configured
// without one), or "matched" for a configured design equal to the plant (delay and J_s).
std::string design_label(const RunRecord& r);
// What the plant was identified as: the batch estimate of the identification window when there
// is one, else the loop's recursive estimate; none without tuning.
const sim::EstimateRecord* identified(const RunRecord& r);
void to_json(nlohmann::json& j, const RunRecord& r);
void from_json(const nlohmann::json& j, RunRecord& r);

struct Campaign {
  std::string name;
  std::string file;
  std::string base;
  std::vector<Run> runs;
};

// Reads and validates the campaign and every run's scenario; throws config::ConfigError
// (file:line:column: key ...) before anything is written.
// sets (--set key=value) apply to the base scenario before each group's overrides, for every
// run (e.g. realtime.feedback_timeout_s for a bench); they are part of each run's fingerprint.
Campaign load_campaign(const std::string& path, const std::vector<std::string>& sets = {});

// Indices of runs in shard i of n (1-based i): those with index % n == i - 1.
std::vector<std::size_t> shard(std::size_t runs, int i, int n);
// Parses "i/N"; throws std::invalid_argument with a clear message.
std::pair<int, int> parse_shard(const std::string& s);

// wtsim campaign --realtime: each run on the real-time programs, one at a time.
struct RealtimeOptions {
  std::string interface;
  bool emulator = false;             // a fresh wtsim-emulator per run (else a real drive)
  bool continue_after_trip = false;  // a real drive's campaign goes on after a trip
  double settle_s = 2.0;             // between runs, after the clean stop
  std::string program_dir;           // where wtsim-controller and wtsim-emulator are
};

// The refusals before anything starts (throws std::invalid_argument with a one-line message):
// a run that sets a key only an emulator can honour (plant.*, emulator.faults.*) without
// --emulator, naming the run and the key; an interface the kernel does not have.
void check_realtime(const Campaign& c, const RealtimeOptions& o);

struct Options {
  std::string out_dir;
  std::optional<RealtimeOptions> realtime;  // the real-time pair instead of the offline bench
  int jobs = 0;                             // 0: hardware concurrency
  int shard_index = 1;
  int shard_count = 1;
  bool plots = true;
  std::string plot_script;  // tools/plot_campaign.py
  std::string python = "/usr/bin/python3";
  bool progress = true;
};

struct Outcome {
  std::size_t selected = 0;   // runs in this shard
  std::size_t skipped = 0;    // already complete
  std::size_t completed = 0;  // run now
  std::size_t failed = 0;
  std::size_t unexpected = 0;  // complete runs that do not meet their expectation
  bool interrupted = false;
  bool stopped_early = false;  // real time: a trip (or a failed run) ended the campaign
};

// Runs the shard's runs not yet complete in out_dir, then writes summary.csv, summary.json and
// report.md over every complete run of the campaign found there, and the figures. stop is
// polled between runs (SIGINT/SIGTERM).
Outcome run_campaign(const Campaign& c, const Options& o, const std::atomic<bool>& stop);

// One run on the real-time pair (wtsim campaign --realtime): wtsim-controller (and, with
// --emulator, a fresh wtsim-emulator) on the base scenario with the run's overrides, its
// telemetry and summary in dir; the metrics computed from the telemetry as offline
// (sim::recorded_run), the loop's figures, and the prediction error against sim::run_offline of
// the same scenario. nullopt when stop was raised during it (the controller was asked for its
// clean stop: the run is not complete). Throws std::runtime_error when a program could not be
// run or left no telemetry.
std::optional<RunRecord> run_realtime(const Campaign& c, const Run& r, const RealtimeOptions& o,
                                      const std::string& dir, const std::atomic<bool>& stop);

}  // namespace wtsim::campaign
