#include "analyze_command.hpp"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "wtsim/control/analysis.hpp"
#include "wtsim/control/deviation_table.hpp"
#include "wtsim/io/atomic_file.hpp"

namespace wtsim::apps {
namespace {

struct AnalyzeOptions {
  int k0 = 4;
  double lambda0 = 0.5;
  double period_s = 0.04;
  double inertia = 0.72;
  std::vector<double> multiples{2.5, 10.0};
  bool json = false;
  std::string deviation_csv;
  double deviation_frequency_hz = 1.0;
  std::vector<double> deviation_multiples;
};

std::string format_pole(std::complex<double> p) {
  char buf[64];
  const double re = std::abs(p.real()) < 1e-15 ? 0.0 : p.real();
  const double im = std::abs(p.imag()) < 1e-15 ? 0.0 : p.imag();
  if (im == 0.0) {
    std::snprintf(buf, sizeof buf, "%.6g", re);
  } else {
    std::snprintf(buf, sizeof buf, "%.6g%+.6gj", re, im);
  }
  return buf;
}

int run_analyze(const AnalyzeOptions& o) {
  model::CompensationDesign base;
  base.period_s = o.period_s;
  base.shaft_inertia_kgm2 = o.inertia;
  base.delay_cycles = o.k0;
  base.delay_fraction = o.lambda0;
  base.multiple = 1.0;
  model::validate(base);
  for (double m : o.multiples) {
    model::CompensationDesign d = base;
    d.multiple = m;
    model::validate(d);
  }
  if (!std::isfinite(o.deviation_frequency_hz) || o.deviation_frequency_hz <= 0.0 ||
      o.deviation_frequency_hz >= 0.5 / o.period_s) {
    throw model::ParameterError("invalid --deviation-frequency-hz " +
                                std::to_string(o.deviation_frequency_hz) +
                                ": expected a frequency in (0, 1/(2T)) Hz");
  }

  const double limit = control::conventional_stability_limit(o.k0, o.lambda0);
  std::vector<control::StrategyReport> reports;
  for (double m : o.multiples) {
    model::CompensationDesign d = base;
    d.multiple = m;
    for (control::StrategyKind kind : control::kAllStrategies) {
      reports.push_back(control::analyze_strategy(kind, d));
    }
  }
  if (!o.deviation_csv.empty()) {
    io::write_file_atomically(
        o.deviation_csv,
        control::deviation_table_csv(base, o.deviation_frequency_hz, o.deviation_multiples));
  }

  if (o.json) {
    nlohmann::json j;
    j["period_s"] = o.period_s;
    j["shaft_inertia_kgm2"] = o.inertia;
    j["k0"] = o.k0;
    j["lambda0"] = o.lambda0;
    j["conventional_stability_limit"] = limit;
    j["strategies"] = nlohmann::json::array();
    for (const auto& r : reports) {
      nlohmann::json poles = nlohmann::json::array();
      for (const auto& p : r.poles) poles.push_back({{"re", p.real()}, {"im", p.imag()}});
      j["strategies"].push_back({{"name", std::string(control::to_string(r.kind))},
                                 {"multiple", r.multiple},
                                 {"max_pole_modulus", r.max_pole_modulus},
                                 {"stable", r.stable},
                                 {"dc_gain", r.dc_gain},
                                 {"dc_gain_target", r.dc_gain_target},
                                 {"poles", poles}});
    }
    if (!o.deviation_csv.empty()) j["deviation_csv"] = o.deviation_csv;
    std::cout << j.dump(2) << '\n';
    return 0;
  }

  std::printf("bench: T = %g s, J_s = %g kg m^2, delay (k0, lambda0) = (%d, %g)\n", o.period_s,
              o.inertia, o.k0, o.lambda0);
  std::printf(
      "conventional stability limit M* = %.10g (largest M with all closed-loop poles of\n"
      "  z^%d + (M-1)(%g z + %g) inside the unit circle)\n\n",
      limit, o.k0 + 2, 1.0 - o.lambda0, o.lambda0);
  std::printf("%-13s %7s %12s %-8s %14s %14s\n", "strategy", "M", "max|pole|", "stable",
              "DC gain a/dT", "1/J_t");
  for (const auto& r : reports) {
    std::printf("%-13s %7g %12.6f %-8s %14.6g %14.6g\n",
                std::string(control::to_string(r.kind)).c_str(), r.multiple, r.max_pole_modulus,
                r.stable ? "yes" : "NO", r.dc_gain, r.dc_gain_target);
  }
  std::printf("\nclosed-loop poles\n");
  for (const auto& r : reports) {
    std::string line;
    int at_origin = 0;
    for (const auto& p : r.poles) {
      if (std::abs(p) == 0.0) {
        ++at_origin;
        continue;
      }
      line += (line.empty() ? "" : "  ") + format_pole(p);
    }
    if (at_origin > 0) {
      line += (line.empty() ? "" : "  ") + std::string("0 (x") + std::to_string(at_origin) + ")";
    }
    std::printf("  %-13s M = %-6g %s\n", std::string(control::to_string(r.kind)).c_str(),
                r.multiple, line.c_str());
  }
  if (!o.deviation_csv.empty()) {
    std::printf("\ndeviation table (Fig. 4, %g Hz unit sine) written to %s\n",
                o.deviation_frequency_hz, o.deviation_csv.c_str());
  }
  return 0;
}

}  // namespace

void add_analyze_command(CLI::App& app) {
  auto opts = std::make_shared<AnalyzeOptions>();
  CLI::App* cmd =
      app.add_subcommand("analyze",
                         "Closed-loop poles, stability and DC gain of every strategy, and the "
                         "conventional strategy's stability limit M*(k0, lambda0)");
  cmd->add_option("--k0", opts->k0, "integer part of the command delay, in cycles")
      ->capture_default_str();
  cmd->add_option("--lambda", opts->lambda0, "fractional part of the command delay, [0, 1)")
      ->capture_default_str();
  cmd->add_option("--multiple", opts->multiples, "inertia compensation multiples M (>= 1)")
      ->expected(1, -1)
      ->capture_default_str();
  cmd->add_option("--period-s", opts->period_s, "controller period T in seconds")
      ->capture_default_str();
  cmd->add_option("--inertia-kgm2", opts->inertia, "bench shaft inertia J_s")
      ->capture_default_str();
  cmd->add_flag("--json", opts->json, "print one JSON object instead of tables");
  cmd->add_option("--deviation-csv", opts->deviation_csv,
                  "write the corrector's and suppressor's acceleration deviation against M "
                  "under a unit sinusoidal Delta T (paper Fig. 4) to this CSV file");
  cmd->add_option("--deviation-frequency-hz", opts->deviation_frequency_hz,
                  "frequency of the unit sinusoid for --deviation-csv")
      ->capture_default_str();
  cmd->add_option("--deviation-multiples", opts->deviation_multiples,
                  "multiples for --deviation-csv (default 1, 1.5, ..., 20)");
  cmd->callback([opts] {
    const int rc = run_analyze(*opts);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace wtsim::apps
