#pragma once
// A wind turbine's own controller, called once per cycle with what it measures, returning the
// generator torque and the collective pitch it demands: the Bladed-style external controller's
// exchange (DISCON's avrSWAP record), in the turbine's units (SI, the turbine's own scale, not
// the bench's; pitch in radians as there). The built-in baseline (baseline_controller.hpp) and
// a DISCON library both implement it.

#include <cstddef>
#include <string_view>

namespace wtsim::model {

struct ControllerInputs {
  double time_s = 0.0;
  double step_s = 0.0;     // the communication interval (the cycle)
  double pitch_rad = 0.0;  // the blades' measured collective pitch
  double generator_speed_radps = 0.0;
  double rotor_speed_radps = 0.0;
  double wind_mps = 0.0;             // hub height, horizontal
  double generator_torque_nm = 0.0;  // measured: the one in effect
  double electrical_power_w = 0.0;
};

struct ControllerDemands {
  double generator_torque_nm = 0.0;
  double pitch_rad = 0.0;  // collective
};

class TurbineController {
 public:
  virtual ~TurbineController() = default;
  // The first call, before the cycle goes real-time (a library may allocate and read files).
  // False with message() on failure.
  virtual bool start(const ControllerInputs& in, ControllerDemands& out) = 0;
  // Once per cycle. False when the controller reports failure: message() says why.
  virtual bool step(const ControllerInputs& in, ControllerDemands& out) noexcept = 0;
  // The last failure's (or warning's) message; empty when none.
  virtual std::string_view message() const noexcept = 0;
  // A short name for reports ("baseline", the library's file name).
  virtual std::string_view name() const noexcept = 0;
  // start() may be called again, on the real-time thread, to restart from a new operating point
  // (a fault reset, the switch to the run after a spin-up). A library is started once only.
  virtual bool restartable() const noexcept { return false; }
};

}  // namespace wtsim::model
