#include "wtsim/sim/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

namespace wtsim::sim {

std::vector<double> zero_phase_lowpass(const std::vector<double>& x, double dt, double cutoff_hz) {
  std::vector<double> y(x);
  if (x.empty()) return y;
  // y_k = y_{k-1} + alpha (x_k - y_{k-1}), alpha from the RC time constant
  const double rc = 1.0 / (2.0 * std::numbers::pi * cutoff_hz);
  const double alpha = dt / (rc + dt);
  for (std::size_t k = 1; k < y.size(); ++k) y[k] = y[k - 1] + alpha * (y[k] - y[k - 1]);
  for (std::size_t k = y.size() - 1; k-- > 0;) y[k] = y[k + 1] + alpha * (y[k] - y[k + 1]);
  return y;
}

double rms(const std::vector<double>& x, std::size_t from) {
  if (x.size() <= from) return 0.0;
  double s = 0.0;
  for (std::size_t k = from; k < x.size(); ++k) s += x[k] * x[k];
  return std::sqrt(s / static_cast<double>(x.size() - from));
}

namespace {

std::vector<double> diff(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> d(std::min(a.size(), b.size()));
  for (std::size_t k = 0; k < d.size(); ++k) d[k] = a[k] - b[k];
  return d;
}

double peak(const std::vector<double>& x, std::size_t from) {
  double p = 0.0;
  for (std::size_t k = from; k < x.size(); ++k) p = std::max(p, std::abs(x[k]));
  return p;
}

std::vector<double> highpass(const std::vector<double>& x, double dt, double fc) {
  const std::vector<double> lp = zero_phase_lowpass(x, dt, fc);
  return diff(x, lp);
}

}  // namespace

Metrics compute_metrics(const MetricInputs& in, Metrics base) {
  Metrics m = std::move(base);
  m.cycles = static_cast<int>(in.speed->size());
  const std::size_t s = in.settle_samples;
  m.evaluated_cycles = in.speed->size() > s ? static_cast<int>(in.speed->size() - s) : 0;
  const auto acc_dev = diff(*in.accel, *in.ref_aligned_accel);
  const auto acc_dev_raw = diff(*in.accel, *in.ref_accel);
  const auto spd_dev = diff(*in.speed, *in.ref_aligned_speed);
  const auto spd_dev_raw = diff(*in.speed, *in.ref_speed);
  m.ref_acc_rms = rms(*in.ref_aligned_accel, s);
  const double ref_acc_rms_raw = rms(*in.ref_accel, s);
  m.acc_dev_rms = rms(acc_dev, s);
  m.acc_dev_peak = peak(acc_dev, s);
  m.acc_dev_rms_rel = m.ref_acc_rms > 0 ? m.acc_dev_rms / m.ref_acc_rms : 0.0;
  m.acc_dev_rms_raw = rms(acc_dev_raw, s);
  m.acc_dev_peak_raw = peak(acc_dev_raw, s);
  m.acc_dev_rms_rel_raw = ref_acc_rms_raw > 0 ? m.acc_dev_rms_raw / ref_acc_rms_raw : 0.0;
  m.speed_dev_rms_radps = rms(spd_dev, s);
  m.speed_dev_peak_radps = peak(spd_dev, s);
  m.speed_dev_rms_radps_raw = rms(spd_dev_raw, s);
  m.speed_dev_peak_radps_raw = peak(spd_dev_raw, s);
  m.hf_speed_fluct_rms_radps = rms(highpass(*in.speed, in.dt, in.hf_cutoff_hz), s);
  m.ref_hf_speed_fluct_rms_radps = rms(highpass(*in.ref_aligned_speed, in.dt, in.hf_cutoff_hz), s);
  m.ref_hf_speed_fluct_rms_radps_raw = rms(highpass(*in.ref_speed, in.dt, in.hf_cutoff_hz), s);
  m.hf_speed_dev_rms_radps = rms(highpass(spd_dev, in.dt, in.hf_cutoff_hz), s);
  m.hf_speed_dev_rms_radps_raw = rms(highpass(spd_dev_raw, in.dt, in.hf_cutoff_hz), s);
  return m;
}

}  // namespace wtsim::sim

#include <nlohmann/json.hpp>

namespace wtsim::sim {

nlohmann::json metrics_json(const Metrics& m) {
  nlohmann::json j;
  j["stable"] = m.stable;
  j["diverged_at_s"] = m.stable ? nlohmann::json(nullptr) : nlohmann::json(m.diverged_at_s);
  j["stop_reason"] = m.stable ? nlohmann::json(nullptr) : nlohmann::json(m.stop_reason);
  j["outcome"] = m.outcome;
  j["fault"] = m.fault.empty() ? nlohmann::json(nullptr) : nlohmann::json(m.fault);
  j["fault_at_s"] = m.fault.empty() ? nlohmann::json(nullptr) : nlohmann::json(m.fault_at_s);
  j["cycles"] = m.cycles;
  j["evaluated_cycles"] = m.evaluated_cycles;
  j["counters"] = {
      {"feedback_held", m.feedback_held},       {"feedback_stale", m.feedback_stale},
      {"feedback_invalid", m.feedback_invalid}, {"limited_cycles", m.limited_cycles},
      {"frames_rejected", m.frames_rejected},   {"frames_corrupted", m.frames_corrupted},
      {"commands_refused", m.commands_refused}, {"watchdog_trips", m.watchdog_trips}};
  j["acc_dev_rms"] = m.acc_dev_rms;
  j["acc_dev_peak"] = m.acc_dev_peak;
  j["acc_dev_rms_rel"] = m.acc_dev_rms_rel;
  j["acc_dev_rms_raw"] = m.acc_dev_rms_raw;
  j["acc_dev_peak_raw"] = m.acc_dev_peak_raw;
  j["acc_dev_rms_rel_raw"] = m.acc_dev_rms_rel_raw;
  j["ref_acc_rms"] = m.ref_acc_rms;
  j["speed_dev_rms_radps"] = m.speed_dev_rms_radps;
  j["speed_dev_peak_radps"] = m.speed_dev_peak_radps;
  j["speed_dev_rms_radps_raw"] = m.speed_dev_rms_radps_raw;
  j["speed_dev_peak_radps_raw"] = m.speed_dev_peak_radps_raw;
  j["hf_speed_fluct_rms_radps"] = m.hf_speed_fluct_rms_radps;
  j["ref_hf_speed_fluct_rms_radps"] = m.ref_hf_speed_fluct_rms_radps;
  j["ref_hf_speed_fluct_rms_radps_raw"] = m.ref_hf_speed_fluct_rms_radps_raw;
  j["hf_speed_dev_rms_radps"] = m.hf_speed_dev_rms_radps;
  j["hf_speed_dev_rms_radps_raw"] = m.hf_speed_dev_rms_radps_raw;
  return j;
}

}  // namespace wtsim::sim
