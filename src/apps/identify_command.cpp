#include "identify_command.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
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

#include "wtsim/config/drive_file.hpp"
#include "wtsim/config/scenario.hpp"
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
  std::string drive_file;
  std::string generator_file;
  std::string generator_mode;
  std::string scenario;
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

namespace {

// One `candump -L` line: "(sec.frac) iface ID#DATA" (also ID#R, ID##<flags>DATA).
struct LogFrame {
  std::int64_t sec = 0;
  double frac = 0.0;  // the fraction of a second
  std::uint32_t id = 0;
  bool extended = false;
  bool rtr = false;
  std::vector<std::uint8_t> data;
};

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Why the line is not a candump -L frame (empty: it is).
std::string parse_candump_line(std::string_view line, LogFrame& f) {
  auto next_token = [&line]() {
    while (!line.empty() && (line.front() == ' ' || line.front() == '\t')) line.remove_prefix(1);
    std::size_t n = 0;
    while (n < line.size() && line[n] != ' ' && line[n] != '\t') ++n;
    std::string_view t = line.substr(0, n);
    line.remove_prefix(n);
    return t;
  };
  const std::string_view ts = next_token();
  if (ts.size() < 4 || ts.front() != '(' || ts.back() != ')') {
    return "expected a candump -L line \"(seconds.fraction) interface ID#DATA\"";
  }
  const std::string_view num = ts.substr(1, ts.size() - 2);
  const std::size_t dot = num.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 == num.size()) {
    return "timestamp '" + std::string(ts) + "': expected (seconds.fraction)";
  }
  {
    const char* b = num.data();
    const char* e = b + dot;
    const auto r = std::from_chars(b, e, f.sec);
    if (r.ec != std::errc() || r.ptr != e || f.sec < 0) {
      return "timestamp '" + std::string(ts) + "': expected (seconds.fraction)";
    }
    double scale = 0.1;
    f.frac = 0.0;
    for (char c : num.substr(dot + 1)) {
      if (c < '0' || c > '9') return "timestamp '" + std::string(ts) + "': expected digits";
      f.frac += (c - '0') * scale;
      scale /= 10.0;
    }
  }
  if (next_token().empty()) return "no interface after the timestamp";
  const std::string_view fr = next_token();
  const std::size_t hash = fr.find('#');
  if (hash == std::string_view::npos) {
    return "frame '" + std::string(fr) + "': expected ID#DATA";
  }
  const std::string_view id = fr.substr(0, hash);
  if (id.size() != 3 && id.size() != 8) {
    return "frame '" + std::string(fr) + "': expected a 3 (standard) or 8 (extended) hex digit id";
  }
  f.id = 0;
  for (char c : id) {
    const int d = hex_digit(c);
    if (d < 0) return "frame '" + std::string(fr) + "': the id is not hex";
    f.id = f.id * 16 + static_cast<std::uint32_t>(d);
  }
  f.extended = id.size() == 8;
  if (!f.extended && f.id > 0x7FF) return "frame '" + std::string(fr) + "': id above 0x7FF";
  std::string_view data = fr.substr(hash + 1);
  f.rtr = false;
  f.data.clear();
  if (!data.empty() && (data.front() == 'R' || data.front() == 'r')) {
    f.rtr = true;
    return {};
  }
  std::size_t max_len = 8;
  if (!data.empty() && data.front() == '#') {  // CAN FD: a flags nibble, then up to 64 bytes
    if (data.size() < 2 || hex_digit(data[1]) < 0) {
      return "frame '" + std::string(fr) + "': expected ID##<flags>DATA";
    }
    data.remove_prefix(2);
    max_len = 64;
  }
  if (data.size() % 2 != 0) {
    return "frame '" + std::string(fr) + "': odd number of data hex digits";
  }
  for (std::size_t i = 0; i < data.size(); i += 2) {
    const int hi = hex_digit(data[i]);
    const int lo = hex_digit(data[i + 1]);
    if (hi < 0 || lo < 0) return "frame '" + std::string(fr) + "': the data is not hex";
    f.data.push_back(static_cast<std::uint8_t>(hi * 16 + lo));
  }
  if (f.data.size() > max_len) {
    return "frame '" + std::string(fr) + "': more than " + std::to_string(max_len) + " data bytes";
  }
  return {};
}

