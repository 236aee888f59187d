#include "wtsim/web/live.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace wtsim::web {

std::string_view to_string(RunState s) {
  switch (s) {
    case RunState::kStarting:
      return "starting";
    case RunState::kRunning:
      return "running";
    case RunState::kRamping:
      return "ramping";
    case RunState::kStopped:
      return "stopped";
  }
  return "unknown";
}

void LiveStatus::publish_master(const canopen::Master& m) noexcept {
  master_phase.store(m.phase(), std::memory_order_relaxed);
  const std::size_t n = std::min(m.node_count(), kMaxNodes);
  for (std::size_t i = 0; i < n; ++i) {
    const canopen::NodeStatus& st = m.status(i);
    node_id[i].store(st.node_id, std::memory_order_relaxed);
    drive_state[i].store(st.drive_state ? static_cast<std::uint8_t>(*st.drive_state) : kNoState,
                         std::memory_order_relaxed);
  }
  node_count.store(static_cast<std::uint8_t>(n), std::memory_order_relaxed);
}

void LiveStatus::publish_cycle(std::uint64_t cycles_done, std::uint64_t overruns_total,
                               const control::ControllerCore& core) noexcept {
  cycles.store(cycles_done, std::memory_order_relaxed);
  overruns.store(overruns_total, std::memory_order_relaxed);
  const bool trip = core.faulted() && core.fault() != control::FaultCause::kStopRequested;
  if (trip && fault.load(std::memory_order_relaxed) == control::FaultCause::kNone) {
    fault_at_s.store(core.fault_time(), std::memory_order_relaxed);
    fault.store(core.fault(), std::memory_order_relaxed);
  }
  if (core.faulted()) state.store(RunState::kRamping, std::memory_order_relaxed);
}

namespace {

void append_number(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.7g", v);
  out.append(buf, static_cast<std::size_t>(n));
}

// The series' numeric columns, in order: the one list series_json walks.
struct Column {
  const char* key;
  std::optional<double> (*value)(const Point&);
};
constexpr Column kColumns[] = {
    {"t", [](const Point& p) { return std::optional<double>(p.rec.time_s); }},
    {"wind", [](const Point& p) { return std::optional<double>(p.rec.wind_mps); }},
    {"speed", [](const Point& p) { return std::optional<double>(p.rec.speed_radps); }},
    {"ref_speed", [](const Point& p) { return p.ref_speed; }},
    {"ref_aligned_speed", [](const Point& p) { return p.ref_aligned_speed; }},
    {"predicted_speed", [](const Point& p) { return p.predicted_speed; }},
    {"accel", [](const Point& p) { return std::optional<double>(p.rec.accel_radps2); }},
    {"ref_accel", [](const Point& p) { return p.ref_accel; }},
    {"ref_aligned_accel", [](const Point& p) { return p.ref_aligned_accel; }},
    {"drive_torque", [](const Point& p) { return std::optional<double>(p.rec.drive_torque_nm); }},
    {"generator_torque",
     [](const Point& p) { return std::optional<double>(p.rec.generator_torque_nm); }},
    {"net_torque", [](const Point& p) { return std::optional<double>(p.rec.command_nm); }},
    {"applied_torque",
     [](const Point& p) { return std::optional<double>(p.rec.applied_torque_nm); }},
};

void add_bin(std::array<std::uint64_t, kLatencyEdgesUs.size()>& bins, double us) {
  std::size_t i = 0;
  while (i + 1 < bins.size() && !(us < kLatencyEdgesUs[i])) ++i;
  ++bins[i];
}

// A percentile above range_us is the max, an upper bound, which the page shows as "> range".
nlohmann::json percentiles(const dsp::Histogram& h) {
  return {{"p50", h.percentile(0.5) * 1e6},
          {"p99", h.percentile(0.99) * 1e6},
          {"max", h.max() * 1e6},
          {"count", h.count()},
          {"range_us", h.range() * 1e6}};
}

}  // namespace

std::string series_json(std::span<const Point> points) {
  std::string out;
  out.reserve(64 + points.size() * 14 * 12);
  out += '{';
  for (const Column& c : kColumns) {
    out += '"';
    out += c.key;
    out += "\":[";
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (i) out += ',';
      const std::optional<double> v = c.value(points[i]);
      if (v) {
        append_number(out, *v);
      } else {
        out += "null";
      }
    }
    out += "],";
  }
  out += "\"fault\":[";
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (i) out += ',';
    const control::FaultCause f = points[i].rec.fault;
    if (f == control::FaultCause::kNone || f == control::FaultCause::kStopRequested) {
      out += "null";
    } else {
      out += '"';
      out += control::to_string(f);
      out += '"';
    }
  }
  out += "]}";
  return out;
}

