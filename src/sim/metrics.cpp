#include "wtsim/sim/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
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
  m.deviations.reset();
  if (m.evaluated_cycles == 0) return m;  // nothing to score
  Deviations& v = m.deviations.emplace();
  const auto acc_dev = diff(*in.accel, *in.ref_aligned_accel);
  const auto acc_dev_raw = diff(*in.accel, *in.ref_accel);
  const auto spd_dev = diff(*in.speed, *in.ref_aligned_speed);
  const auto spd_dev_raw = diff(*in.speed, *in.ref_speed);
  v.ref_acc_rms = rms(*in.ref_aligned_accel, s);
  const double ref_acc_rms_raw = rms(*in.ref_accel, s);
  v.acc_dev_rms = rms(acc_dev, s);
  v.acc_dev_peak = peak(acc_dev, s);
  if (v.ref_acc_rms > 0) v.acc_dev_rms_rel = v.acc_dev_rms / v.ref_acc_rms;
  v.acc_dev_rms_raw = rms(acc_dev_raw, s);
  v.acc_dev_peak_raw = peak(acc_dev_raw, s);
  if (ref_acc_rms_raw > 0) v.acc_dev_rms_rel_raw = v.acc_dev_rms_raw / ref_acc_rms_raw;
  v.speed_dev_rms_radps = rms(spd_dev, s);
  v.speed_dev_peak_radps = peak(spd_dev, s);
  v.speed_dev_rms_radps_raw = rms(spd_dev_raw, s);
  v.speed_dev_peak_radps_raw = peak(spd_dev_raw, s);
  v.hf_speed_fluct_rms_radps = rms(highpass(*in.speed, in.dt, in.hf_cutoff_hz), s);
  v.ref_hf_speed_fluct_rms_radps = rms(highpass(*in.ref_aligned_speed, in.dt, in.hf_cutoff_hz), s);
  v.ref_hf_speed_fluct_rms_radps_raw = rms(highpass(*in.ref_speed, in.dt, in.hf_cutoff_hz), s);
  v.hf_speed_dev_rms_radps = rms(highpass(spd_dev, in.dt, in.hf_cutoff_hz), s);
  v.hf_speed_dev_rms_radps_raw = rms(highpass(spd_dev_raw, in.dt, in.hf_cutoff_hz), s);
  return m;
}

std::string_view to_string(Outcome o) {
  switch (o) {
    case Outcome::kCompleted:
      return "completed";
    case Outcome::kTripped:
      return "tripped";
    case Outcome::kDiverged:
      return "diverged";
  }
  return "unknown";
}

std::optional<Outcome> parse_outcome(std::string_view s) {
  for (Outcome o : kAllOutcomes) {
    if (to_string(o) == s) return o;
  }
  return std::nullopt;
}

namespace {
constexpr DeviationField kDeviationFields[] = {
    {"acc_dev_rms_rel", nullptr, &Deviations::acc_dev_rms_rel},
    {"acc_dev_rms_rel_raw", nullptr, &Deviations::acc_dev_rms_rel_raw},
    {"acc_dev_rms", &Deviations::acc_dev_rms, nullptr},
    {"acc_dev_peak", &Deviations::acc_dev_peak, nullptr},
    {"acc_dev_rms_raw", &Deviations::acc_dev_rms_raw, nullptr},
    {"acc_dev_peak_raw", &Deviations::acc_dev_peak_raw, nullptr},
    {"ref_acc_rms", &Deviations::ref_acc_rms, nullptr},
    {"speed_dev_rms_radps", &Deviations::speed_dev_rms_radps, nullptr},
    {"speed_dev_peak_radps", &Deviations::speed_dev_peak_radps, nullptr},
    {"speed_dev_rms_radps_raw", &Deviations::speed_dev_rms_radps_raw, nullptr},
    {"speed_dev_peak_radps_raw", &Deviations::speed_dev_peak_radps_raw, nullptr},
    {"hf_speed_fluct_rms_radps", &Deviations::hf_speed_fluct_rms_radps, nullptr},
    {"ref_hf_speed_fluct_rms_radps", &Deviations::ref_hf_speed_fluct_rms_radps, nullptr},
    {"ref_hf_speed_fluct_rms_radps_raw", &Deviations::ref_hf_speed_fluct_rms_radps_raw, nullptr},
    {"hf_speed_dev_rms_radps", &Deviations::hf_speed_dev_rms_radps, nullptr},
    {"hf_speed_dev_rms_radps_raw", &Deviations::hf_speed_dev_rms_radps_raw, nullptr},
};
}  // namespace

