#pragma once
// The operator page's data, off the real-time side.
//
//   cyclic thread --try_push--> telemetry ring --writer thread--> LiveFeed::push
//        |                                                           |  (the references, the
//        +-- LiveStatus (relaxed atomic stores)                      |   running deviations,
//                                  \                                 |   the last history_s)
//                                   +---- the page's threads: status(), points_json()
//
// The cyclic thread only stores into LiveStatus's atomics (no allocation, no lock). The writer
// thread pushes what it drained from the telemetry ring into the LiveFeed, which computes the
// real turbine beside the bench from the same wind (sim::References, as the offline metrics) and
// keeps a fixed ring of the last history_s; the page's threads copy out of it under a mutex the
// cyclic thread never takes. A page that reads slowly misses points; it costs no cycle.

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "wtsim/canopen/drive402.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/dsp/histogram.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim::web {

// The run as the operator sees it: starting (up to Operation enabled), running, ramping (a
// latched fault or a stop: the torque ramps to zero), stopped (the clean stop done, or failed).
enum class RunState : std::uint8_t { kStarting, kRunning, kRamping, kStopped };
std::string_view to_string(RunState s);

// Stored by the cyclic thread, read by the page's threads. Every member is a lock-free atomic
// (checked at compile time); publish() is real-time safe.
struct LiveStatus {
  static constexpr std::size_t kMaxNodes = 8;
  static constexpr std::uint8_t kNoState = 0xFF;
  std::atomic<RunState> state{RunState::kStarting};
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<std::uint64_t> overruns{0};
  std::atomic<control::FaultCause> fault{control::FaultCause::kNone};
  std::atomic<double> fault_at_s{-1.0};
  std::atomic<canopen::MasterPhase> master_phase{canopen::MasterPhase::kIdle};
  std::atomic<std::uint8_t> node_count{0};
  std::array<std::atomic<std::uint8_t>, kMaxNodes> node_id{};
  std::array<std::atomic<std::uint8_t>, kMaxNodes> drive_state{};  // DriveState, or kNoState

  // Real-time safe: the master's phase and its nodes' CiA 402 states.
  void publish_master(const canopen::Master& m) noexcept;
  // Real-time safe: the cycle count, overruns, and the core's latched fault (not a stop).
  void publish_cycle(std::uint64_t cycles_done, std::uint64_t overruns_total,
                     const control::ControllerCore& core) noexcept;
};
static_assert(std::atomic<double>::is_always_lock_free);
static_assert(std::atomic<std::uint64_t>::is_always_lock_free);

// One cycle as the writer thread drained it from the telemetry ring.
struct LiveSample {
  control::ControlRecord rec;
  double wakeup_latency_us = 0.0;
  double sync_to_command_us = 0.0;
  bool feedback_ok = true;
  double controller_call_us = -1.0;  // the turbine's DISCON call; < 0: none this cycle
};

// A cycle beside the real turbine (none: no references, e.g. a recorded run without them).
struct Point {
  control::ControlRecord rec;
  std::optional<double> ref_speed, ref_accel, ref_aligned_speed, ref_aligned_accel;
  std::optional<double> predicted_speed;  // a campaign's offline prediction of a real-time run
};

// The page's series format, the one for live and recorded runs: {"t": [...], "wind": [...],
// "speed", "ref_speed", "ref_aligned_speed", "accel", "ref_accel", "ref_aligned_accel",
// "drive_torque", "generator_torque", "net_torque", "applied_torque", "predicted_speed",
// "fault": [cause or null]}, one entry per point, null where there is no value.
std::string series_json(std::span<const Point> points);

