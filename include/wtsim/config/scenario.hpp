#pragma once
// A scenario: bench, compensation, turbine, input, wind; read from YAML with --set overrides.
// The one loader of scenario files, shared by simulate, campaign and the real-time programs.

#include <yaml-cpp/yaml.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "wtsim/control/controller_core.hpp"
#include "wtsim/model/turbine.hpp"
#include "wtsim/model/wind.hpp"

namespace wtsim::config {

struct Scenario {
  std::string source;  // file it was read from
  double duration_s = 60.0;
  control::ControllerConfig controller;  // design (bench + multiple), strategy, input
  double viscous_friction_nms = 0.0;
  double substep_s = 1e-3;
  std::optional<double> initial_speed_radps;
  model::TurbineParams turbine;
  std::string turbine_file;
  model::WindConfig wind;
  double reference_step_s = 0.01;
  double settle_s = 5.0;
  double hf_cutoff_hz = 1.0;
  double divergence_speed_radps = 1000.0;
};

// Throws ConfigError (file:line:column: key ...) on any invalid or unknown key.
Scenario load_scenario(const std::string& path, const std::vector<std::string>& sets = {});
// The same from an already-parsed document (campaigns apply their overrides to it).
Scenario read_scenario(const YAML::Node& root, const std::string& path,
                       const std::map<std::string, std::string>& overridden);
model::TurbineParams load_turbine(const std::string& path);

}  // namespace wtsim::config
