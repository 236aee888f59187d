#pragma once
// The bench's command delay, which may change once during a run (scenario key
// plant.delay_change). A command computed in the cycle whose SYNC is at t_k acts at t_k + d(t_k):
// d = delay_s for t_k < change->at_s, change->delay_s from it on. A newer command supersedes an
// older one not yet in effect (emulator::EmulatorCore), so at any time the newest cycle whose
// command is due is the one in effect. The one place for that rule: the emulator schedules by
// for_cycle(), the delay-aligned references read their input at input_time().
// Real-time safe (no allocation).

#include <algorithm>
#include <optional>

namespace wtsim::model {

struct DelayChange {
  double at_s = 0.0;     // the first cycle (by its SYNC time) to take the new delay
  double delay_s = 0.0;  // the new delay, from the SYNC of the command's cycle
};

struct DelaySchedule {
  // SYNC times this close to at_s count as at it (their rounding: k T, or ns from an epoch).
  static constexpr double kTolerance_s = 1e-9;

  double delay_s = 0.0;  // before the change (throughout, without one)
  std::optional<DelayChange> change;

  // Whether the cycle whose SYNC is at sync_s takes the new delay.
  bool changed(double sync_s) const noexcept {
    return change && sync_s >= change->at_s - kTolerance_s;
  }
  // The delay of a command computed in the cycle whose SYNC is at sync_s.
  double for_cycle(double sync_s) const noexcept {
    return changed(sync_s) ? change->delay_s : delay_s;
  }
  // The input instant whose command is in effect at t, t - d(t): the inverse of
  // tau -> tau + for_cycle(tau). In the gap a longer new delay opens, the last instant before
  // the change (its command held); where a shorter one overlaps the old, the newer instant (the
  // newer command supersedes).
  double input_time(double t) const noexcept {
    if (!change) return t - delay_s;
    if (changed(t - change->delay_s)) return t - change->delay_s;
    return std::min(t - delay_s, change->at_s);
  }
};

}  // namespace wtsim::model
