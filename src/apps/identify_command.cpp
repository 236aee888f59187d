#include "identify_command.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "wtsim/control/controller_core.hpp"
#include "wtsim/io/atomic_file.hpp"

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
};

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> f;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      f.push_back(line.substr(start));
      return f;
    }
    f.push_back(line.substr(start, comma - start));
    start = comma + 1;
  }
}

std::string fmt(int precision, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  return buf;
}

}  // namespace

std::vector<ident::CycleSample> read_telemetry_csv(const std::string& path,
                                                   double torque_quantum_nm, bool use_applied) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw std::runtime_error(path + ": is a directory, expected a telemetry CSV file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::runtime_error(
        path + ": cannot be read (" +
        (std::filesystem::exists(path, ec) ? "permission denied" : "no such file") + ")");
  }
  std::string line;
  std::size_t line_no = 0;
  auto strip = [](std::string& l) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
  };
  std::string header_line;
  if (!std::getline(in, header_line)) {
    throw std::runtime_error(path + ": is empty, expected a header");
  }
  ++line_no;
  strip(header_line);
  const std::vector<std::string_view> header = split(header_line);
  auto column = [&](std::string_view name) -> std::size_t {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return i;
    }
    throw std::runtime_error(path + ":1: no column '" + std::string(name) +
                             "' in the header (expected a telemetry CSV of wtsim simulate --out "
                             "or wtsim-controller --telemetry)");
  };
  const bool quantise = torque_quantum_nm > 0.0;
  const std::size_t c_time = column("time_s"), c_speed = column("speed_radps"),
                    c_flags = column("flags");
  const std::size_t c_command = quantise ? 0 : column("command_nm");
  const std::size_t c_drive = quantise ? column("drive_torque_nm") : 0;
  const std::size_t c_generator = quantise ? column("generator_torque_nm") : 0;
  std::optional<std::size_t> c_applied;
  if (use_applied) {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == "applied_torque_nm") c_applied = i;
    }
  }

  std::vector<ident::CycleSample> samples;
  while (std::getline(in, line)) {
    ++line_no;
    strip(line);
    if (line.empty()) continue;
    const std::vector<std::string_view> f = split(line);
    const std::string where = path + ":" + std::to_string(line_no);
    if (f.size() != header.size()) {
      throw std::runtime_error(where + ": " + std::to_string(f.size()) +
                               " fields, the header has " + std::to_string(header.size()));
    }
    auto col_of = [&](std::size_t i) {  // 1-based character column of field i
      return static_cast<std::size_t>(f[i].data() - line.data()) + 1;
    };
    auto bad = [&](std::size_t i, const std::string& what) {
      return std::runtime_error(where + ":" + std::to_string(col_of(i)) + ": column '" +
                                std::string(header[i]) + "': '" + std::string(f[i]) + "' " + what);
    };
    auto number = [&](std::size_t i) {
      double v = 0.0;
      const char* b = f[i].data();
      const char* e = b + f[i].size();
      const auto r = std::from_chars(b, e, v);
      if (r.ec != std::errc() || r.ptr != e || f[i].empty()) throw bad(i, "is not a number");
      if (!std::isfinite(v)) throw bad(i, "is not a finite number");
      return v;
    };
    ident::CycleSample s;
    s.time_s = number(c_time);
    s.speed_radps = number(c_speed);
    if (quantise) {
      const double q = torque_quantum_nm;
      s.command_nm = q * std::round(number(c_drive) / q) - q * std::round(number(c_generator) / q);
    } else {
      s.command_nm = number(c_command);
    }
    if (c_applied) s.applied_nm = number(*c_applied);
    unsigned flags = 0;
    {
      const char* b = f[c_flags].data();
      const char* e = b + f[c_flags].size();
      const auto r = std::from_chars(b, e, flags);
      if (r.ec != std::errc() || r.ptr != e || f[c_flags].empty() || flags > 255) {
        throw bad(c_flags, "is not a flags byte (an integer 0..255)");
      }
    }
    s.feedback_held = (flags & control::kRecordFeedbackHeld) != 0;
    s.limited = (flags & control::kRecordLimited) != 0;
    s.faulted = (flags & control::kRecordFaulted) != 0;
    if (!samples.empty() && !(s.time_s > samples.back().time_s)) {
      throw std::runtime_error(where + ":" + std::to_string(col_of(c_time)) +
                               ": column 'time_s': " + std::string(f[c_time]) +
                               " s, not after the line before's");
    }
    samples.push_back(s);
  }
  if (in.bad()) throw std::runtime_error(path + ": read error");
  if (samples.empty()) {
    throw std::runtime_error(path + ": no cycles after the header");
  }
  return samples;
}

std::string bench_fragment_yaml(const ident::Estimate& e, const std::string& run) {
  // The scenario's ranges: lambda in [0, 1), friction >= 0.
  const double lambda = std::clamp(e.lambda, 0.0, std::nextafter(1.0, 0.0));
  const double friction = std::max(e.viscous_friction_nms, 0.0);
  char buf[2048];
  std::snprintf(buf, sizeof buf,
                "# The bench as identified by wtsim identify from %s (%zu cycles, T = %g s).\n"
                "# k0 = %d (next best k0 = %d fits %.4g times worse in residual RMS)\n"
                "# lambda %.6f, 95 %% interval [%.6f, %.6f]\n"
                "# inertia_kgm2 %.6f, 95 %% interval [%.6f, %.6f]\n"
                "# viscous_friction_nms %.6g, 95 %% interval [%.6g, %.6g]%s\n"
                "# As options: --set bench.delay.k0=%d --set bench.delay.lambda=%.9g "
                "--set bench.inertia_kgm2=%.9g --set bench.viscous_friction_nms=%.9g\n"
                "bench:\n"
                "  delay:\n"
                "    k0: %d\n"
                "    lambda: %.9g\n"
                "  inertia_kgm2: %.9g\n"
                "  viscous_friction_nms: %.9g\n",
                run.c_str(), e.cycles, e.period_s, e.k0, e.k0_next, e.k0_margin, e.lambda,
                e.lambda_ci.low, e.lambda_ci.high, e.inertia_kgm2, e.inertia_ci.low,
                e.inertia_ci.high, e.viscous_friction_nms, e.friction_ci.low, e.friction_ci.high,
                e.viscous_friction_nms < 0.0 ? " (written as 0: friction is not negative)" : "",
                e.k0, lambda, e.inertia_kgm2, friction, e.k0, lambda, e.inertia_kgm2, friction);
  return buf;
}