// The deviations of the bench from the turbine so far, over the metrics window (after
// sim::metrics_settle_samples): the same definitions as sim::compute_metrics' RMS and peak
// fields, accumulated cycle by cycle.
struct RunningDeviations {
  std::uint64_t evaluated_cycles = 0;
  double acc_dev_rms = 0.0, acc_dev_peak = 0.0;
  double acc_dev_rms_raw = 0.0, acc_dev_peak_raw = 0.0;
  double ref_acc_rms = 0.0;
  double speed_dev_rms_radps = 0.0, speed_dev_peak_radps = 0.0;
  double speed_dev_rms_radps_raw = 0.0, speed_dev_peak_radps_raw = 0.0;
};
nlohmann::json to_json(const RunningDeviations& d);

// Latency bins for the page's histogram, in µs (the last bin is open).
inline constexpr std::array<double, 13> kLatencyEdgesUs = {
    10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, 20000, 40000, 1e300};

class LiveFeed {
 public:
  // s: the run's scenario (its references, its metrics window); turbine and wind as
  // sim::References' (must outlive the feed; read only). status: the cyclic thread's, or null.
  LiveFeed(const sim::BenchConfig& s, const model::Turbine* turbine, const model::Wind* wind,
           const LiveStatus* status, double history_s = 60.0);

  // The writer thread: one drained cycle, in time order.
  void push(const LiveSample& x);
  // No more samples: wakes the streams so that they can end.
  void close();

  // The points after sequence number `after` (at most the history; 0: all of it) as
  // series_json, and the last one's sequence number in *last. A reader that fell behind by more
  // than the history gets the history: the points in between are dropped for it.
  std::string points_json(std::uint64_t after, std::uint64_t* last) const;
  // Waits until a point after `after` exists, the feed is closed, or the timeout passes;
  // true when there is something new.
  bool wait_newer(std::uint64_t after, std::chrono::milliseconds timeout) const;
  bool closed() const;
  std::uint64_t last_seq() const;

  // {"mode": "live", "state", "time_s", "cycles", "overruns", "feedback_missing", "fault": null
  // or {"cause", "at_s"}, "master_phase", "nodes": [{"node", "drive_state"}], "latency":
  // {"wakeup_us": {p50, p99, max, count}, "sync_to_command_us": {...}, "controller_call_us":
  // {...} or null (the turbine's DISCON call, when the samples time it), "bins": [{"to_us",
  // "wakeup", "sync_to_command"}]}, "deviations": RunningDeviations, "scenario": {...},
  // "history_s"}.
  nlohmann::json status() const;
  RunningDeviations deviations() const;

 private:
  const LiveStatus* status_;
  double period_;
  double history_s_;
  double settle_s_;
  nlohmann::json scenario_;
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  // The references, from the first sample's speed on a run from rest (sim::reference_start).
  sim::BenchConfig config_;
  const model::Turbine* turbine_;
  const model::Wind* wind_;
  std::optional<sim::References> refs_;
  sim::Telemetry scratch_;  // References::add's one-cycle output
  std::vector<Point> ring_;
  std::uint64_t seq_ = 0;  // points pushed; point seq n is at ring_[(n - 1) % size]
  bool closed_ = false;
  std::uint64_t received_ = 0, feedback_missing_ = 0;
  double time_s_ = 0.0;
  dsp::Histogram wake_{1e-6, 40000}, s2c_{1e-6, 40000};  // s, to 40 ms
  dsp::Histogram controller_call_{1e-6, 40000};          // the DISCON call's, when timed
  std::array<std::uint64_t, kLatencyEdgesUs.size()> wake_bins_{}, s2c_bins_{};
  control::FaultCause first_fault_ = control::FaultCause::kNone;
  double first_fault_at_s_ = -1.0;
  // Sums of squares and peaks over the metrics window.
  std::uint64_t n_eval_ = 0;
  double ss_acc_ = 0, ss_acc_raw_ = 0, ss_ref_acc_ = 0, ss_spd_ = 0, ss_spd_raw_ = 0;
  double pk_acc_ = 0, pk_acc_raw_ = 0, pk_spd_ = 0, pk_spd_raw_ = 0;
};

}  // namespace wtsim::web
