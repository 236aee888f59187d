#pragma once
// The controller's cycle with no clock, socket or thread inside:
//
//   feedback (omega_k) -> wind v(t_k) -> [the turbine's controller (turbine_control.hpp), when it
//                         has one: the pitch beta_k, the torque demand T_g]
//                      -> Delta T = T_a(v, omega, beta)/(n_g n_s) - T_g/n_s
//                      -> u_k = strategy(Delta T, omega_k)
//   command: generator torque T_g/n_s, drive torque u_k + T_g/n_s (so drive - generator = u_k);
//            T_g the generator law's, or the generator's own (measured) when it has a controller
//            through the protective logic (protection.hpp): limits, trips, the fault ramp
//   u_k is the strategy's, plus the identification's excitation in its window (excitation.hpp),
//   and, after a redesign (self_tuning.hpp), the bumpless transfer's decaying offset
//
// With compensation.preview: wind, Delta T is the one over the interval in which u_k will act,
// [t_k + tau, t_k + tau + T], at the bench speed predicted there (preview()): the bench then
// follows the undelayed turbine instead of the delayed one.
// With the linear test input (torque_sine) Delta T = offset + A sin(2 pi f t) and no turbine.
// Real-time safe after construction.

#include <array>
#include <cstddef>
#include <optional>
#include <string_view>

#include "wtsim/control/excitation.hpp"
#include "wtsim/control/protection.hpp"
#include "wtsim/control/self_tuning.hpp"
#include "wtsim/control/strategy.hpp"
#include "wtsim/model/drive_messages.hpp"

#include "wtsim/model/turbine.hpp"
#include "wtsim/model/turbine_control.hpp"
#include "wtsim/model/wind.hpp"

namespace wtsim::control {

struct ControllerConfig {
  model::CompensationDesign design;
  StrategyKind strategy = StrategyKind::kSuppressor;
  enum class Input { kWind, kTorqueSine };
  Input input = Input::kWind;
  // torque_sine: Delta T = offset + amplitude sin(2 pi f t)
  double sine_frequency_hz = 1.0;
  double sine_amplitude_nm = 1.0;
  double sine_offset_nm = 0.0;
  ProtectionConfig protection;
  // The generator's own controller (the equipment under test) sets its torque: Delta T uses the
  // torque it reports (FeedbackMsg::generator_torque_nm) instead of the generator law's, and the
  // command's generator torque is only what the law would have asked (not sent).
  bool generator_measured = false;
  // The identification's excitation (the scenario's identification block), and how the design
  // is chosen (compensation.design).
  ExcitationConfig excitation;
  SelfTuningConfig tuning;
  // compensation.preview. kNone: Delta T_k at t_k and the measured speed (the bench then follows
  // the turbine delayed by the command delay tau = (k0 + lambda0) T). kWind: Delta T_k over the
  // interval in which u_k acts, [t_k + tau, t_k + tau + T], from the wind read ahead and the
  // bench speed predicted there by the plant model (ControllerCore::preview): the bench then
  // follows the undelayed turbine. The wind input only, a turbine without its own controller.
  enum class Preview { kNone, kWind };
  Preview preview = Preview::kNone;
};

// "none", "wind"; nullopt otherwise.
std::optional<ControllerConfig::Preview> parse_preview(std::string_view name);
std::string_view to_string(ControllerConfig::Preview p);

// Record flags.
inline constexpr std::uint8_t kRecordFeedbackHeld = 0x01;  // no good feedback: last one held
inline constexpr std::uint8_t kRecordLimited = 0x02;       // torque or rate limit active
inline constexpr std::uint8_t kRecordFaulted = 0x04;       // latched fault: ramping or stopped
inline constexpr std::uint8_t kRecordExcited = 0x08;       // the excitation's window
inline constexpr std::uint8_t kRecordRedesigned = 0x10;    // the loop was redesigned this cycle
inline constexpr std::uint8_t kRecordLate = 0x20;          // sampled off its time (cycle_timing)

// One cycle's telemetry, the same columns offline and in real time. With preview (kWind) the
// aerodynamic, generator and unbalanced torques are those over the interval in which the cycle's
// command acts (ControllerCore::preview), the wind and the speed those at t_k.
struct ControlRecord {
  double time_s = 0.0;
  double wind_mps = 0.0;
  double speed_radps = 0.0;
  double accel_radps2 = 0.0;  // measured, backward difference
  double aero_torque_nm = 0.0;
  double generator_torque_nm = 0.0;
  double delta_torque_nm = 0.0;
  double command_nm = 0.0;  // net, u_k
  double drive_torque_nm = 0.0;
  double applied_torque_nm = 0.0;  // as the drive reported it
  double pitch_deg = 0.0;  // the emulated turbine's blades (its fixed pitch without control)
  std::uint8_t flags = 0;
  FaultCause fault = FaultCause::kNone;  // the latched cause, while faulted
};

class ControllerCore {
 public:
  // turbine and wind must outlive the core; they may be null for the torque_sine input. A
  // turbine with a controller gets its own (TurbineControl), or external (not owned) when given.
  ControllerCore(const ControllerConfig& c, const model::Turbine* turbine, const model::Wind* wind,
                 model::TurbineController* external = nullptr);