namespace {

nlohmann::json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json to_json(const ident::Result& r, const IdentifyCliOptions& o) {
  nlohmann::json j;
  j["run"] = o.run;
  if (r.estimate) {
    const ident::Estimate& e = *r.estimate;
    j["k0"] = e.k0;
    j["lambda"] = e.lambda;
    j["inertia_kgm2"] = e.inertia_kgm2;
    j["viscous_friction_nms"] = e.viscous_friction_nms;
    j["lambda_ci"] = {e.lambda_ci.low, e.lambda_ci.high};
    j["inertia_ci"] = {e.inertia_ci.low, e.inertia_ci.high};
    j["friction_ci"] = {e.friction_ci.low, e.friction_ci.high};
    j["k0_margin"] = finite_or_null(e.k0_margin);
    j["residual_rms"] = e.residual_rms;
    j["cycles"] = e.cycles;
    // More than the keys: how the figures came about.
    j["k0_next"] = e.k0_next;
    j["k0_log_likelihood_ratio"] = finite_or_null(e.k0_log_likelihood_ratio);
    nlohmann::json by_k0 = nlohmann::json::object();
    for (std::size_t i = 0; i < e.rms_by_k0.size(); ++i) {
      by_k0[std::to_string(o.k0_min + static_cast<int>(i))] = finite_or_null(e.rms_by_k0[i]);
    }
    j["residual_rms_by_k0"] = by_k0;
    j["residual_torque_rms_nm"] = e.residual_torque_rms_nm;
    j["lambda_se"] = e.lambda_se;
    j["inertia_se"] = e.inertia_se;
    j["friction_se"] = e.friction_se;
    j["confidence"] = 0.95;
    j["interval"] = "student-t";
    j["covariance"] = o.covariance;
    if (e.covariance == ident::Covariance::kNeweyWest) j["hac_lag"] = e.hac_lag;
    j["t_quantile"] = e.t_quantile;
    j["period_s"] = e.period_s;
    j["common_rows"] = e.common_rows;
    j["record_cycles"] = e.record_cycles;
    j["condition_number"] = finite_or_null(e.condition_number);
    j["lag_condition_number"] = finite_or_null(e.lag_condition_number);
    j["command_sd_nm"] = e.command_sd_nm;
    j["applied_mismatch_rms_nm"] =
        e.applied_mismatch_rms_nm ? nlohmann::json(*e.applied_mismatch_rms_nm) : nullptr;
    if (e.applied_shift_known) {
      j["applied_shift"] = {{"lambda", e.applied_shift_lambda},
                            {"inertia_kgm2", e.applied_shift_inertia_kgm2},
                            {"viscous_friction_nms", e.applied_shift_friction_nms}};
    }
  }
  j["excluded"] = {{"gaps", r.excluded.gaps},
                   {"held_feedback", r.excluded.held},
                   {"faulted", r.excluded.faulted},
                   {"limited", r.excluded.limited}};
  j["torque_quantum_nm"] = o.torque_quantum_nm;
  j["determined"] = r.ok();
  if (!r.ok()) {
    j["refused"] = std::string(ident::to_string(r.refusal));
    j["reason"] = r.reason;
  }
  return j;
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
  const std::vector<ident::CycleSample> samples =
      read_telemetry_csv(o.run, o.torque_quantum_nm, !o.ignore_applied);
  ident::IdentifyOptions io;
  io.k0_min = o.k0_min;
  io.k0_max = o.k0_max;
  io.covariance = o.covariance == "ols" ? ident::Covariance::kOls : ident::Covariance::kNeweyWest;
  const ident::Result r = ident::identify(samples, io);
  if (r.refusal == ident::Refusal::kBadInput) {
    throw std::runtime_error(o.run + ": " + r.reason);
  }
  if (o.json) {
    std::cout << to_json(r, o).dump(2) << '\n';
  } else {
    print_text(r, o);
  }
  if (!r.ok()) {
    std::cerr << "wtsim identify: " << o.run << ": refused (" << ident::to_string(r.refusal)
              << "): " << r.reason << '\n';
    return 1;
  }
  if (!o.out.empty()) io::write_file_atomically(o.out, bench_fragment_yaml(*r.estimate, o.run));
  return 0;
}

}  // namespace

void add_identify_command(CLI::App& app) {
  auto o = std::make_shared<IdentifyCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "identify",
      "Identify the bench plant (k0, lambda, inertia, viscous friction) from a run's telemetry "
      "CSV, with confidence intervals; refuses data that cannot determine it (exit 1)");
  cmd->add_option("run", o->run,
                  "telemetry CSV (wtsim simulate --out, wtsim-controller "
                  "--telemetry)")
      ->required();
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