std::string hex_id(std::uint32_t id) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%03X", static_cast<unsigned>(id));
  return buf;
}

void check_default_mapping(const canopen::NodePlan& p, const std::string& what) {
  if (!p.pdo_mapping.configure) return;
  const bool same =
      std::equal(p.pdo_mapping.rpdo1.begin(), p.pdo_mapping.rpdo1.end(),
                 canopen::kDefaultRpdo1Mapping.begin(), canopen::kDefaultRpdo1Mapping.end()) &&
      std::equal(p.pdo_mapping.tpdo1.begin(), p.pdo_mapping.tpdo1.end(),
                 canopen::kDefaultTpdo1Mapping.begin(), canopen::kDefaultTpdo1Mapping.end());
  if (!same) {
    throw std::runtime_error(
        what + " (node " + std::to_string(p.node_id) +
        "): its pdo_mapping is configured otherwise than the default layout (RPDO1 controlword "
        "+ target torque, TPDO1 statusword + velocity actual + torque actual); wtsim identify "
        "decodes a candump log by the default layout only");
  }
}

std::uint16_t le_u16(const std::vector<std::uint8_t>& d, std::size_t i) {
  return static_cast<std::uint16_t>(d[i] | (d[i + 1] << 8));
}
std::int32_t le_i32(const std::vector<std::uint8_t>& d, std::size_t i) {
  const std::uint32_t u =
      static_cast<std::uint32_t>(d[i]) | (static_cast<std::uint32_t>(d[i + 1]) << 8) |
      (static_cast<std::uint32_t>(d[i + 2]) << 16) | (static_cast<std::uint32_t>(d[i + 3]) << 24);
  return static_cast<std::int32_t>(u);
}

}  // namespace

bool is_candump_log(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    LogFrame f;
    return parse_candump_line(line, f).empty();
  }
  return false;
}

