#pragma once
// The controller's protective logic: what stands between a computed torque and the bus. Pure and
// real-time safe after construction; ControllerCore runs it every cycle, offline and in real time
// alike.
//
// Every cycle, in this order:
//   1. feedback: a fresh feedback with a non-finite value is invalid (counted) and treated as
//      missing; missing feedback holds the last good one (counted); max_missing_feedback
//      cycles in a row without a good one is a fault (feedback_missing).
//   2. trips on the held speed: above overspeed_radps or below underspeed_radps (when
//      speed_trips: a linear test about standstill leaves them out); a drive that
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
// The phase: running (commands pass the limits), ramping (a fault latched) or stopped (the ramp
// is over). A fault latches: the first cause is kept, the command ramps linearly from the last
// torques sent to zero over fault_ramp_s (drive enabled while ramping), then zero torque with the
// drive disabled. Leaving it takes an explicit reset (ControllerCore::reset_fault), which
// re-initialises the filters at the present operating point and asks the drive to clear its own
// latched fault.

#include <cstdint>
#include <optional>
#include <string_view>

#include "wtsim/model/drive_messages.hpp"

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
  kOverruns,           // raised by the real-time harness
  kStopRequested,      // an operator's stop (SIGINT/SIGTERM), raised by the real-time harness
  kHeartbeatLost,      // a drive's CANopen heartbeat lost (raised by the bus node)
  kDriveLost,          // a drive reset, left NMT operational or Operation enabled (the bus node)
  kTurbineController,  // the emulated turbine's controller reported failure (its message kept)
};

// Every cause a fault can latch with (not kNone).
inline constexpr FaultCause kAllFaultCauses[] = {
    FaultCause::kFeedbackMissing,  FaultCause::kDriveFault,      FaultCause::kCommandRefused,
    FaultCause::kOverspeed,        FaultCause::kUnderspeed,      FaultCause::kSensorFrozen,
    FaultCause::kNonFinite,        FaultCause::kTorqueSaturated, FaultCause::kOverruns,
    FaultCause::kStopRequested,    FaultCause::kHeartbeatLost,   FaultCause::kDriveLost,
    FaultCause::kTurbineController};

// "none", "feedback_missing", "drive_fault", "command_refused", "overspeed", "underspeed",
// "sensor_frozen", "non_finite", "torque_saturated", "overruns", "stop_requested",
// "heartbeat_lost", "drive_lost", "turbine_controller".
std::string_view to_string(FaultCause c);
// The inverse of to_string over kAllFaultCauses; nullopt otherwise ("none" included).
std::optional<FaultCause> parse_fault_cause(std::string_view name);

struct ProtectionConfig {
  double torque_limit_nm = 800.0;       // |drive| and |generator| commands
  double torque_rate_limit_nmps = 1e6;  // |change| of each per second
  int max_saturated_cycles = 25;        // the leaky count that faults; 0: never
  bool speed_trips = true;              // overspeed_radps and underspeed_radps armed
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

enum class ProtectionPhase : std::uint8_t { kRunning, kRamping, kStopped };
// "running", "ramping", "stopped".
std::string_view to_string(ProtectionPhase p);

class Protection {
 public:
  // Validates c (throws std::invalid_argument). period_s and shaft_inertia_kgm2 are the design's:
  // the rate limit's step and the frozen-sensor check's expected change.
  Protection(const ProtectionConfig& c, double period_s, double shaft_inertia_kgm2);

  // Real-time safe. The start (or restart) at speed_radps: that speed held as the last good
  // feedback, every counter cleared, the rate limit starting from the next command. A latched
  // fault stays.
  void reset(double speed_radps) noexcept;

  // Real-time safe. Step 1 and 2 of the cycle: takes fb when fresh and valid, otherwise holds the
  // last good one; latches the feedback and speed faults. True when fb was taken.
  bool check_feedback(const model::FeedbackMsg& fb, bool fresh, double t) noexcept;
  // The last good feedback (what the cycle runs on).
  const model::FeedbackMsg& held() const noexcept { return held_; }

  // Real-time safe. Step 3, while running: the torques clamped to the limits, the leaky count
  // updated; *limited says whether a limit acted. Latches torque_saturated when the count is
  // reached (this command still goes out; the ramp starts from it).
  model::CommandMsg limit(double drive_nm, double generator_nm, double t, bool* limited) noexcept;
  // Real-time safe. While ramping or stopped: the next command of the ramp to zero (then zero
  // torque, drive disabled, and the phase becomes stopped).
  model::CommandMsg ramp_down() noexcept;

  // Real-time safe. Latches cause at t (the first cause is kept); the ramp starts from the last
  // torques sent.
  void raise(FaultCause cause, double t) noexcept;
  // Real-time safe. Leaves a latched fault: running again, counters cleared. False when there was
  // none.
  bool clear_fault() noexcept;

  ProtectionPhase phase() const noexcept { return phase_; }
  bool faulted() const noexcept { return phase_ != ProtectionPhase::kRunning; }
  FaultCause fault() const noexcept { return fault_; }
  double fault_time() const noexcept { return fault_t_; }
  int missing_in_row() const noexcept { return missing_in_row_; }
  const ProtectionStats& stats() const noexcept { return stats_; }
  const ProtectionConfig& config() const noexcept { return c_; }

 private:
  void clear_counters() noexcept;

  ProtectionConfig c_;
  double period_s_;
  double inv_inertia_;
  ProtectionPhase phase_ = ProtectionPhase::kRunning;
  model::FeedbackMsg held_;
  int missing_in_row_ = 0;
  double limited_level_ = 0.0;  // leaky count of limited cycles
  int frozen_in_row_ = 0;
  double frozen_expected_change_ = 0.0;
  bool have_sent_ = false;  // the rate limit starts from the first command
  double sent_drive_ = 0.0, sent_generator_ = 0.0;
  FaultCause fault_ = FaultCause::kNone;
  double fault_t_ = 0.0;
  double ramp_drive_ = 0.0, ramp_generator_ = 0.0;  // the torques the ramp starts from
  int ramp_cycles_ = 0;
  ProtectionStats stats_;
};

}  // namespace wtsim::control