nlohmann::json to_json(const RunningDeviations& d) {
  return {{"evaluated_cycles", d.evaluated_cycles},
          {"acc_dev_rms", d.acc_dev_rms},
          {"acc_dev_peak", d.acc_dev_peak},
          {"acc_dev_rms_raw", d.acc_dev_rms_raw},
          {"acc_dev_peak_raw", d.acc_dev_peak_raw},
          {"ref_acc_rms", d.ref_acc_rms},
          {"acc_dev_rms_rel",
           d.ref_acc_rms > 0 ? nlohmann::json(d.acc_dev_rms / d.ref_acc_rms) : nlohmann::json()},
          {"speed_dev_rms_radps", d.speed_dev_rms_radps},
          {"speed_dev_peak_radps", d.speed_dev_peak_radps},
          {"speed_dev_rms_radps_raw", d.speed_dev_rms_radps_raw},
          {"speed_dev_peak_radps_raw", d.speed_dev_peak_radps_raw}};
}

LiveFeed::LiveFeed(const sim::BenchConfig& s, const model::Turbine* turbine,
                   const model::Wind* wind, const LiveStatus* status, double history_s)
    : status_(status),
      period_(s.controller.design.period_s),
      history_s_(history_s),
      settle_s_(static_cast<double>(sim::metrics_settle_samples(s)) * period_),
      config_(s),
      turbine_(turbine),
      wind_(wind),
      ring_(static_cast<std::size_t>(std::ceil(history_s / period_)) + 1) {
  scenario_ = {{"strategy", std::string(control::to_string(s.controller.strategy))},
               {"multiple", s.controller.design.multiple},
               {"period_s", period_},
               {"duration_s", s.duration_s},
               {"settle_s", settle_s_}};
}

void LiveFeed::push(const LiveSample& x) {
  // The references first, outside the lock: only this thread touches refs_ and scratch_. The
  // scratch keeps the last cycle's entry (References::add takes an empty one for the first
  // cycle, whose acceleration is 0).
  if (!refs_) {
    refs_.emplace(config_, sim::reference_start(config_, x.rec.speed_radps), turbine_, wind_);
    refs_->reserve(scratch_, 2);
  }
  refs_->add(x.rec, scratch_);
  const Point p{x.rec,
                scratch_.ref_speed.back(),
                scratch_.ref_accel.back(),
                scratch_.ref_aligned_speed.back(),
                scratch_.ref_aligned_accel.back(),
                std::nullopt};
  for (auto* v : {&scratch_.ref_speed, &scratch_.ref_accel, &scratch_.ref_aligned_speed,
                  &scratch_.ref_aligned_accel}) {
    if (v->size() > 1) v->erase(v->begin());
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    ring_[seq_ % ring_.size()] = p;
    ++seq_;
    ++received_;
    time_s_ = x.rec.time_s;
    if (!x.feedback_ok) ++feedback_missing_;
    wake_.record(x.wakeup_latency_us * 1e-6);
    s2c_.record(x.sync_to_command_us * 1e-6);
    add_bin(wake_bins_, x.wakeup_latency_us);
    add_bin(s2c_bins_, x.sync_to_command_us);
    if (x.controller_call_us >= 0.0) controller_call_.record(x.controller_call_us * 1e-6);
    if (x.rec.fault != control::FaultCause::kNone &&
        x.rec.fault != control::FaultCause::kStopRequested &&
        first_fault_ == control::FaultCause::kNone) {
      first_fault_ = x.rec.fault;
      first_fault_at_s_ = x.rec.time_s;
    }
    if (x.rec.time_s >= settle_s_ - 1e-9) {  // the metrics window (compute_metrics' s on)
      const double da = x.rec.accel_radps2 - *p.ref_aligned_accel;
      const double da_raw = x.rec.accel_radps2 - *p.ref_accel;
      const double ds = x.rec.speed_radps - *p.ref_aligned_speed;
      const double ds_raw = x.rec.speed_radps - *p.ref_speed;
      ++n_eval_;
      ss_acc_ += da * da;
      ss_acc_raw_ += da_raw * da_raw;
      ss_ref_acc_ += *p.ref_aligned_accel * *p.ref_aligned_accel;
      ss_spd_ += ds * ds;
      ss_spd_raw_ += ds_raw * ds_raw;
      pk_acc_ = std::max(pk_acc_, std::abs(da));
      pk_acc_raw_ = std::max(pk_acc_raw_, std::abs(da_raw));
      pk_spd_ = std::max(pk_spd_, std::abs(ds));
      pk_spd_raw_ = std::max(pk_spd_raw_, std::abs(ds_raw));
    }
  }
  cv_.notify_all();
}

void LiveFeed::close() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

bool LiveFeed::closed() const {
  std::lock_guard<std::mutex> lock(mu_);
  return closed_;
}

std::uint64_t LiveFeed::last_seq() const {
  std::lock_guard<std::mutex> lock(mu_);
  return seq_;
}

