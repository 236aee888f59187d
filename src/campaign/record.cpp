// A finished run's record (result.json): the one codec both for writing and for reading back.

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "wtsim/campaign/campaign.hpp"

namespace wtsim::campaign {

using nlohmann::json;

namespace {
json optional_json(const std::optional<double>& v) {
  return v ? json(*v) : json(nullptr);
}
}  // namespace

PlantRecord plant_record(const config::Scenario& s) {
  // The emulator holds the delay as (k0 + lambda0) T, lambda0 in [0, 1): split back, a quotient
  // a rounding error below an integer counting as that integer.
  const double cycles = s.emulator.delay_s / s.controller.design.period_s;
  PlantRecord p;
  p.k0 = static_cast<int>(std::floor(cycles + 1e-9));
  p.lambda = std::max(0.0, std::round((cycles - p.k0) * 1e9) / 1e9);
  p.inertia_kgm2 = s.emulator.inertia_kgm2;
  return p;
}

std::string design_label(const RunRecord& r) {
  const sim::Metrics& m = r.metrics;
  if (m.tuning && m.tuning->mode != "configured") return m.tuning->mode;
  const bool matched = r.plant && r.plant->k0 == r.k0 &&
                       std::abs(r.plant->lambda - r.lambda) < 1e-6 &&
                       std::abs(r.plant->inertia_kgm2 - r.inertia_kgm2) <= 1e-9 * r.inertia_kgm2;
  return matched ? "matched" : "configured";
}

const sim::EstimateRecord* identified(const RunRecord& r) {
  if (!r.metrics.tuning) return nullptr;
  const sim::Tuning& t = *r.metrics.tuning;
  if (t.identification) return &*t.identification;
  return t.estimate ? &*t.estimate : nullptr;
}

RunRecord make_record(const Run& r, const sim::Metrics& m, double wall_s) {
  const control::ControllerConfig& c = r.scenario.controller;
  RunRecord rec;
  rec.id = r.id;
  rec.group = r.group;
  rec.description = r.description;
  rec.fingerprint = r.fingerprint;
  rec.params = r.params;
  rec.strategy = std::string(control::to_string(c.strategy));
  rec.multiple = c.design.multiple;
  rec.k0 = c.design.delay_cycles;
  rec.lambda = c.design.delay_fraction;
  rec.period_s = c.design.period_s;
  rec.inertia_kgm2 = c.design.shaft_inertia_kgm2;
  rec.plant = plant_record(r.scenario);
  rec.input = c.input == control::ControllerConfig::Input::kWind ? "wind" : "torque_sine";
  rec.duration_s = r.scenario.duration_s;
  rec.metrics = m;
  rec.wall_s = wall_s;
  rec.telemetry = "runs/" + r.id + "/telemetry.csv";
  if (c.input == control::ControllerConfig::Input::kWind) {
    rec.published_source = r.scenario.turbine.published_source;
    rec.published = r.scenario.turbine.published;
  }
  return rec;
}

void to_json(json& j, const RunRecord& r) {
  j = json::object();
  j["id"] = r.id;
  j["group"] = r.group;
  j["description"] = r.description;
  j["fingerprint"] = r.fingerprint;
  json& p = j["params"] = json::object();
  for (const auto& [k, v] : r.params) p[k] = v;
  j["strategy"] = r.strategy;
  j["multiple"] = r.multiple;
  j["k0"] = r.k0;
  j["lambda"] = r.lambda;
  j["period_s"] = r.period_s;
  j["inertia_kgm2"] = r.inertia_kgm2;
  if (r.plant) {
    j["plant"] = {
        {"k0", r.plant->k0}, {"lambda", r.plant->lambda}, {"inertia_kgm2", r.plant->inertia_kgm2}};
  } else {
    j["plant"] = nullptr;
  }
  j["design"] = design_label(r);  // derived: not read back
  j["input"] = r.input;
  j["duration_s"] = r.duration_s;
  j["metrics"] = r.metrics;
  j["wall_s"] = r.wall_s;
  j["telemetry"] = r.telemetry;
  if (r.published.empty()) {
    j["published"] = nullptr;
  } else {
    json states = json::array();
    for (const model::TurbineParams::PublishedState& st : r.published) {
      states.push_back({{"wind_mps", st.wind_mps},
                        {"rotor_rpm", st.rotor_rpm},
                        {"pitch_deg", st.pitch_deg},
                        {"power_kw", st.power_kw}});
    }
    j["published"] = {{"source", r.published_source}, {"steady_states", states}};
  }
  if (!r.realtime) {
    j["realtime"] = nullptr;
    return;
  }
  const RealtimeRecord& t = *r.realtime;
  j["realtime"] = {{"interface", t.interface},
                   {"emulator", t.emulator},
                   {"controller_exit", t.controller_exit},
                   {"wakeup_p50_us", t.wakeup_p50_us},
                   {"wakeup_p99_us", t.wakeup_p99_us},
                   {"wakeup_max_us", t.wakeup_max_us},
                   {"sync_to_command_p99_us", t.sync_to_command_p99_us},
                   {"overruns", t.overruns},
                   {"feedback_missing", t.feedback_missing},
                   {"bus_errors", t.bus_errors},
                   {"telemetry_dropped", t.telemetry_dropped},
                   {"prediction_rms_radps", optional_json(t.prediction_rms_radps)},
                   {"prediction_peak_radps", optional_json(t.prediction_peak_radps)},
                   {"prediction_cycles", t.prediction_cycles},
                   {"prediction_missing", t.prediction_missing}};
}

void from_json(const json& j, RunRecord& r) {
  r.id = j.at("id").get<std::string>();
  r.group = j.at("group").get<std::string>();
  r.description = j.at("description").get<std::string>();
  r.fingerprint = j.at("fingerprint").get<std::string>();
  r.params.clear();
  for (const auto& [k, v] : j.at("params").items()) r.params.emplace_back(k, v.get<std::string>());
  r.strategy = j.at("strategy").get<std::string>();
  r.multiple = j.at("multiple").get<double>();
  r.k0 = j.at("k0").get<int>();
  r.lambda = j.at("lambda").get<double>();
  r.period_s = j.at("period_s").get<double>();
  r.inertia_kgm2 = j.at("inertia_kgm2").get<double>();
  r.plant.reset();
  if (j.contains("plant") && !j.at("plant").is_null()) {  // absent in results before it
    const json& p = j.at("plant");
    r.plant = PlantRecord{p.at("k0").get<int>(), p.at("lambda").get<double>(),
                          p.at("inertia_kgm2").get<double>()};
  }
  r.input = j.at("input").get<std::string>();
  r.duration_s = j.at("duration_s").get<double>();
  r.metrics = j.at("metrics").get<sim::Metrics>();
  r.wall_s = j.at("wall_s").get<double>();
  r.telemetry = j.at("telemetry").get<std::string>();
  r.published_source.clear();
  r.published.clear();
  if (j.contains("published") && !j.at("published").is_null()) {  // absent before it
    const json& p = j.at("published");
    r.published_source = p.at("source").get<std::string>();
    for (const json& e : p.at("steady_states")) {
      r.published.push_back({e.at("wind_mps").get<double>(), e.at("rotor_rpm").get<double>(),
                             e.at("pitch_deg").get<double>(), e.at("power_kw").get<double>()});
    }
  }
  r.realtime.reset();
  if (j.contains("realtime") && !j.at("realtime").is_null()) {  // absent before it
    const json& x = j.at("realtime");
    RealtimeRecord& t = r.realtime.emplace();
    t.interface = x.at("interface").get<std::string>();
    t.emulator = x.at("emulator").get<bool>();
    t.controller_exit = x.at("controller_exit").get<int>();
    t.wakeup_p50_us = x.at("wakeup_p50_us").get<double>();
    t.wakeup_p99_us = x.at("wakeup_p99_us").get<double>();
    t.wakeup_max_us = x.at("wakeup_max_us").get<double>();
    t.sync_to_command_p99_us = x.at("sync_to_command_p99_us").get<double>();
    t.overruns = x.at("overruns").get<std::uint64_t>();
    t.feedback_missing = x.at("feedback_missing").get<std::uint64_t>();
    t.bus_errors = x.at("bus_errors").get<std::uint64_t>();
    t.telemetry_dropped = x.at("telemetry_dropped").get<std::uint64_t>();
    const auto optional_number = [&x](const char* key) -> std::optional<double> {
      if (!x.contains(key) || x.at(key).is_null()) return std::nullopt;
      return x.at(key).get<double>();
    };
    t.prediction_rms_radps = optional_number("prediction_rms_radps");
    t.prediction_peak_radps = optional_number("prediction_peak_radps");
    t.prediction_cycles = x.at("prediction_cycles").get<std::size_t>();
    t.prediction_missing = x.value("prediction_missing", std::string());
  }
}

}  // namespace wtsim::campaign
