#include "wtsim/web/recorded.hpp"

namespace wtsim::web {

std::vector<Point> points_of(const sim::Telemetry& t, const sim::Telemetry* predicted) {
  std::vector<Point> out(t.records.size());
  const bool refs =
      t.ref_speed.size() == t.records.size() && t.ref_aligned_speed.size() == t.records.size() &&
      t.ref_accel.size() == t.records.size() && t.ref_aligned_accel.size() == t.records.size();
  for (std::size_t k = 0; k < t.records.size(); ++k) {
    Point& p = out[k];
    p.rec = t.records[k];
    if (refs) {
      p.ref_speed = t.ref_speed[k];
      p.ref_accel = t.ref_accel[k];
      p.ref_aligned_speed = t.ref_aligned_speed[k];
      p.ref_aligned_accel = t.ref_aligned_accel[k];
    }
    if (predicted && k < predicted->records.size()) {
      p.predicted_speed = predicted->records[k].speed_radps;
    }
  }
  return out;
}

nlohmann::json recorded_status(const sim::Telemetry& t, const nlohmann::json& metrics,
                               const std::string& title) {
  nlohmann::json j;
  j["mode"] = "run";
  j["state"] = "recorded";
  j["title"] = title;
  j["time_s"] = t.records.empty() ? 0.0 : t.records.back().time_s;
  j["cycles"] = t.records.size();
  std::uint64_t held = 0;
  j["fault"] = nullptr;
  for (const control::ControlRecord& r : t.records) {
    if ((r.flags & control::kRecordFeedbackHeld) != 0) ++held;
    if (r.fault != control::FaultCause::kNone && r.fault != control::FaultCause::kStopRequested &&
        j["fault"].is_null()) {
      j["fault"] = {{"cause", std::string(control::to_string(r.fault))}, {"at_s", r.time_s}};
    }
  }
  j["feedback_missing"] = held;
  j["references"] = !t.ref_speed.empty();
  j["outcome"] = metrics.is_object() ? metrics.value("outcome", nlohmann::json()) : nullptr;
  if (metrics.is_object() && metrics.contains("evaluated_cycles")) {
    nlohmann::json d;
    for (const sim::DeviationField& f : sim::deviation_fields()) {
      d[f.key] = metrics.value(f.key, nlohmann::json());
    }
    d["evaluated_cycles"] = metrics["evaluated_cycles"];
    j["deviations"] = d;
  } else {
    j["deviations"] = nullptr;
  }
  return j;
}

}  // namespace wtsim::web
