// canopen::Master, the speed phases: the spin-up to the run's start speed and the ramp stop, in
// the drive's own speed loop (CSV or PV), by SDO and RPDO2.

#include <algorithm>
#include <cmath>

#include "wtsim/canopen/master.hpp"

namespace wtsim::canopen {

std::int8_t Master::speed_mode() const noexcept {
  if (supported_modes_ & supported_mode_bit(kModeCsv)) return kModeCsv;
  if (supported_modes_ & supported_mode_bit(kModePv)) return kModePv;
  return 0;
}

MasterError Master::speed_error(const Node& n, MasterErrorKind k, StartupStep s) const noexcept {
  MasterError e = node_error(n, k, s);
  e.index = k == MasterErrorKind::kNoSpeedMode ? 0x6502 : 0x606C;
  e.found = supported_modes_;
  e.speed_radps = n.feedback.velocity_radps;
  e.target_radps = speed_goal_radps_;
  e.tolerance_radps = config_.speed.tolerance_radps;
  e.timeout_ns = speed_limit_ns_;
  return e;
}

void Master::seq_clear() noexcept {
  seq_count_ = 0;
  seq_pos_ = 0;
  seq_active_ = false;
}

void Master::seq_add(bool upload, std::uint16_t index, std::uint8_t sub, std::uint8_t size,
                     std::uint32_t value) noexcept {
  if (seq_count_ == seq_.size()) return;
  SdoOp& o = seq_[seq_count_++];
  o = SdoOp{};
  o.upload = upload;
  o.step = phase_ == MasterPhase::kStopping ? StartupStep::kStop : StartupStep::kSpinUp;
  o.index = index;
  o.subindex = sub;
  o.size = size;
  o.value = value;
  o.check = upload ? SdoOp::Check::kEqual : SdoOp::Check::kNone;
}

void Master::seq_start(std::int64_t now_ns) noexcept {
  seq_active_ = start_transfer(nodes_[config_.speed.node], seq_[seq_pos_], now_ns);
}

void Master::on_seq_sdo(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept {
  if (!seq_active_ || &n != &nodes_[config_.speed.node]) return;
  std::uint32_t v = 0;
  const bool done = take_answer(n, seq_[seq_pos_], f, now_ns, v);
  if (phase_ == MasterPhase::kFailed) seq_active_ = false;
  if (!done) return;
  if (++seq_pos_ < seq_count_) {
    seq_start(now_ns);
  } else {
    seq_active_ = false;
    seq_done(now_ns);
  }
}

void Master::seq_done(std::int64_t now_ns) noexcept {
  const Node& n = nodes_[config_.speed.node];
  switch (speed_step_) {
    case SpeedStep::kSelect:  // in the velocity mode: the ramp (and the hold)
      speed_step_ = SpeedStep::kRamp;
      hold_since_ns_ = -1;
      break;
    case SpeedStep::kSwitch:  // 6061 says CST: t = 0
      speed_report_.spun_up = true;
      speed_report_.spin_up_ns = now_ns - speed_since_ns_;
      speed_report_.speed_at_t0_radps = n.feedback.velocity_radps;
      speed_step_ = SpeedStep::kIdle;
      for (const Node& m : nodes_) consumer_.expect(m.plan.node_id, NmtState::kOperational);
      phase_ = MasterPhase::kReady;
      break;
    default:
      break;
  }
}

bool Master::begin_spin_up(std::int64_t now_ns) noexcept {
  const SpeedPhasesConfig& c = config_.speed;
  Node& n = nodes_[c.node];
  const double w0 = n.feedback.velocity_radps;
  speed_report_ = SpeedReport{};
  speed_report_.start_speed_radps = w0;
  speed_goal_radps_ = c.target_radps;
  const double step = std::abs(c.target_radps - w0);
  speed_since_ns_ = now_ns;
  speed_limit_ns_ = static_cast<std::int64_t>(std::llround(1.5 * step / c.accel_radps2 * 1e9)) +
                    c.hold_ns + c.margin_ns;
  const std::int8_t mode = speed_mode();
  if (mode == 0) {
    if (step <= c.tolerance_radps) return false;  // at speed already: t = 0 now
    fail(speed_error(n, MasterErrorKind::kNoSpeedMode, StartupStep::kSpinUp));
    return true;
  }
  speed_report_.mode = mode;
  phase_ = MasterPhase::kSpinningUp;
  begin_speed_mode(n, mode, w0, c.target_radps, c.accel_radps2, now_ns);
  return true;
}

bool Master::begin_ramp_stop(std::int64_t now_ns) noexcept {
  const SpeedPhasesConfig& c = config_.speed;
  if (!c.ramp_stop) return false;
  Node& n = nodes_[c.node];
  const NodeStatus& s = n.status;
  const std::int8_t mode = speed_mode();
  const double w = n.feedback.velocity_radps;
  if (mode == 0 || s.drive_state != DriveState::kOperationEnabled || s.fault || s.heartbeat_lost ||
      !n.feedback.valid || std::abs(w) <= c.tolerance_radps) {
    return false;
  }
  speed_report_.mode = mode;
  speed_goal_radps_ = 0.0;
  speed_since_ns_ = now_ns;
  speed_limit_ns_ =
      static_cast<std::int64_t>(std::llround(1.5 * std::abs(w) / c.decel_radps2 * 1e9)) +
      c.hold_ns + c.margin_ns;
  begin_speed_mode(n, mode, w, 0.0, c.decel_radps2, now_ns);
  return true;
}

void Master::begin_speed_mode(Node& n, std::int8_t mode, double from_radps, double to_radps,
                              double ramp_radps2, std::int64_t now_ns) noexcept {
  seq_clear();
  const DriveUnits& u = n.plan.units;
  if (mode == kModePv) {
    const auto ramp = static_cast<std::uint32_t>(std::max(1, u.velocity_raw(ramp_radps2)));
    seq_add(false, 0x6083, 0, 4, ramp);
    seq_add(false, 0x6084, 0, 4, ramp);
    seq_add(false, 0x60FF, 0, 4, static_cast<std::uint32_t>(u.velocity_raw(to_radps)));
  }
  seq_add(false, 0x6060, 0, 1, static_cast<std::uint8_t>(mode));
  seq_add(true, 0x6061, 0, 1, static_cast<std::uint8_t>(mode));
  velocity_ref_radps_ = from_radps;
  ramp_radps2_ = ramp_radps2;
  last_cycle_ns_ = now_ns;
  speed_step_ = SpeedStep::kSelect;
  seq_pending_ = true;  // from the next cycle: the RPDO2 with 0x60FF acted first
}

void Master::speed_cycle(Node& n, std::int16_t target, std::int64_t now_ns, std::int16_t& torque,
                         bool& send_velocity) noexcept {
  const SpeedPhasesConfig& c = config_.speed;
  const double dt = std::max<std::int64_t>(0, now_ns - last_cycle_ns_) * 1e-9;
  last_cycle_ns_ = now_ns;
  const bool csv = speed_report_.mode == kModeCsv;
  const bool spin = phase_ == MasterPhase::kSpinningUp;
  const NodeFeedback& fb = n.feedback;
  torque = 0;
  if (speed_step_ == SpeedStep::kSelect && seq_pending_) {
    seq_pending_ = false;
    seq_start(now_ns);
  }
  auto preset = [&] {
    const std::int16_t lim = n.plan.units.max_torque_permille;
    torque = std::clamp<std::int16_t>(target, static_cast<std::int16_t>(-lim), lim);
    speed_report_.preset_torque_nm = n.plan.units.torque_nm(torque);
  };
  if (speed_step_ == SpeedStep::kRamp) {
    if (csv) {
      const double d = speed_goal_radps_ - velocity_ref_radps_;
      const double dv = ramp_radps2_ * dt;
      velocity_ref_radps_ =
          std::abs(d) <= dv ? speed_goal_radps_ : velocity_ref_radps_ + std::copysign(dv, d);
    }
    const bool at_end = !csv || velocity_ref_radps_ == speed_goal_radps_;
    if (fb.fresh) {
      const bool within = std::abs(fb.velocity_radps - speed_goal_radps_) <= c.tolerance_radps;
      if (at_end && within) {
        if (hold_since_ns_ < 0) hold_since_ns_ = now_ns;
      } else {
        hold_since_ns_ = -1;
      }
    }
    // The preset rides in RPDO1 through the hold (the drive ignores it in a velocity mode), so
    // that every torque in flight at the switch is the preset.
    if (spin && hold_since_ns_ >= 0) preset();
    if (!spin && hold_since_ns_ >= 0 && now_ns - hold_since_ns_ >= c.hold_ns) {
      // At rest for the hold (the speed loop's overshoot past 0 settled): the walk down.
      speed_step_ = SpeedStep::kDone;
      speed_report_.ramp_stopped = true;
      n.state_since_ns = now_ns;  // the walk down's states are timed from here
    } else if (spin && hold_since_ns_ >= 0 && now_ns - hold_since_ns_ >= c.hold_ns) {
      speed_report_.holding_torque_nm = fb.torque_nm;
      speed_step_ = SpeedStep::kSwitch;
      seq_clear();
      seq_add(false, 0x6060, 0, 1, static_cast<std::uint8_t>(kModeCst));
      seq_add(true, 0x6061, 0, 1, static_cast<std::uint8_t>(kModeCst));
      seq_start(now_ns);
    }
  } else if (speed_step_ == SpeedStep::kSwitch) {
    preset();
  }
  send_velocity = csv && speed_step_ != SpeedStep::kDone && speed_step_ != SpeedStep::kIdle;
}

}  // namespace wtsim::canopen