  // Delta T at time t and shaft speed omega (a controlled turbine: at its present pitch and
  // torque demand).
  double delta_torque(double t, double speed_radps) const noexcept;
  // The emulated turbine's control system; null without a controller.
  const model::TurbineControl* turbine_control() const noexcept {
    return control_ ? &*control_ : nullptr;
  }
  // The preview of cycle k (ControllerConfig::Preview::kWind), with the design in effect
  // (strategy().design(): T, J_s, k0, lambda0). The command u_k acts over
  // [t_k + tau, t_k + tau + T], tau = (k0 + lambda0) T. The bench speed there, by eq. 5 in
  // continuous time (the hold's), from the measured omega_k and the net commands in flight:
  //   omega(t_k + tau) = omega_k + (T/J_s) (lambda0 u_{k-k0-1} + u_{k-k0} + ... + u_{k-1})
  //   omega(t_k + tau + s) = omega(t_k + tau) + s u_{k-1}/J_s,   0 <= s <= T
  // (u_k not known yet: its predecessor's slope). Delta T is the mean over the interval, as the
  // hold will average it, by 3-point Gauss-Legendre quadrature of
  //   T_a(v(t), omega(t)) - T_g(omega(t), t)
  // with v read ahead from the wind model, T_g the generator law (commanded) or, measured, the
  // last measured torque held (measured_generator_nm). The design has no friction term.
  // Real-time safe.
  struct PreviewResult {
    double start_s = 0.0;              // t_k + tau
    double speed_start_radps = 0.0;    // omega(t_k + tau)
    double accel_radps2 = 0.0;         // the predicted slope over the interval
    double aero_torque_nm = 0.0;       // mean T_a over the interval
    double generator_torque_nm = 0.0;  // mean T_g over the interval
    double delta_torque_nm = 0.0;      // their difference: what the strategy gets
  };
  PreviewResult preview(double t, double speed_radps,
                        const double* measured_generator_nm = nullptr) const noexcept;
  // The net commands in flight (the last kInFlight sent, newest first: in_flight(0) = u_{k-1}
  // before step k). Ahead of the first step after reset: the steady state's.
  static constexpr std::size_t kInFlight = static_cast<std::size_t>(model::kMaxDelayCycles) + 2;
  double in_flight(std::size_t age) const noexcept {
    return sent_[(sent_next_ + kInFlight - 1 - age) % kInFlight];
  }

