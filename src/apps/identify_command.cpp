#include "identify_command.hpp"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "wtsim/config/run_log.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/ident/identify.hpp"
#include "wtsim/io/atomic_file.hpp"
#include "wtsim/sim/identification.hpp"

namespace wtsim::apps {
namespace {

struct IdentifyCliOptions {
  std::string run;
  bool json = false;
  std::string out;
  int k0_min = 1;
  int k0_max = 8;
  double torque_quantum_nm = 0.0;
  std::string covariance = "newey-west";
  bool ignore_applied = false;
  std::string drive_file;
  std::string generator_file;
  std::string generator_mode;
  std::string scenario;
};

std::string fmt(int precision, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  return buf;
}

void print_text(const ident::Result& r, const IdentifyCliOptions& o) {
  if (!r.estimate) return;
  const ident::Estimate& e = *r.estimate;
  std::printf("%s: %zu cycles used of %zu (T = %g s), 95 %% Student-t intervals\n", o.run.c_str(),
              e.cycles, e.record_cycles, e.period_s);
  if (std::isfinite(e.k0_margin)) {
    std::printf("  k0                    %d (next best k0 = %d: residual RMS %.4g times)\n", e.k0,
                e.k0_next, e.k0_margin);
  } else {
    std::printf("  k0                    %d\n", e.k0);
  }
  std::printf("  lambda                %.6f  [%.6f, %.6f]\n", e.lambda, e.lambda_ci.low,
              e.lambda_ci.high);
  std::printf("  inertia_kgm2          %.6f  [%.6f, %.6f]\n", e.inertia_kgm2, e.inertia_ci.low,
              e.inertia_ci.high);
  std::printf("  viscous_friction_nms  %.6g  [%.6g, %.6g]\n", e.viscous_friction_nms,
              e.friction_ci.low, e.friction_ci.high);
  std::printf("  residual RMS          %.4g rad/s a cycle (%.4g N m)\n", e.residual_rms,
              e.residual_torque_rms_nm);
}

int run_identify(const IdentifyCliOptions& o) {
  if (!(o.torque_quantum_nm >= 0.0) || !std::isfinite(o.torque_quantum_nm)) {
    throw std::runtime_error("--torque-quantum-nm " + fmt(6, o.torque_quantum_nm) +
                             ": expected a number >= 0");
  }
  const bool bus_files = !o.drive_file.empty() || !o.scenario.empty();
  std::vector<ident::CycleSample> samples;
  if (config::is_candump_log(o.run)) {
    if (!bus_files) {
      throw std::runtime_error(o.run +
                               ": a candump log; decoding it needs the drive file (--drive-file, "
                               "with --generator-file) or the scenario (--scenario)");
    }
    config::CandumpNodes nodes =
        o.scenario.empty()
            ? config::candump_nodes_of_drive_files(o.drive_file, o.generator_file)
            : config::candump_nodes_of_scenario(config::load_scenario(o.scenario).can, o.scenario);
    if (!o.generator_mode.empty()) {
      nodes.generator_mode = *bench::parse_generator_mode(o.generator_mode);
      if (nodes.generator_mode != bench::GeneratorMode::kNone && !nodes.generator) {
        throw std::runtime_error("--generator-mode " + o.generator_mode +
                                 ": no generator file (--generator-file)");
      }
    }
    samples = config::read_candump_log(o.run, nodes, !o.ignore_applied);
  } else {
    if (bus_files || !o.generator_mode.empty()) {
      throw std::runtime_error(o.run +
                               ": not a candump log (a telemetry CSV?): --drive-file, "
                               "--generator-file, --generator-mode and --scenario are for one");
    }
    samples = config::read_telemetry_csv(o.run, o.torque_quantum_nm, !o.ignore_applied);
  }
  ident::IdentifyOptions io;
  io.k0_min = o.k0_min;
  io.k0_max = o.k0_max;
  io.covariance = o.covariance == "ols" ? ident::Covariance::kOls : ident::Covariance::kNeweyWest;
  const ident::Result r = ident::identify(samples, io);
  if (r.refusal == ident::Refusal::kBadInput) {
    throw std::runtime_error(o.run + ": " + r.reason);
  }
  if (o.json) {
    std::cout << sim::identify_json(r, o.run, o.k0_min, o.torque_quantum_nm, o.covariance).dump(2)
              << '\n';
  } else {
    print_text(r, o);
  }
  if (!r.ok()) {
    std::cerr << "wtsim identify: " << o.run << ": refused (" << ident::to_string(r.refusal)
              << "): " << r.reason << '\n';
    return 1;
  }
  if (!o.out.empty())
    io::write_file_atomically(o.out, sim::bench_fragment_yaml(*r.estimate, o.run));
  return 0;
}

}  // namespace

void add_identify_command(CLI::App& app) {
  auto o = std::make_shared<IdentifyCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "identify",
      "Identify the bench plant (k0, lambda, inertia, viscous friction) from a run's telemetry "
      "CSV or candump bus log, with confidence intervals; refuses data that cannot determine it "
      "(exit 1)");
  cmd->add_option("run", o->run,
                  "telemetry CSV (wtsim simulate --out, wtsim-controller --telemetry), or a "
                  "candump -L log of the bus (told apart by content), decoded with the drive "
                  "files")
      ->required();
  auto* df = cmd->add_option("--drive-file", o->drive_file,
                             "a candump log's drive file (node id, units; default PDO layout)");
  auto* gf = cmd->add_option("--generator-file", o->generator_file,
                             "a candump log's generator drive file (default: no generator)");
  cmd->add_option("--generator-mode", o->generator_mode,
                  "a candump log's generator: commanded (its RPDO1 target is subtracted; the "
                  "default with --generator-file), measured (its TPDO1 torque actual) or none")
      ->check(CLI::IsMember({"commanded", "measured", "none"}));
  auto* sc = cmd->add_option("--scenario", o->scenario,
                             "a candump log's scenario: its can.drive_file, can.generator_file "
                             "and can.generator_mode");
  sc->excludes(df)->excludes(gf);
  gf->needs(df);
  cmd->add_flag("--json", o->json, "print the estimate as one JSON object");
  cmd->add_option("--out", o->out,
                  "write the bench as identified as a YAML fragment (bench: delay.k0, "
                  "delay.lambda, inertia_kgm2, viscous_friction_nms)");
  cmd->add_option("--k0-min", o->k0_min, "smallest candidate k0")
      ->check(CLI::Range(0, 62))
      ->capture_default_str();
  cmd->add_option("--k0-max", o->k0_max, "largest candidate k0")
      ->check(CLI::Range(0, 62))
      ->capture_default_str();
  cmd->add_option("--torque-quantum-nm", o->torque_quantum_nm,
                  "regress on the drive and generator torques rounded to this step, as the wire "
                  "carries them (CANopen: rated torque / 1000, 0.1 N m for the emulated drives); "
                  "0: the command as computed")
      ->capture_default_str();
  cmd->add_option("--covariance", o->covariance,
                  "the coefficients' covariance behind the intervals: newey-west (robust to the "
                  "correlated equation error of quantised torques) or ols")
      ->check(CLI::IsMember({"newey-west", "ols"}))
      ->capture_default_str();
  cmd->add_flag("--ignore-applied-torque", o->ignore_applied,
                "do not check the commands against the drives' reported torque "
                "(applied_torque_nm), e.g. a drive whose torque actual is a noisy measurement");
  cmd->callback([o] {
    const int rc = run_identify(*o);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace wtsim::apps