std::span<const DeviationField> deviation_fields() {
  return kDeviationFields;
}

namespace {

using nlohmann::json;

struct CounterField {
  const char* key;
  std::uint64_t Metrics::*value;
};
constexpr CounterField kCounterFields[] = {
    {"feedback_held", &Metrics::feedback_held},
    {"feedback_late", &Metrics::feedback_late},
    {"feedback_invalid", &Metrics::feedback_invalid},
    {"limited_cycles", &Metrics::limited_cycles},
    {"frames_rejected", &Metrics::frames_rejected},
    {"frames_corrupted", &Metrics::frames_corrupted},
    {"commands_refused", &Metrics::commands_refused},
    {"watchdog_trips", &Metrics::watchdog_trips},
};

json or_null(bool present, const json& v) {
  return present ? v : json(nullptr);
}

json design_json(const DesignRecord& d) {
  return {{"k0", d.k0},
          {"lambda", d.lambda},
          {"inertia_kgm2", d.inertia_kgm2},
          {"multiple", d.multiple}};
}
DesignRecord design_from_json(const json& j) {
  return {j.at("k0").get<int>(), j.at("lambda").get<double>(), j.at("inertia_kgm2").get<double>(),
          j.at("multiple").get<double>()};
}
json estimate_json(const std::optional<EstimateRecord>& e) {
  if (!e) return nullptr;
  return {{"source", e->source},
          {"determined", e->determined},
          {"refusal", e->refusal},
          {"reason", e->reason},
          {"rows", e->rows},
          {"rows_left_out", e->rows_left_out},
          {"k0", e->k0},
          {"lambda", e->lambda},
          {"inertia_kgm2", e->inertia_kgm2},
          {"viscous_friction_nms", e->viscous_friction_nms},
          {"lambda_half_width", e->lambda_half_width},
          {"inertia_half_width", e->inertia_half_width}};
}
std::optional<EstimateRecord> estimate_from_json(const json& j) {
  if (j.is_null()) return std::nullopt;
  EstimateRecord e;
  e.source = j.at("source").get<std::string>();
  e.determined = j.at("determined").get<bool>();
  e.refusal = j.at("refusal").get<std::string>();
  e.reason = j.value("reason", std::string());  // absent in records from before it
  e.rows = j.value("rows", std::uint64_t{0});
  e.rows_left_out = j.value("rows_left_out", std::uint64_t{0});
  e.k0 = j.at("k0").get<int>();
  e.lambda = j.at("lambda").get<double>();
  e.inertia_kgm2 = j.at("inertia_kgm2").get<double>();
  e.viscous_friction_nms = j.at("viscous_friction_nms").get<double>();
  e.lambda_half_width = j.at("lambda_half_width").get<double>();
  e.inertia_half_width = j.at("inertia_half_width").get<double>();
  return e;
}

}  // namespace

void to_json(json& j, const Metrics& m) {
  j = json::object();
  const bool stopped = !m.stable();
  const bool faulted = m.fault != control::FaultCause::kNone;
  j["stable"] = m.stable();
  j["outcome"] = std::string(to_string(m.outcome));
  j["diverged_at_s"] = or_null(stopped, m.stopped_at_s);
  j["stop_reason"] = or_null(stopped, m.stop_reason);
  j["fault"] = or_null(faulted, std::string(control::to_string(m.fault)));
  j["fault_at_s"] = or_null(faulted, m.fault_at_s);
  j["preview"] = m.preview;
  j["reference"] = m.reference;
  j["cycles"] = m.cycles;
  j["evaluated_cycles"] = m.evaluated_cycles;
  json& c = j["counters"] = json::object();
  for (const CounterField& f : kCounterFields) c[f.key] = m.*f.value;
  for (const DeviationField& f : kDeviationFields) {
    const std::optional<double> v = m.deviations ? f.get(*m.deviations) : std::nullopt;
    j[f.key] = v ? json(*v) : json(nullptr);
  }
  j["tuning"] = m.tuning ? json(*m.tuning) : json(nullptr);
  if (m.turbine) {
    const TurbineMeans& t = *m.turbine;
    j["turbine"] = {{"wind_mps", t.wind_mps},
                    {"rotor_rpm", t.rotor_rpm},
                    {"pitch_deg", t.pitch_deg},
                    {"power_kw", t.power_kw}};
  } else {
    j["turbine"] = nullptr;
  }
}

