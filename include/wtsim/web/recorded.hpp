#pragma once
// A finished run as the operator page shows it: its points and its status, from what was
// recorded (the telemetry, the metrics the run's summary holds).

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "wtsim/sim/offline_bench.hpp"
#include "wtsim/web/live.hpp"

namespace wtsim::web {

// t's records beside its references (none where t has none) and, when given, a prediction's
// speed (the offline bench's run of the same scenario, cycle by cycle).
std::vector<Point> points_of(const sim::Telemetry& t, const sim::Telemetry* predicted = nullptr);

// {"mode": "run", "state": "recorded", "title", "time_s", "cycles", "feedback_missing" (cycles
// on held feedback), "fault": null or {"cause", "at_s"} (the first faulted record's), "outcome"
// and "deviations" (metrics' deviation fields, sim::deviation_fields' keys; null without
// metrics), "references" (whether t has them)}. metrics: sim::Metrics' JSON, or null.
nlohmann::json recorded_status(const sim::Telemetry& t, const nlohmann::json& metrics,
                               const std::string& title);

}  // namespace wtsim::web
