#include "wtsim/control/telemetry_samples.hpp"

#include <charconv>
#include <cmath>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "wtsim/control/controller_core.hpp"

namespace wtsim::control {
namespace {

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

}  // namespace

std::vector<ident::CycleSample> read_cycle_samples(std::istream& in, const std::string& name,
                                                   double torque_quantum_nm, bool use_applied) {
  std::string line;
  std::size_t line_no = 0;
  auto strip = [](std::string& l) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
  };
  std::string header_line;
  if (!std::getline(in, header_line)) {
    throw std::runtime_error(name + ": is empty, expected a header");
  }
  ++line_no;
  strip(header_line);
  const std::vector<std::string_view> header = split(header_line);
  auto column = [&](std::string_view col) -> std::size_t {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == col) return i;
    }
    throw std::runtime_error(name + ":1: no column '" + std::string(col) +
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
    const std::string where = name + ":" + std::to_string(line_no);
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
    s.feedback_held = (flags & kRecordFeedbackHeld) != 0;
    s.limited = (flags & kRecordLimited) != 0;
    s.faulted = (flags & kRecordFaulted) != 0;
    s.late = (flags & kRecordLate) != 0;
    if (!samples.empty() && !(s.time_s > samples.back().time_s)) {
      throw std::runtime_error(where + ":" + std::to_string(col_of(c_time)) +
                               ": column 'time_s': " + std::string(f[c_time]) +
                               " s, not after the line before's");
    }
    samples.push_back(s);
  }
  if (in.bad()) throw std::runtime_error(name + ": read error");
  if (samples.empty()) {
    throw std::runtime_error(name + ": no cycles after the header");
  }
  return samples;
}

}  // namespace wtsim::control
