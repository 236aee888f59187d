#include "wtsim/control/telemetry.hpp"

#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace wtsim::control {

const char* control_record_csv_header() {
  return "time_s,wind_mps,speed_radps,accel_radps2,aero_torque_nm,generator_torque_nm,"
         "delta_torque_nm,command_nm,drive_torque_nm,applied_torque_nm,flags,fault,pitch_deg";
}

int format_control_record(const control::ControlRecord& r, char* buf, std::size_t size) {
  const std::string_view fault = control::to_string(r.fault);
  return std::snprintf(buf, size, "%.6f,%.9g,%.12g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%u,%.*s,%.9g",
                       r.time_s, r.wind_mps, r.speed_radps, r.accel_radps2, r.aero_torque_nm,
                       r.generator_torque_nm, r.delta_torque_nm, r.command_nm, r.drive_torque_nm,
                       r.applied_torque_nm, static_cast<unsigned>(r.flags),
                       static_cast<int>(fault.size()), fault.data(), r.pitch_deg);
}

std::optional<ControlRecord> parse_control_record(std::string_view line, std::string* error) {
  static constexpr const char* kNames[] = {"time_s",          "wind_mps",
                                           "speed_radps",     "accel_radps2",
                                           "aero_torque_nm",  "generator_torque_nm",
                                           "delta_torque_nm", "command_nm",
                                           "drive_torque_nm", "applied_torque_nm",
                                           "flags",           "fault"};
  std::string_view cols[kControlRecordColumns];
  std::size_t n = 0, from = 0;
  while (n < kControlRecordColumns) {
    const std::size_t comma = line.find(',', from);
    cols[n++] =
        line.substr(from, comma == std::string_view::npos ? std::string_view::npos : comma - from);
    if (comma == std::string_view::npos) break;
    from = comma + 1;
  }
  auto fail = [error](const std::string& what) {
    if (error != nullptr) *error = what;
    return std::nullopt;
  };
  if (n < kControlRecordColumns) {
    return fail(std::to_string(kControlRecordColumns) + " columns (" +
                std::string(control_record_csv_header()) + "), found " + std::to_string(n));
  }
  double v[10];
  for (std::size_t i = 0; i < 10; ++i) {
    const std::string s(cols[i]);
    char* end = nullptr;
    v[i] = std::strtod(s.c_str(), &end);
    if (s.empty() || end != s.c_str() + s.size()) {
      return fail(std::string("column ") + kNames[i] + ": a number, found '" + s + "'");
    }
  }
  const std::string flags(cols[10]);
  char* end = nullptr;
  const unsigned long f = std::strtoul(flags.c_str(), &end, 10);
  if (flags.empty() || end != flags.c_str() + flags.size() || f > 0xFF) {
    return fail("column flags: an integer 0..255, found '" + flags + "'");
  }
  const std::string fault(cols[11]);
  std::optional<FaultCause> cause;
  if (fault == "none") {
    cause = FaultCause::kNone;
  } else {
    cause = parse_fault_cause(fault);
  }
  if (!cause) return fail("column fault: a fault cause or none, found '" + fault + "'");
  const std::string pitch(cols[12]);
  char* pitch_end = nullptr;
  const double pitch_deg = std::strtod(pitch.c_str(), &pitch_end);
  if (pitch.empty() || pitch_end != pitch.c_str() + pitch.size()) {
    return fail("column pitch_deg: a number, found '" + pitch + "'");
  }
  ControlRecord r;
  r.time_s = v[0];
  r.wind_mps = v[1];
  r.speed_radps = v[2];
  r.accel_radps2 = v[3];
  r.aero_torque_nm = v[4];
  r.generator_torque_nm = v[5];
  r.delta_torque_nm = v[6];
  r.command_nm = v[7];
  r.drive_torque_nm = v[8];
  r.applied_torque_nm = v[9];
  r.flags = static_cast<std::uint8_t>(f);
  r.fault = *cause;
  r.pitch_deg = pitch_deg;
  return r;
}

ident::CycleSample cycle_sample(const ControlRecord& r) noexcept {
  ident::CycleSample c;
  c.time_s = r.time_s;
  c.speed_radps = r.speed_radps;
  c.command_nm = r.command_nm;
  c.feedback_held = (r.flags & kRecordFeedbackHeld) != 0;
  c.limited = (r.flags & kRecordLimited) != 0;
  c.faulted = (r.flags & kRecordFaulted) != 0;
  c.late = (r.flags & kRecordLate) != 0;
  c.applied_nm = r.applied_torque_nm;
  return c;
}

}  // namespace wtsim::control
