#include "wtsim/control/telemetry.hpp"

#include <cstdio>
#include <string_view>

namespace wtsim::control {

const char* control_record_csv_header() {
  return "time_s,wind_mps,speed_radps,accel_radps2,aero_torque_nm,generator_torque_nm,"
         "delta_torque_nm,command_nm,drive_torque_nm,applied_torque_nm,flags,fault";
}

int format_control_record(const control::ControlRecord& r, char* buf, std::size_t size) {
  const std::string_view fault = control::to_string(r.fault);
  return std::snprintf(buf, size, "%.6f,%.9g,%.12g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%u,%.*s",
                       r.time_s, r.wind_mps, r.speed_radps, r.accel_radps2, r.aero_torque_nm,
                       r.generator_torque_nm, r.delta_torque_nm, r.command_nm, r.drive_torque_nm,
                       r.applied_torque_nm, static_cast<unsigned>(r.flags),
                       static_cast<int>(fault.size()), fault.data());
}

ident::CycleSample cycle_sample(const ControlRecord& r) noexcept {
  ident::CycleSample c;
  c.time_s = r.time_s;
  c.speed_radps = r.speed_radps;
  c.command_nm = r.command_nm;
  c.feedback_held = (r.flags & kRecordFeedbackHeld) != 0;
  c.limited = (r.flags & kRecordLimited) != 0;
  c.faulted = (r.flags & kRecordFaulted) != 0;
  c.applied_nm = r.applied_torque_nm;
  return c;
}

}  // namespace wtsim::control
