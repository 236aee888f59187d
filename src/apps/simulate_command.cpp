#include "simulate_command.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "wtsim/config/scenario.hpp"
#include "wtsim/io/atomic_file.hpp"
#include "wtsim/sim/identification.hpp"
#include "wtsim/sim/offline_bench.hpp"

namespace wtsim::apps {
namespace {

struct SimulateOptions {
  std::string scenario;
  std::vector<std::string> sets;
  bool json = false;
  std::string out;
};

int run_simulate(const SimulateOptions& o) {
  const config::Scenario s = config::load_scenario(o.scenario, o.sets);
  const sim::RunResult r = sim::run_offline(s);
  for (const std::string& w : r.warnings) std::cerr << "wtsim: warning: " << w << '\n';
  nlohmann::json j = r.metrics;
  j["scenario"] = o.scenario;
  j["strategy"] = std::string(control::to_string(s.controller.strategy));
  j["multiple"] = s.controller.design.multiple;
  j["initial_speed_radps"] = r.initial_speed_radps;
  if (r.spin_up) j["spin_up"] = *r.spin_up;
  if (!o.out.empty()) {
    std::filesystem::create_directories(o.out);
    io::write_file_atomically(std::filesystem::path(o.out) / "telemetry.csv",
                              sim::telemetry_csv(r.telemetry));
    io::write_file_atomically(std::filesystem::path(o.out) / "summary.json", j.dump(2) + "\n");
    if (r.identification) {  // the identification window, as wtsim identify would see it
      const std::filesystem::path dir(o.out);
      const control::ExcitationConfig& x = s.controller.excitation;
      char window[96];
      const sim::Metrics& m = r.metrics;
      const double end = m.tuning && m.tuning->window_end_s ? *m.tuning->window_end_s : x.end_s();
      std::snprintf(window, sizeof window, " (its identification window, %g to %g s)", x.start_s,
                    end);
      sim::write_identification(*r.identification, (dir / "telemetry.csv").string() + window,
                                s.controller.tuning.k0_min, (dir / "identification.json").string(),
                                (dir / "identified-bench.yaml").string());
    }
  }
  if (o.json) {
    std::cout << j.dump(2) << '\n';
  } else {
    const sim::Metrics& m = r.metrics;
    char how[160];
    const std::string fault(control::to_string(m.fault));
    if (m.outcome == sim::Outcome::kTripped) {
      std::snprintf(how, sizeof how, "TRIPPED (%s) at %.2f s, stopped at %.2f s", fault.c_str(),
                    m.fault_at_s, m.stopped_at_s);
    } else if (m.outcome == sim::Outcome::kDiverged) {
      std::snprintf(how, sizeof how, "DIVERGED at %.2f s (%s)", m.stopped_at_s,
                    m.stop_reason.c_str());
    } else {
      std::snprintf(how, sizeof how, "completed within the protective limits");
    }
    std::printf("%s: strategy %s, M = %g, preview %s, %d cycles, %s\n", o.scenario.c_str(),
                std::string(control::to_string(s.controller.strategy)).c_str(),
                s.controller.design.multiple, m.preview.c_str(), m.cycles, how);
    if (r.spin_up) {
      const canopen::SpeedReport& u = *r.spin_up;
      std::printf(
          "  from rest: spin-up (%s) from %.3f to %.3f rad/s in %.2f s, torque step at the "
          "switch %.3f N m\n",
          u.mode == canopen::kModeCsv  ? "CSV"
          : u.mode == canopen::kModePv ? "PV"
                                       : "none",
          u.start_speed_radps, u.speed_at_t0_radps, static_cast<double>(u.spin_up_ns) * 1e-9,
          u.preset_torque_nm - u.holding_torque_nm);
    }
    if (!m.deviations) {
      std::printf("  no deviation metrics: the run stopped before its metrics window\n");
      return 0;
    }
    const sim::Deviations& v = *m.deviations;
    auto rel = [](const std::optional<double>& x) { return x ? *x : std::nan(""); };
    std::printf(
        "  acceleration deviation RMS  %.6g rad/s^2 (%.4g of the reference's RMS); "
        "raw %.6g (%.4g)\n",
        v.acc_dev_rms, rel(v.acc_dev_rms_rel), v.acc_dev_rms_raw, rel(v.acc_dev_rms_rel_raw));
    std::printf("  speed deviation RMS         %.6g rad/s; raw %.6g\n", v.speed_dev_rms_radps,
                v.speed_dev_rms_radps_raw);
    std::printf("  held against the %s reference (%s)\n", m.reference.c_str(),
                m.reference == "raw" ? "the undelayed turbine: preview"
                                     : "the turbine delayed by the command delay");
    std::printf("  HF speed fluctuation RMS    %.6g rad/s (reference %.6g)\n",
                v.hf_speed_fluct_rms_radps, v.ref_hf_speed_fluct_rms_radps);
  }
  return 0;
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* cmd = app.add_subcommand("simulate", "Run one scenario on the offline bench");
  cmd->add_option("scenario", o->scenario, "scenario YAML file")->required();
  cmd->add_option("--set", o->sets, "override a key: --set bench.delay.k0=3 (repeatable)");
  cmd->add_flag("--json", o->json, "print the metrics as one JSON object");
  cmd->add_option("--out", o->out,
                  "write telemetry.csv and summary.json to this directory (and, with an "
                  "identification block, identification.json and, when determined, "
                  "identified-bench.yaml)");
  cmd->callback([o] {
    if (run_simulate(*o) != 0) throw CLI::RuntimeError(1);
  });
}

}  // namespace wtsim::apps
