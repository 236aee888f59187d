#include "wtsim/canopen/candump.hpp"

#include <charconv>
#include <cstdio>
#include <system_error>

namespace wtsim::canopen {
namespace {

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

std::string parse_candump_line(std::string_view line, CandumpLine& f) {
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
  f.len = 0;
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
    max_len = sizeof f.data;
  }
  if (data.size() % 2 != 0) {
    return "frame '" + std::string(fr) + "': odd number of data hex digits";
  }
  for (const char c : data) {
    if (hex_digit(c) < 0) return "frame '" + std::string(fr) + "': the data is not hex";
  }
  if (data.size() / 2 > max_len) {
    return "frame '" + std::string(fr) + "': more than " + std::to_string(max_len) + " data bytes";
  }
  for (std::size_t i = 0; i < data.size(); i += 2) {
    f.data[f.len++] = static_cast<std::uint8_t>(hex_digit(data[i]) * 16 + hex_digit(data[i + 1]));
  }
  return {};
}

int format_candump_line(char* buf, std::size_t size, std::int64_t realtime_ns,
                        std::string_view iface, const can::Frame& f) noexcept {
  int n = std::snprintf(buf, size, "(%lld.%06lld) %.*s %03X#",
                        static_cast<long long>(realtime_ns / 1000000000),
                        static_cast<long long>((realtime_ns % 1000000000) / 1000),
                        static_cast<int>(iface.size()), iface.data(), f.id);
  for (int i = 0; i < f.len && n >= 0 && static_cast<std::size_t>(n) < size; ++i) {
    n += std::snprintf(buf + n, size - static_cast<std::size_t>(n), "%02X", f.data[i]);
  }
  return n;
}

}  // namespace wtsim::canopen
