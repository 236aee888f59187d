#pragma once
// The emulated turbine's own control system, stepped once per cycle: its controller (the built-in
// baseline for generator.law baseline, or one given, such as a DISCON library) and the pitch
// actuator the controller's pitch demand drives. At each call, at t_k:
//
//   the actuator has moved the blades over [t_{k-1}, t_k] under the last pitch demand;
//   the controller reads the measured pitch, generator and rotor speed, wind, generator torque
//   and power, and demands a generator torque and a pitch, held until t_{k+1}.
//
// A turbine without a controller has its fixed pitch and no demands (active() false). One
// instance per turbine that runs (the bench's controller, each reference turbine): each has its
// own state. Real-time safe after start().

#include <memory>
#include <string_view>

#include "wtsim/model/pitch_actuator.hpp"
#include "wtsim/model/turbine.hpp"
#include "wtsim/model/turbine_controller.hpp"

namespace wtsim::model {

class TurbineControl {
 public:
  // With external (not owned, must outlive this), that controller; otherwise the turbine's
  // built-in one when it has one (TurbineParams::controlled()).
  explicit TurbineControl(const Turbine& turbine, TurbineController* external = nullptr);

  bool active() const noexcept { return controller_ != nullptr; }
  // The controller's first call at (t, generator speed, wind), the blades at pitch_deg and the
  // generator torque in effect (turbine scale). False with message() when the controller fails.
  // Again later (a restart from a new operating point): the actuator and the demands start
  // there; a controller that is not restartable (a library) is not called again, and carries on
  // from its own state at the next step (real-time safe then).
  bool start(double t, double step_s, double generator_speed_radps, double wind_mps,
             double pitch_deg, double generator_torque_nm);
  // Real-time safe. One cycle at t: the actuator moves on to t, the controller is called with
  // the generator torque in effect (the last demand, or the generator's measured torque). False
  // with message() when the controller reports failure (its last demands are kept).
  bool step(double t, double generator_speed_radps, double wind_mps,
            double generator_torque_nm) noexcept;

  // The blades' pitch at the last call, and offset_s after it under the held demand.
  double pitch_deg() const noexcept { return actuator_.pitch_deg(); }
  double pitch_deg_after(double offset_s) const noexcept {
    return actuator_.at(pitch_demand_deg_, offset_s);
  }
  double pitch_demand_deg() const noexcept { return pitch_demand_deg_; }
  // The demanded generator torque, the turbine's (N m), held until the next call.
  double torque_demand_nm() const noexcept { return torque_demand_nm_; }
  std::string_view message() const noexcept;
  const TurbineController* controller() const noexcept { return controller_; }

 private:
  bool take(bool ok, const ControllerDemands& d) noexcept;
  bool non_finite_ = false;  // the last failure: demands that are not numbers
  bool started_ = false;
  ControllerInputs inputs(double t, double speed, double wind, double torque) const noexcept;
  const Turbine& turbine_;
  std::unique_ptr<TurbineController> own_;
  TurbineController* controller_ = nullptr;
  PitchActuator actuator_;
  double last_time_ = 0.0;
  double step_s_ = 0.0;
  double pitch_demand_deg_ = 0.0;
  double torque_demand_nm_ = 0.0;
};

// The turbine's steady state in a steady wind: the generator speed, pitch and generator torque
// where the aerodynamic torque balances the generator's. A turbine with the baseline controller:
// below rated, the highest speed at which T_a(v, w, min pitch) / n_g = T_law(w) with T_a falling
// through it (bisection); above, w = the pitch loop's reference speed, T = P_rated / w and the
// pitch where T_a / n_g equals it (bisection over the actuator's range). Otherwise (a DISCON
// controller's turbine included: its steady state is the library's) the MPPT speed at the fixed
// pitch and the generator law's torque there.
struct TurbineSteadyState {
  double speed_radps = 0.0;
  double pitch_deg = 0.0;
  double generator_torque_nm = 0.0;
};
TurbineSteadyState steady_state(const Turbine& turbine, double wind_mps);

}  // namespace wtsim::model