void from_json(const json& tj, Tuning& t) {
  t.mode = tj.at("mode").get<std::string>();
  t.configured = design_from_json(tj.at("configured"));
  t.used = design_from_json(tj.at("used"));
  if (const auto w = tj.find("window_end_s"); w != tj.end() && !w->is_null()) {
    t.window_end_s = w->get<double>();
  }
  t.redesigns = tj.at("redesigns").get<std::uint32_t>();
  t.redesigned_at_s = tj.at("redesigned_at_s").get<std::vector<double>>();
  t.estimate = estimate_from_json(tj.at("estimate"));
  t.identification = estimate_from_json(tj.at("identification"));
}

void to_json(json& j, const Tuning& t) {
  j = {{"mode", t.mode},
       {"configured", design_json(t.configured)},
       {"used", design_json(t.used)},
       {"window_end_s", t.window_end_s ? json(*t.window_end_s) : json(nullptr)},
       {"redesigns", t.redesigns},
       {"redesigned_at_s", t.redesigned_at_s},
       {"estimate", estimate_json(t.estimate)},
       {"identification", estimate_json(t.identification)}};
}

void from_json(const json& j, Metrics& m) {
  m = Metrics{};
  const auto outcome = parse_outcome(j.at("outcome").get<std::string>());
  if (!outcome) {
    throw json::other_error::create(501, "unknown outcome " + j.at("outcome").dump(), &j);
  }
  m.outcome = *outcome;
  if (!j.at("diverged_at_s").is_null()) m.stopped_at_s = j.at("diverged_at_s").get<double>();
  if (!j.at("stop_reason").is_null()) m.stop_reason = j.at("stop_reason").get<std::string>();
  if (!j.at("fault").is_null()) {
    const std::string name = j.at("fault").get<std::string>();
    const auto cause = control::parse_fault_cause(name);
    if (!cause) throw json::other_error::create(501, "unknown fault cause " + name, &j);
    m.fault = *cause;
    m.fault_at_s = j.at("fault_at_s").get<double>();
  }
  if (j.contains("preview")) m.preview = j.at("preview").get<std::string>();  // absent before it
  if (j.contains("reference")) m.reference = j.at("reference").get<std::string>();
  m.cycles = j.at("cycles").get<int>();
  m.evaluated_cycles = j.at("evaluated_cycles").get<int>();
  const json& c = j.at("counters");
  for (const CounterField& f : kCounterFields) m.*f.value = c.at(f.key).get<std::uint64_t>();
  if (j.contains("tuning") && !j.at("tuning").is_null()) {  // absent in results before it
    m.tuning = j.at("tuning").get<Tuning>();
  }
  if (j.contains("turbine") && !j.at("turbine").is_null()) {  // absent in results before it
    const json& t = j.at("turbine");
    m.turbine = TurbineMeans{t.at("wind_mps").get<double>(), t.at("rotor_rpm").get<double>(),
                             t.at("pitch_deg").get<double>(), t.at("power_kw").get<double>()};
  }
  if (j.at("acc_dev_rms").is_null()) return;
  Deviations& d = m.deviations.emplace();
  for (const DeviationField& f : kDeviationFields) {
    const json& v = j.at(f.key);
    if (f.value) d.*f.value = v.get<double>();
    if (f.optional && !v.is_null()) d.*f.optional = v.get<double>();
  }
}

}  // namespace wtsim::sim

namespace wtsim::canopen {
void to_json(nlohmann::json& j, const SpeedReport& r) {
  j = {{"mode", r.mode == kModeCsv  ? "CSV"
                : r.mode == kModePv ? "PV"
                                    : "none"},
       {"spun_up", r.spun_up},
       {"from_speed_radps", r.start_speed_radps},
       {"spin_up_s", static_cast<double>(r.spin_up_ns) * 1e-9},
       {"speed_at_t0_radps", r.speed_at_t0_radps},
       {"holding_torque_nm", r.holding_torque_nm},
       {"preset_torque_nm", r.preset_torque_nm},
       {"torque_step_nm", r.preset_torque_nm - r.holding_torque_nm},
       {"ramped_to_rest", r.ramp_stopped},
       {"disabled", r.disabled},
       {"disable_speed_radps", r.disable_speed_radps}};
}
}  // namespace wtsim::canopen
