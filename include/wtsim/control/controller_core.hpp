#pragma once
// The controller's cycle with no clock, socket or thread inside:
//
//   feedback (omega_k) -> wind v(t_k) -> Delta T = T_a/(n_g n_s) - T_g/n_s
//                      -> u_k = strategy(Delta T, omega_k)
//   command: generator torque T_g/n_s, drive torque u_k + T_g/n_s (so drive - generator = u_k)
//
// With the linear test input (torque_sine) Delta T = A sin(2 pi f t) and no turbine.
// Real-time safe after construction.

#include "wtsim/can/messages.hpp"
#include "wtsim/control/strategy.hpp"
#include "wtsim/model/turbine.hpp"
#include "wtsim/model/wind.hpp"

namespace wtsim::control {

struct ControllerConfig {
  model::CompensationDesign design;
  StrategyKind strategy = StrategyKind::kSuppressor;
  enum class Input { kWind, kTorqueSine };
  Input input = Input::kWind;
  double sine_frequency_hz = 1.0;
  double sine_amplitude_nm = 1.0;
};

// One cycle's telemetry, the same columns offline and in real time.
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
};

class ControllerCore {
 public:
  // turbine and wind must outlive the core; they may be null for the torque_sine input.
  ControllerCore(const ControllerConfig& c, const model::Turbine* turbine, const model::Wind* wind);

  // Delta T at time t and shaft speed omega.
  double delta_torque(double t, double speed_radps) const noexcept;
  // Starts the strategy in the steady state of the operating point (t0, omega0).
  void reset(double t0, double speed0) noexcept;
  can::CommandMsg step(const can::FeedbackMsg& fb, double t, ControlRecord& rec) noexcept;

  const ControllerConfig& config() const { return c_; }
  const Strategy& strategy() const { return strategy_; }

 private:
  ControllerConfig c_;
  const model::Turbine* turbine_;
  const model::Wind* wind_;
  Strategy strategy_;
};

}  // namespace wtsim::control
