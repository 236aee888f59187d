#include "wtsim/emulator/emulator_core.hpp"

#include <cmath>
#include <string>

#include "wtsim/model/random.hpp"

namespace wtsim::emulator {

using model::uniform01;

void validate(const EmulatorConfig& c) {
  auto fail = [](const std::string& what) { throw model::ParameterError(what); };
  if (!(c.period_s > 0.0))
    fail("emulator period " + std::to_string(c.period_s) + " s: expected > 0");
  if (!(c.delay_s >= c.period_s)) {
    fail("emulator delay " + std::to_string(c.delay_s) + " s: expected at least one period (" +
         std::to_string(c.period_s) +
         " s): a synchronous RPDO acts at the SYNC after its cycle's, so k0 >= 1 on CANopen");
  }
  if (c.delay_change) {
    const model::DelayChange& dc = *c.delay_change;
    if (!(dc.at_s >= 0.0) || !std::isfinite(dc.at_s)) {
      fail("emulator delay_change.at_s " + std::to_string(dc.at_s) + ": expected a time >= 0");
    }
    if (!(dc.delay_s >= c.period_s) || !std::isfinite(dc.delay_s)) {
      fail("emulator delay_change.delay_s " + std::to_string(dc.delay_s) +
           " s: expected at least one period (" + std::to_string(c.period_s) + " s)");
    }
  }
  if (c.watchdog_cycles < 0) fail("emulator watchdog_cycles: expected >= 0");
  if (c.torque_limit_nm && !(*c.torque_limit_nm > 0.0)) {
    fail("emulator torque_limit_nm: expected > 0");
  }
}

EmulatorCore::EmulatorCore(const EmulatorConfig& c)
    : c_(c),
      delay_(delay_schedule(c)),
      plant_(c.inertia_kgm2, c.viscous_friction_nms, c.substep_s, c.initial_speed_radps,
             c.initial_torque_nm - c.initial_generator_torque_nm),
      drive_(c.initial_torque_nm),
      generator_(c.initial_generator_torque_nm),
      rng_(c.faults.seed),
      applied_delay_(1e-5, 200000),  // 10 us bins up to 2 s
      applied_delay_after_(1e-5, c.delay_change ? 200000 : 1) {
  validate(c);
}

std::optional<ShaftSample> EmulatorCore::on_sync(double t) noexcept {
  advance_to(t);
  previous_sync_t_ = last_sync_t_;
  last_sync_t_ = t;
  if (syncs_seen_ < 2) ++syncs_seen_;
  ++stats_.syncs;
  const double ts = scenario_time(t);
  if (in_burst(ts) || (c_.faults.drop_feedback_fraction > 0.0 &&
                       uniform01(rng_) < c_.faults.drop_feedback_fraction)) {
    ++stats_.feedback_dropped;
    return std::nullopt;
  }
  double w = plant_.speed();
  if (c_.faults.freeze_speed_at_s >= 0.0 &&
      ts >= c_.faults.freeze_speed_at_s - model::DelaySchedule::kTolerance_s) {
    if (!frozen_) {
      frozen_ = true;
      frozen_speed_ = w;
    }
    w = frozen_speed_;
  }
  return ShaftSample{w, drive_, generator_};
}

void EmulatorCore::on_actuated(double drive_nm, double generator_nm, unsigned mask,
                               double t) noexcept {
  mask &= kDrive | kGenerator;
  if (mask == 0) return;
  advance_to(t);
  ++stats_.actuations;
  const double jitter = c_.faults.delay_jitter_s > 0.0
                            ? (2.0 * uniform01(rng_) - 1.0) * c_.faults.delay_jitter_s
                            : 0.0;
  // From the SYNC of the cycle that computed it: the one before this SYNC (one period back when
  // there is none).
  const bool at_sync = syncs_seen_ > 0 && last_sync_t_ == t;
  const double cycle_sync = at_sync && syncs_seen_ > 1 ? previous_sync_t_ : t - c_.period_s;
  double at = cycle_sync + delay_.for_cycle(scenario_time(cycle_sync)) + jitter;
  if (at < t) {
    ++stats_.commands_late;
    at = t;
  }
  // Superseded: the earlier cycles' torques for these machines that would act after this one.
  std::size_t kept = 0;
  for (std::size_t j = 0; j < count_; ++j) {
    Pending p = pending_[j];
    if (p.time > at && (p.mask & mask) != 0) {
      ++stats_.commands_superseded;
      p.mask &= ~mask;
    }
    if (p.mask != 0) pending_[kept++] = p;
  }
  count_ = kept;
  if (count_ == kMaxPending) {
    ++stats_.commands_dropped;
    return;
  }
  (delay_.changed(scenario_time(cycle_sync)) ? applied_delay_after_ : applied_delay_)
      .record(at - cycle_sync);
  std::size_t i = count_;
  while (i > 0 && pending_[i - 1].time > at) {  // equal times keep their order
    pending_[i] = pending_[i - 1];
    --i;
  }
  pending_[i] = {at, drive_nm, generator_nm, mask};
  ++count_;
  advance_to(t);  // one due now takes effect now
}

void EmulatorCore::set_now(unsigned machine, double torque_nm, double t) noexcept {
  advance_to(t);
  std::size_t kept = 0;
  for (std::size_t i = 0; i < count_; ++i) {
    Pending p = pending_[i];
    p.mask &= ~machine;
    if (p.mask != 0) pending_[kept++] = p;
  }
  count_ = kept;
  double& held = machine == kGenerator ? generator_ : drive_;
  if (torque_nm == held) return;
  held = torque_nm;
  ++stats_.direct_changes;
  apply(t);
}

void EmulatorCore::apply(double t) noexcept {
  plant_.schedule(t, drive_ - generator_);
}

double EmulatorCore::scenario_time(double t) const noexcept {
  return std::round((t - schedule_epoch_s_) / c_.period_s) * c_.period_s;
}

bool EmulatorCore::in_burst(double t) const noexcept {
  const FaultInjection& f = c_.faults;
  if (f.burst_start_s < 0.0 || f.burst_cycles <= 0) return false;
  // Half a period of margin on each side, so that SYNC times that are multiples of T land in
  // the window whatever their rounding.
  double phase = t - f.burst_start_s + 0.5 * c_.period_s;
  if (phase < 0.0) return false;
  if (f.burst_every_s > 0.0) phase = std::fmod(phase, f.burst_every_s);
  return phase < f.burst_cycles * c_.period_s;
}

void EmulatorCore::advance_to(double t) noexcept {
  std::size_t n = 0;
  while (n < count_ && pending_[n].time <= t) {
    const Pending& p = pending_[n];
    plant_.advance_to(p.time);
    if (p.mask & kDrive) drive_ = p.drive;
    if (p.mask & kGenerator) generator_ = p.generator;
    apply(p.time);
    ++n;
  }
  if (n > 0) {
    for (std::size_t i = n; i < count_; ++i) pending_[i - n] = pending_[i];
    count_ -= n;
  }
  plant_.advance_to(t);
}

}  // namespace wtsim::emulator
