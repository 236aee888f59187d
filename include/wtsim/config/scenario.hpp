#pragma once
// A scenario: bench, compensation, turbine, input, wind; read from YAML with --set overrides.
// The one loader of scenario files, shared by simulate, campaign and the real-time programs.

#include <yaml-cpp/yaml.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "wtsim/can/codec.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/emulator/emulator_core.hpp"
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
  // The offline bus: true runs every frame through the CAN codec (its quantization included),
  // false passes messages as they are (the algorithm alone).
  bool bus_codec = true;
  can::CodecConfig can;
  emulator::EmulatorConfig emulator;  // watchdog, limits, faults (mechanics from plant)
  // The emulated bench as it is, where it differs from what the compensation was designed for
  // (bench.*): the plant key, for mismatch studies. Defaults to the design values.
  struct Plant {
    double inertia_kgm2 = 0.72;
    int k0 = 4;
    double lambda = 0.5;
  } plant;
  struct Realtime {
    int priority = 80;                 // SCHED_FIFO priority
    int cpu = -1;                      // CPU to pin the cyclic thread to; -1: none
    double feedback_timeout_s = 0.01;  // how long a cycle waits for its feedback
    int max_consecutive_overruns = 5;  // then the controller trips and stops
    int telemetry_ring = 4096;         // records buffered between the RT thread and the writer
  } realtime;
};

// The operating point a run starts from: bench.initial_speed_radps, or the MPPT speed at the
// first wind sample; and the steady-state net torque there.
struct OperatingPoint {
  double speed_radps;
  double torque_nm;
};
OperatingPoint initial_operating_point(const Scenario& s);
// The emulator's configuration for this scenario, starting at op.
emulator::EmulatorConfig emulator_config(const Scenario& s, const OperatingPoint& op);

// The emulated plant's command delay, (plant.k0 + plant.lambda) T.
double plant_delay_s(const Scenario& s);

// Throws ConfigError (file:line:column: key ...) on any invalid or unknown key.
Scenario load_scenario(const std::string& path, const std::vector<std::string>& sets = {});
// The same from an already-parsed document (campaigns apply their overrides to it).
Scenario read_scenario(const YAML::Node& root, const std::string& path,
                       const std::map<std::string, std::string>& overridden);
model::TurbineParams load_turbine(const std::string& path);

}  // namespace wtsim::config