std::string LiveFeed::points_json(std::uint64_t after, std::uint64_t* last) const {
  std::vector<Point> copy;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const std::uint64_t oldest = seq_ > ring_.size() ? seq_ - ring_.size() : 0;  // exclusive
    const std::uint64_t from = std::max(after, oldest);
    copy.reserve(static_cast<std::size_t>(seq_ - std::min(from, seq_)));
    for (std::uint64_t n = from + 1; n <= seq_; ++n) copy.push_back(ring_[(n - 1) % ring_.size()]);
    if (last) *last = seq_;
  }
  return series_json(copy);
}

bool LiveFeed::wait_newer(std::uint64_t after, std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mu_);
  return cv_.wait_for(lock, timeout, [&] { return seq_ > after || closed_; }) && seq_ > after;
}

RunningDeviations LiveFeed::deviations() const {
  std::lock_guard<std::mutex> lock(mu_);
  RunningDeviations d;
  d.evaluated_cycles = n_eval_;
  if (n_eval_ == 0) return d;
  const auto n = static_cast<double>(n_eval_);
  d.acc_dev_rms = std::sqrt(ss_acc_ / n);
  d.acc_dev_peak = pk_acc_;
  d.acc_dev_rms_raw = std::sqrt(ss_acc_raw_ / n);
  d.acc_dev_peak_raw = pk_acc_raw_;
  d.ref_acc_rms = std::sqrt(ss_ref_acc_ / n);
  d.speed_dev_rms_radps = std::sqrt(ss_spd_ / n);
  d.speed_dev_peak_radps = pk_spd_;
  d.speed_dev_rms_radps_raw = std::sqrt(ss_spd_raw_ / n);
  d.speed_dev_peak_radps_raw = pk_spd_raw_;
  return d;
}

nlohmann::json LiveFeed::status() const {
  const RunningDeviations dev = deviations();
  nlohmann::json j;
  j["mode"] = "live";
  j["history_s"] = history_s_;
  j["scenario"] = scenario_;
  j["deviations"] = to_json(dev);
  control::FaultCause fault = control::FaultCause::kNone;
  double fault_at = -1.0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    j["time_s"] = time_s_;
    j["records"] = received_;
    j["feedback_missing"] = feedback_missing_;
    nlohmann::json bins = nlohmann::json::array();
    for (std::size_t i = 0; i < kLatencyEdgesUs.size(); ++i) {
      bins.push_back({{"to_us", i + 1 < kLatencyEdgesUs.size() ? nlohmann::json(kLatencyEdgesUs[i])
                                                               : nlohmann::json()},
                      {"wakeup", wake_bins_[i]},
                      {"sync_to_command", s2c_bins_[i]}});
    }
    j["latency"] = {
        {"wakeup_us", percentiles(wake_)},
        {"sync_to_command_us", percentiles(s2c_)},
        {"controller_call_us",
         controller_call_.count() > 0 ? percentiles(controller_call_) : nlohmann::json(nullptr)},
        {"bins", bins}};
    fault = first_fault_;
    fault_at = first_fault_at_s_;
    j["closed"] = closed_;
  }
  if (status_) {
    j["state"] = std::string(to_string(status_->state.load(std::memory_order_relaxed)));
    j["cycles"] = status_->cycles.load(std::memory_order_relaxed);
    j["overruns"] = status_->overruns.load(std::memory_order_relaxed);
    j["master_phase"] = canopen::to_string(status_->master_phase.load(std::memory_order_relaxed));
    const control::FaultCause f = status_->fault.load(std::memory_order_relaxed);
    if (f != control::FaultCause::kNone) {
      fault = f;
      fault_at = status_->fault_at_s.load(std::memory_order_relaxed);
    }
    nlohmann::json nodes = nlohmann::json::array();
    const std::size_t n = status_->node_count.load(std::memory_order_relaxed);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint8_t ds = status_->drive_state[i].load(std::memory_order_relaxed);
      nodes.push_back({{"node", status_->node_id[i].load(std::memory_order_relaxed)},
                       {"drive_state", ds == LiveStatus::kNoState
                                           ? std::string("none")
                                           : std::string(canopen::to_string(
                                                 static_cast<canopen::DriveState>(ds)))}});
    }
    j["nodes"] = nodes;
  } else {
    j["state"] =
        std::string(to_string(j["closed"].get<bool>() ? RunState::kStopped : RunState::kRunning));
    j["cycles"] = j["records"];
    j["overruns"] = 0;
    j["master_phase"] = nullptr;
    j["nodes"] = nlohmann::json::array();
  }
  j["fault"] =
      fault == control::FaultCause::kNone
          ? nlohmann::json()
          : nlohmann::json{{"cause", std::string(control::to_string(fault))}, {"at_s", fault_at}};
  return j;
}

}  // namespace wtsim::web
