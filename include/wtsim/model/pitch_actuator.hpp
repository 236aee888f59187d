#pragma once
// The blades' collective pitch actuator: the pitch follows its command through a first-order lag
// of time constant tau, no faster than the rate limit r, within the position limits:
//
//   d beta/dt = clamp((c - beta)/tau, -r, r),   c = clamp(command, min, max)
//
// (tau = 0: the rate limit alone). With the command held, the motion is exact: at rate r while
// |c - beta| > r tau, then the exponential. Degrees. Real-time safe.

namespace wtsim::model {

struct PitchActuatorParams {
  double rate_limit_degps = 8.0;
  double time_constant_s = 0.0;  // 0: no lag
  double min_deg = 0.0;
  double max_deg = 90.0;
};

class PitchActuator {
 public:
  // Throws ParameterError (design.hpp) on a non-positive rate, a negative lag or min >= max.
  explicit PitchActuator(const PitchActuatorParams& p, double initial_deg = 0.0);
  // The pitch dt seconds from now with command held from now on (this actuator unchanged).
  double at(double command_deg, double dt_s) const noexcept;
  // Moves the pitch on by dt under command held.
  void advance(double command_deg, double dt_s) noexcept { pitch_ = at(command_deg, dt_s); }
  void reset(double pitch_deg) noexcept;
  double pitch_deg() const noexcept { return pitch_; }
  const PitchActuatorParams& params() const noexcept { return p_; }

 private:
  PitchActuatorParams p_;
  double pitch_ = 0.0;
};

}  // namespace wtsim::model