std::vector<ident::CycleSample> read_candump_log(const std::string& path, const CandumpNodes& nodes,
                                                 bool use_applied) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw std::runtime_error(path + ": is a directory, expected a candump log");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::runtime_error(
        path + ": cannot be read (" +
        (std::filesystem::exists(path, ec) ? "permission denied" : "no such file") + ")");
  }
  check_default_mapping(nodes.drive, nodes.drive_label);
  const bool with_gen =
      nodes.generator.has_value() && nodes.generator_mode != bench::GeneratorMode::kNone;
  const bool gen_commanded = with_gen && nodes.generator_mode == bench::GeneratorMode::kCommanded;
  if (with_gen) check_default_mapping(*nodes.generator, nodes.generator_label);
  const std::uint32_t drive_id = nodes.drive.node_id;
  const std::uint32_t gen_id = with_gen ? nodes.generator->node_id : 0;

  // The cycle being read: what arrived since its SYNC.
  struct Cycle {
    std::int64_t sec = 0;
    double frac = 0.0;
    std::optional<double> speed, drive_actual, gen_actual, drive_target, gen_target;
    bool not_enabled = false;
  };
  std::vector<ident::CycleSample> samples;
  std::optional<Cycle> cur;
  std::int64_t epoch = 0;
  double last_speed = 0.0;
  std::size_t drive_tpdos = 0, drive_rpdos = 0, gen_pdos = 0;
  auto close = [&]() {
    if (!cur) return;
    ident::CycleSample s;
    s.time_s = static_cast<double>(cur->sec - epoch) + cur->frac;
    s.feedback_held = !cur->speed;
    s.speed_radps = cur->speed.value_or(last_speed);
    last_speed = s.speed_radps;
    const bool have_command = cur->drive_target && (!gen_commanded || cur->gen_target) &&
                              (!with_gen || gen_commanded || cur->gen_actual);
    if (have_command) {
      double gen = 0.0;
      if (gen_commanded) {
        gen = *cur->gen_target;
      } else if (with_gen) {
        gen = *cur->gen_actual;
      }
      s.command_nm = *cur->drive_target - gen;
    }
    s.faulted = !have_command || cur->not_enabled;
    if (use_applied && cur->drive_actual && (!with_gen || cur->gen_actual)) {
      s.applied_nm = *cur->drive_actual - (with_gen ? *cur->gen_actual : 0.0);
    }
    samples.push_back(s);
  };

  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    const std::string where = path + ":" + std::to_string(line_no);
    LogFrame f;
    if (const std::string why = parse_candump_line(line, f); !why.empty()) {
      throw std::runtime_error(where + ": " + why);
    }
    if (f.extended || f.rtr) continue;
    if (f.id == 0x080) {
      if (!cur && samples.empty()) epoch = f.sec;
      close();
      cur = Cycle{};
      cur->sec = f.sec;
      cur->frac = f.frac;
      const double t = static_cast<double>(f.sec - epoch) + f.frac;
      if (!samples.empty() && !(t > samples.back().time_s)) {
        throw std::runtime_error(where + ": SYNC at " + fmt(17, t) +
                                 " s (from the first), not after the one before");
      }
      continue;
    }
    const bool drive_tpdo = f.id == 0x180 + drive_id, drive_rpdo = f.id == 0x200 + drive_id;
    const bool gen_tpdo = with_gen && f.id == 0x180 + gen_id;
    const bool gen_rpdo = gen_commanded && f.id == 0x200 + gen_id;
    if (!(drive_tpdo || drive_rpdo || gen_tpdo || gen_rpdo)) continue;
    const canopen::NodePlan& plan = (drive_tpdo || drive_rpdo) ? nodes.drive : *nodes.generator;
    const std::string who = std::string(drive_tpdo || drive_rpdo ? "the drive" : "the generator") +
                            " (node " + std::to_string(plan.node_id) + ")";
    const bool tpdo = drive_tpdo || gen_tpdo;
    const std::size_t want = tpdo ? 8 : 4;
    if (f.data.size() != want) {
      throw std::runtime_error(where + ": " + (tpdo ? "TPDO1 " : "RPDO1 ") + hex_id(f.id) + " of " +
                               who + " has " + std::to_string(f.data.size()) +
                               " bytes, the default layout " + std::to_string(want));
    }
    if (drive_tpdo) ++drive_tpdos;
    if (drive_rpdo) ++drive_rpdos;
    if (gen_tpdo || gen_rpdo) ++gen_pdos;
    if (!cur) continue;  // before the first SYNC
    if (tpdo) {
      const double torque = plan.units.torque_nm(static_cast<std::int16_t>(le_u16(f.data, 6)));
      if (drive_tpdo && !cur->speed) {
        cur->speed = plan.units.velocity_radps(le_i32(f.data, 2));
        cur->drive_actual = torque;
      } else if (gen_tpdo && !cur->gen_actual) {
        cur->gen_actual = torque;
      }
    } else {
      std::optional<double>& target = drive_rpdo ? cur->drive_target : cur->gen_target;
      if (!target) {
        target = plan.units.torque_nm(static_cast<std::int16_t>(le_u16(f.data, 2)));
        if (le_u16(f.data, 0) != 0x000F) cur->not_enabled = true;
      }
    }
  }
  if (in.bad()) throw std::runtime_error(path + ": read error");
  close();
  if (samples.empty()) {
    throw std::runtime_error(path + ": no SYNC (0x080) in the log: no cycle to identify");
  }
  if (drive_tpdos == 0 || drive_rpdos == 0) {
    throw std::runtime_error(path + ": no " + (drive_tpdos == 0 ? "TPDO1 " : "RPDO1 ") +
                             hex_id((drive_tpdos == 0 ? 0x180 : 0x200) + drive_id) +
                             " of the drive (node " + std::to_string(drive_id) +
                             ") in the log: is the drive file the one of this bus?");
  }
  if (with_gen && gen_pdos == 0) {
    throw std::runtime_error(path + ": no PDO of the generator (node " + std::to_string(gen_id) +
                             ", " + hex_id(0x180 + gen_id) + "/" + hex_id(0x200 + gen_id) +
                             ") in the log: is the generator file the one of this bus?");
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

}  // namespace

