#pragma once
// The real turbine: J_t omega' = T_a(v, omega)/(n_g n_s) - T_g(omega)/n_s in continuous time,
// undelayed, its own speed feeding its own aerodynamics (RK4, fixed step). With a delay d the
// wind (and any time profile) is read at t - d: the response eq. 9 promises the bench. With a
// delay that changes (DelaySchedule), at the schedule's input_time(t), t - d(t).

#include "wtsim/model/delay_schedule.hpp"
#include "wtsim/model/turbine.hpp"
#include "wtsim/model/wind.hpp"

namespace wtsim::model {

class ReferenceTurbine {
 public:
  ReferenceTurbine(const Turbine& turbine, const Wind& wind, double inertia_kgm2,
                   double input_delay_s, double step_s, double initial_speed_radps);
  ReferenceTurbine(const Turbine& turbine, const Wind& wind, double inertia_kgm2,
                   const DelaySchedule& input_delay, double step_s, double initial_speed_radps);
  void advance_to(double t) noexcept;
  double speed() const noexcept { return speed_; }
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
};

}  // namespace wtsim::model