  // Real-time safe. Starts at the operating point (t0, omega0) in the steady state of the
  // compensated loop under Delta T(t0, omega0) (Strategy::reset) with the run's first design
  // (the configured one, or the identification window's: SelfTuning::initial),
  // clears every protective counter (not a latched fault: see reset_fault) and restarts the
  // self-tuning.
  void reset(double t0, double speed0) noexcept;
  // Real-time safe. The net command u of the compensated loop's steady state under
  // Delta T(t, omega) (Strategy::steady_state), what the first step after reset(t, omega) returns:
  // the torque a spin-up presets before t = 0.
  double steady_command(double t, double speed_radps) const noexcept {
    return strategy_.steady_state(delta_torque(t, speed_radps)).command_nm;
  }
  // Real-time safe. One cycle: fresh says whether fb is this cycle's feedback (otherwise the last
  // good one is held). The command is what goes on the bus.
  model::CommandMsg step(const model::FeedbackMsg& fb, bool fresh, double t,
                         ControlRecord& rec) noexcept;
  // Real-time safe. Before step(): when the drives sampled this cycle (their feedback's arrival
  // will do), in seconds from the cycle's time t plus any constant offset (the owner's clock's).
  // The reference is the median of the last kTimingWindow cycles' (since reset()): what is usual
  // on this machine, a constant offset that cancels out of every increment. A cycle sampled more
  // than a quarter period off it (the identification's tolerance for a record's time on the
  // period grid) is off its time: a late SYNC (the controller woke late) or one the drives
  // handled late, so that they sampled omega_k, and will actuate u_k, that far off the slot;
  // measured on the loaded VM, such cycles are where the drives' reported torque is not the
  // command k0 + 1 cycles before. Its record says so (kRecordLate), and the identification uses
  // neither its speed nor its command (ident::CycleSample::late). Not called: on time.
  void cycle_timing(double sampled_s) noexcept;
  static constexpr std::size_t kTimingWindow = 64;
  // Real-time safe. Latches a fault (the core's own checks, and from outside: the harness's
  // overruns, a stop); the first cause is kept.
  void raise_fault(FaultCause cause, double t) noexcept { protection_.raise(cause, t); }
  // Real-time safe. The explicit reset: leaves a latched fault, restarts the strategy in the
  // steady state at (t, the last good speed), and sets the reset-fault bit in the next command
  // so that the drive clears its own. False when there was no fault.
  bool reset_fault(double t) noexcept;
  // Real-time safe. Only the reset-fault bit in the next command (the drive's latched fault).
  void request_drive_reset() noexcept { reset_pending_ = true; }

  const Protection& protection() const noexcept { return protection_; }
  bool faulted() const noexcept { return protection_.faulted(); }
  FaultCause fault() const noexcept { return protection_.fault(); }
  double fault_time() const noexcept { return protection_.fault_time(); }
  // The fault ramp is over: zero torque, drive disabled, sent.
  bool stopped() const noexcept { return protection_.phase() == ProtectionPhase::kStopped; }
  const ProtectionStats& protection_stats() const noexcept { return protection_.stats(); }

  const ControllerConfig& config() const { return c_; }
  const Strategy& strategy() const { return strategy_; }
  const SelfTuning& tuning() const { return tuning_; }

 private:
  ControllerConfig c_;
  const model::Turbine* turbine_;
  const model::Wind* wind_;
  std::optional<model::TurbineControl> control_;  // a turbine with a controller
  Strategy strategy_;
  Protection protection_;
  SelfTuning tuning_;
  double last_u_ = 0.0;  // the last compensated command (without the excitation)
  double offset_ = 0.0;  // the bumpless transfer's, ramping to zero
  double offset_step_ = 0.0;
  bool reset_pending_ = false;
  std::array<double, kInFlight> sent_{};  // the net commands sent, a ring (preview)
  std::size_t sent_next_ = 0;
  void fill_in_flight(double u) noexcept;
  void push_in_flight(double u) noexcept;
  std::array<double, kTimingWindow> timing_{};  // cycle_timing's last, a ring
  std::size_t timing_count_ = 0, timing_next_ = 0;
  bool late_ = false;  // this cycle's
  double late_tolerance_s_;
};

}  // namespace wtsim::control