nlohmann::json identify_json(const ident::Result& r, const std::string& run, int k0_min,
                             double torque_quantum_nm, const std::string& covariance) {
  nlohmann::json j;
  j["run"] = run;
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
      by_k0[std::to_string(k0_min + static_cast<int>(i))] = finite_or_null(e.rms_by_k0[i]);
    }
    j["residual_rms_by_k0"] = by_k0;
    j["residual_torque_rms_nm"] = e.residual_torque_rms_nm;
    j["lambda_se"] = e.lambda_se;
    j["inertia_se"] = e.inertia_se;
    j["friction_se"] = e.friction_se;
    j["confidence"] = 0.95;
    j["interval"] = "student-t";
    j["covariance"] = covariance;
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
  j["torque_quantum_nm"] = torque_quantum_nm;
  j["determined"] = r.ok();
  if (!r.ok()) {
    j["refused"] = std::string(ident::to_string(r.refusal));
    j["reason"] = r.reason;
  }
  return j;
}

void write_identification(const ident::Result& r, const std::string& run, int k0_min,
                          const std::string& json_path, const std::string& fragment_path) {
  if (!json_path.empty()) {
    io::write_file_atomically(json_path,
                              identify_json(r, run, k0_min, 0.0, "newey-west").dump(2) + "\n");
  }
  if (!fragment_path.empty() && r.ok()) {
    io::write_file_atomically(fragment_path, bench_fragment_yaml(*r.estimate, run));
  }
}

namespace {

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
  if (is_candump_log(o.run)) {
    if (!bus_files) {
      throw std::runtime_error(o.run +
                               ": a candump log; decoding it needs the drive file (--drive-file, "
                               "with --generator-file) or the scenario (--scenario)");
    }
    CandumpNodes nodes;
    if (!o.scenario.empty()) {
      const config::Scenario sc = config::load_scenario(o.scenario);
      nodes.drive = sc.can.drive.plan;
      if (sc.can.generator) nodes.generator = sc.can.generator->plan;
      nodes.generator_mode = sc.can.generator_mode;
      nodes.drive_label = o.scenario + ": can.drive_file (" + sc.can.drive.name + ")";
      if (sc.can.generator) {
        nodes.generator_label =
            o.scenario + ": can.generator_file (" + sc.can.generator->name + ")";
      }
    } else {
      nodes.drive = config::load_drive_file(o.drive_file).plan;
      nodes.drive_label = o.drive_file;
      nodes.generator_label = o.generator_file;
      if (!o.generator_file.empty()) {
        nodes.generator = config::load_drive_file(o.generator_file).plan;
      }
      nodes.generator_mode =
          nodes.generator ? bench::GeneratorMode::kCommanded : bench::GeneratorMode::kNone;
    }
    if (!o.generator_mode.empty()) {
      nodes.generator_mode = *bench::parse_generator_mode(o.generator_mode);
      if (nodes.generator_mode != bench::GeneratorMode::kNone && !nodes.generator) {
        throw std::runtime_error("--generator-mode " + o.generator_mode +
                                 ": no generator file (--generator-file)");
      }
    }
    if (nodes.generator && nodes.generator->node_id == nodes.drive.node_id &&
        nodes.generator_mode != bench::GeneratorMode::kNone) {
      throw std::runtime_error("the drive and the generator are both node " +
                               std::to_string(nodes.drive.node_id));
    }
    samples = read_candump_log(o.run, nodes, !o.ignore_applied);
  } else {
    if (bus_files || !o.generator_mode.empty()) {
      throw std::runtime_error(o.run +
                               ": not a candump log (a telemetry CSV?): --drive-file, "
                               "--generator-file, --generator-mode and --scenario are for one");
    }
    samples = read_telemetry_csv(o.run, o.torque_quantum_nm, !o.ignore_applied);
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
    std::cout << identify_json(r, o.run, o.k0_min, o.torque_quantum_nm, o.covariance).dump(2)
              << '\n';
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
