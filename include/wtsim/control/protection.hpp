#pragma once
// The controller's protective logic: what stands between a computed torque and the bus. Pure and
// real-time safe; ControllerCore runs it every cycle, offline and in real time alike.
//
// Every cycle, in this order:
//   1. feedback: a fresh feedback with a non-finite value is invalid (counted) and treated as
//      missing; missing feedback holds the last good one (counted); max_missing_feedback
//      cycles in a row without a good one is a fault (feedback_missing).
//   2. trips on the held speed: above overspeed_radps or below underspeed_radps; a drive that
//      reports a fault (latched on its side) or that it refused a command (the two sides
//      disagree on the limits); a frozen sensor (the speed bit-for-bit unchanged
//      over frozen_sensor_cycles good feedbacks while the drive reported enough net torque to
//      change it by frozen_min_change_radps: sum |tau_k| T / J_s).
//   3. the computed command: a non-finite value anywhere (wind, aerodynamics, generator law,
//      filter output, acceleration estimate) is a fault (non_finite) and is never sent;
//      drive and generator torques are clamped to +-torque_limit_nm and their change per cycle
//      to torque_rate_limit_nmps T (counted); a leaky count of limited cycles (+1 for one that
//      is, -1/2 for one that is not) reaching max_saturated_cycles is a fault
//      (torque_saturated): max_saturated_cycles in a row, or limiting that persists in more
//      than one cycle in three (an oscillating loop riding its limits).
//
// A fault latches: the first cause is kept, the command ramps linearly from the last torques
// sent to zero over fault_ramp_s (drive enabled while ramping), then zero torque with the drive
// disabled. Leaving it takes an explicit reset (ControllerCore::reset_fault), which
// re-initialises the filters at the present operating point and asks the drive to clear its own
// latched fault.

#include <cstdint>
#include <string_view>

namespace wtsim::control {

enum class FaultCause : std::uint8_t {
  kNone = 0,
  kFeedbackMissing,
  kDriveFault,
  kCommandRefused,
  kOverspeed,
  kUnderspeed,
  kSensorFrozen,
  kNonFinite,
  kTorqueSaturated,
  kOverruns,       // raised by the real-time harness
  kStopRequested,  // an operator's stop (SIGINT/SIGTERM), raised by the real-time harness
};

// Every cause a fault can latch with (not kNone).
inline constexpr FaultCause kAllFaultCauses[] = {
    FaultCause::kFeedbackMissing, FaultCause::kDriveFault,      FaultCause::kCommandRefused,
    FaultCause::kOverspeed,       FaultCause::kUnderspeed,      FaultCause::kSensorFrozen,
    FaultCause::kNonFinite,       FaultCause::kTorqueSaturated, FaultCause::kOverruns,
    FaultCause::kStopRequested};

// "none", "feedback_missing", "drive_fault", "command_refused", "overspeed", "underspeed",
// "sensor_frozen", "non_finite", "torque_saturated", "overruns", "stop_requested".
std::string_view to_string(FaultCause c);

struct ProtectionConfig {
  double torque_limit_nm = 800.0;       // |drive| and |generator| commands
  double torque_rate_limit_nmps = 1e6;  // |change| of each per second
  int max_saturated_cycles = 25;        // the leaky count that faults; 0: never
  double overspeed_radps = 1000.0;
  double underspeed_radps = -1000.0;
  int max_missing_feedback = 25;  // cycles in a row without a good feedback: fault
  int frozen_sensor_cycles = 25;  // 0: no frozen-sensor check
  double frozen_min_change_radps = 0.01;
  double fault_ramp_s = 0.2;  // 0: zero torque at once
};

// Throws std::invalid_argument naming the field and the expected range.
void validate(const ProtectionConfig& c);

struct ProtectionStats {
  std::uint64_t feedback_held = 0;     // cycles run on the last good feedback
  std::uint64_t feedback_invalid = 0;  // fresh but non-finite
  std::uint64_t limited_cycles = 0;    // torque or rate limit active
  std::uint64_t faults = 0;
  std::uint64_t resets = 0;
};

}  // namespace wtsim::control
