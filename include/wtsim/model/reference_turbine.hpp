#pragma once
// The real turbine: J_t omega' = T_a(v, omega)/(n_g n_s) - T_g(omega)/n_s in continuous time,
// undelayed, its own speed feeding its own aerodynamics (RK4, fixed step). With a delay d the
// wind (and any time profile) is read at t - d: the response eq. 9 promises the bench. With a
// delay that changes (DelaySchedule), at the schedule's input_time(t), t - d(t).
// A turbine with a controller has its own (TurbineControl), sampled every control period at
// t_k = k T like the bench's, on its own speed and the wind at input_time(t_k): the torque
// demand held over each period, the pitch moving under the actuator in between.

#include <optional>

#include "wtsim/model/delay_schedule.hpp"
#include "wtsim/model/turbine.hpp"
#include "wtsim/model/turbine_control.hpp"
#include "wtsim/model/wind.hpp"

namespace wtsim::model {

class ReferenceTurbine {
 public:
  ReferenceTurbine(const Turbine& turbine, const Wind& wind, double inertia_kgm2,
                   double input_delay_s, double step_s, double initial_speed_radps);
  // control_period_s: the turbine's controller's period (that of the bench's cycle), when it
  // has a controller; external: a controller of the caller's (not owned) instead of the built-in.
  ReferenceTurbine(const Turbine& turbine, const Wind& wind, double inertia_kgm2,
                   const DelaySchedule& input_delay, double step_s, double initial_speed_radps,
                   double control_period_s = 0.0, TurbineController* external = nullptr);
  void advance_to(double t) noexcept;
  double speed() const noexcept { return speed_; }
  // The blades' pitch now (the fixed pitch without a controller).
  double pitch_deg() const noexcept;
  double time() const noexcept { return time_; }

 private:
  double rhs(double t, double w) const noexcept;
  const Turbine& turbine_;
  const Wind& wind_;
  double inertia_;
  DelaySchedule delay_;
  double step_;
  double time_ = 0.0;
  double speed_;
  std::optional<TurbineControl> control_;
  double control_period_ = 0.0;
  long samples_ = 0;          // controller calls so far (the first at t = 0)
  double last_sample_ = 0.0;  // its time
};

}  // namespace wtsim::model
