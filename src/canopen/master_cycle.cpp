// canopen::Master, the cycle: SYNC, each node's TPDO1 in, its RPDO1 out, the CiA 402 walk up
// (enabling), in kReady and down (the stop).

#include <algorithm>
#include <array>

#include "wtsim/canopen/master.hpp"

namespace wtsim::canopen {

namespace {

constexpr std::uint16_t kSwFault = 0x0008;  // statusword bit 3

std::uint16_t le16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}

}  // namespace

void Master::on_tpdo(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept {
  if (!started_ || !cycling()) return;
  if (f.len != n.tpdo.length) {
    ++n.status.tpdo_length_errors;
    return;
  }
  NodeFeedback& fb = n.feedback;
  NodeStatus& s = n.status;
  const std::uint16_t sw = le16(&f.data[n.tpdo.statusword]);
  fb.fresh = true;
  fb.valid = true;
  fb.time_ns = now_ns;
  fb.statusword = sw;
  fb.velocity_raw = load_le_value<std::int32_t>(&f.data[n.tpdo.velocity]);
  fb.velocity_radps = n.plan.units.velocity_radps(fb.velocity_raw);
  if (n.tpdo.torque >= 0) {
    fb.torque_permille = load_le_value<std::int16_t>(&f.data[n.tpdo.torque]);
    fb.torque_nm = n.plan.units.torque_nm(fb.torque_permille);
  }
  ++s.tpdo_count;

  const std::optional<DriveState> st = decode_statusword(sw);
  const bool was_oe = s.drive_state == DriveState::kOperationEnabled;
  const bool fault = (sw & kSwFault) != 0;
  if (!s.statusword_seen || st != n.last_state) {
    n.last_state = st;
    n.state_since_ns = now_ns;
  }
  auto emit = [&](MasterEventKind k) {
    MasterEvent ev;
    ev.kind = k;
    ev.node = n.plan.node_id;
    ev.time_ns = now_ns;
    ev.statusword = sw;
    event(ev);
  };
  if (fault && !s.fault) emit(MasterEventKind::kFault);
  if (!fault && s.fault) emit(MasterEventKind::kFaultCleared);
  if (phase_ == MasterPhase::kReady && was_oe && st != DriveState::kOperationEnabled && !fault)
    emit(MasterEventKind::kLeftOperationEnabled);
  s.statusword_seen = true;
  s.statusword = sw;
  s.drive_state = st;
  s.fault = fault;
}

void Master::begin_cycle(std::int64_t now_ns) noexcept {
  if (phase_ == MasterPhase::kIdle) return;
  check_timeouts(now_ns);
  consume_heartbeat_events(now_ns);
  if (cycling()) {
    for (Node& n : nodes_) {
      if (cycle_begun_ && !n.feedback.fresh) ++n.status.tpdo_missed;
      n.feedback.fresh = false;
    }
    cycle_begun_ = true;
    push(sync_.next_frame());
  }
  can::Frame hb;
  if (producer_.poll(now_ns, NmtState::kOperational, hb)) push(hb);
}

std::uint16_t Master::enable_step(Node& n, std::int64_t now_ns) noexcept {
  if (!n.status.statusword_seen) return controlword::kDisableVoltage;
  const MasterStep m = n.walker.next(n.status.statusword, DriveGoal::kOperationEnabled);
  if (m.controlword & controlword::kFaultReset) n.reset_sent = true;
  if (m.fault) {
    if (!n.reset_sent) {
      MasterError e = node_error(n, MasterErrorKind::kDriveFault, StartupStep::kEnable);
      e.index = 0x6041;
      fail(e);
    }
  } else {
    n.reset_sent = false;
  }
  (void)now_ns;
  n.reached = m.reached;
  return m.controlword;
}

std::uint16_t Master::run_step(Node& n) noexcept {
  NodeStatus& s = n.status;
  const bool oe = s.drive_state == DriveState::kOperationEnabled;
  const DriveGoal goal =
      (oe || s.recovering) ? DriveGoal::kOperationEnabled : DriveGoal::kSwitchOnDisabled;
  const MasterStep m = n.walker.next(s.statusword, goal);
  if (s.recovering && m.reached) s.recovering = false;
  return m.controlword;
}

std::uint16_t Master::stop_step(Node& n) noexcept {
  const NodeStatus& s = n.status;
  if (n.reached) return s.controlword;
  if (!s.statusword_seen || s.heartbeat_lost || !s.drive_state) {
    if (!s.statusword_seen || s.heartbeat_lost) n.reached = true;
    return controlword::kDisableVoltage;
  }
  switch (*s.drive_state) {
    case DriveState::kOperationEnabled:
      if (n.zero_cycles_left > 0) {
        --n.zero_cycles_left;
        return controlword::kEnableOperation;  // torque 0 actuated while still controlled
      }
      return controlword::kDisableOperation;  // 5 → Switched on
    case DriveState::kSwitchedOn:
      return controlword::kShutdown;  // 6 → Ready to switch on
    case DriveState::kReadyToSwitchOn:
      n.reached = true;
      return controlword::kShutdown;
    case DriveState::kSwitchOnDisabled:
    case DriveState::kFault:
    case DriveState::kNotReadyToSwitchOn:
      n.reached = true;
      return controlword::kDisableVoltage;
    case DriveState::kQuickStopActive:
    case DriveState::kFaultReactionActive:
      return controlword::kDisableVoltage;  // wait for Switch on disabled / Fault
  }
  return controlword::kDisableVoltage;
}

void Master::finish_cycle(std::span<const std::int16_t> targets, std::int64_t now_ns) noexcept {
  if (!cycling()) return;
  const bool torque_phase = phase_ == MasterPhase::kReady;
  std::array<std::uint16_t, kMasterMaxNodes> cw{};
  std::array<std::int16_t, kMasterMaxNodes> torque{};
  std::array<bool, kMasterMaxNodes> velocity{};  // RPDO2 with 0x60FF (CSV)
  bool all_reached = true;
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    Node& n = nodes_[i];
    NodeStatus& s = n.status;
    if (!n.plan.commanded) {
      // Monitored: no RPDO. Enabling waits for its first TPDO1 only; the stop counts it as done
      // (begin_stop()).
      if (phase_ == MasterPhase::kEnabling) n.reached = s.statusword_seen;
      all_reached = all_reached && n.reached;
      continue;
    }
    const bool recovering = s.recovering;  // torque only from the cycle after the recovery
    switch (phase_) {
      case MasterPhase::kEnabling:
        cw[i] = enable_step(n, now_ns);
        break;
      case MasterPhase::kSpinningUp:
        // Every commanded drive stays in Operation enabled (the others at torque 0).
        cw[i] = controlword::kEnableOperation;
        if (s.drive_state != DriveState::kOperationEnabled || s.fault) {
          fail(node_error(
              n, s.fault ? MasterErrorKind::kDriveFault : MasterErrorKind::kLeftOperationEnabled,
              StartupStep::kSpinUp));
        } else if (i == config_.speed.node) {
          speed_cycle(n, i < targets.size() ? targets[i] : std::int16_t{0}, now_ns, torque[i],
                      velocity[i]);
        }
        break;
      case MasterPhase::kReady:
        cw[i] = run_step(n);
        break;
      case MasterPhase::kStopping:
        if (i == config_.speed.node &&
            (speed_step_ == SpeedStep::kSelect || speed_step_ == SpeedStep::kRamp)) {
          if (s.drive_state == DriveState::kOperationEnabled && !s.fault && !s.heartbeat_lost) {
            cw[i] = controlword::kEnableOperation;  // its speed loop ramps it to rest
            std::int16_t zero = 0;
            speed_cycle(n, 0, now_ns, zero, velocity[i]);
            all_reached = false;
            continue;
          }
          speed_step_ = SpeedStep::kDone;  // the drive's own reaction
        }
        cw[i] = stop_step(n);
        if (i == config_.speed.node && !speed_report_.disabled &&
            cw[i] != controlword::kEnableOperation) {
          speed_report_.disabled = true;
          speed_report_.disable_speed_radps = n.feedback.velocity_radps;
        }
        break;
      default:
        cw[i] = controlword::kDisableVoltage;
        break;
    }
    all_reached = all_reached && n.reached;
    const bool enabled = s.drive_state == DriveState::kOperationEnabled && !s.fault &&
                         !recovering && !s.recovering && !s.heartbeat_lost;
    if (torque_phase && enabled) {
      const std::int16_t t = i < targets.size() ? targets[i] : std::int16_t{0};
      const std::int16_t lim = n.plan.units.max_torque_permille;
      if (t > lim || t < -lim) ++s.clamped_targets;
      torque[i] = std::clamp<std::int16_t>(t, static_cast<std::int16_t>(-lim), lim);
    }
  }
  if (phase_ == MasterPhase::kFailed) {  // failed in this cycle: everything off
    cw.fill(controlword::kDisableVoltage);
    torque.fill(0);
    velocity.fill(false);
  }
  if (phase_ == MasterPhase::kStopping && all_reached) {
    // Not to a monitored node: its own controller still runs it, and leaving NMT operational
    // would fault it.
    for (const Node& n : nodes_) {
      if (n.plan.commanded) push(*encode_nmt(NmtCommand::kEnterPreOperational, n.plan.node_id));
    }
    for (const Node& n : nodes_) consumer_.expect_any(n.plan.node_id);
    phase_ = MasterPhase::kStopped;
    return;
  }
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    Node& n = nodes_[i];
    if (!n.plan.commanded) continue;  // never an RPDO to a monitored node
    can::Frame f;
    f.id = 0x200u + n.plan.node_id;
    f.len = n.rpdo.length;
    store_le_value(cw[i], &f.data[n.rpdo.controlword]);
    store_le_value(torque[i], &f.data[n.rpdo.target]);
    n.status.controlword = cw[i];
    n.status.target_permille = torque[i];
    push(f);
    if (velocity[i]) {
      can::Frame v;
      v.id = 0x300u + n.plan.node_id;
      v.len = 4;
      store_le_value(n.plan.units.velocity_raw(velocity_ref_radps_), v.data);
      push(v);
    }
  }
  if (phase_ == MasterPhase::kEnabling && all_reached) {
    if (config_.speed.spin_up && begin_spin_up(now_ns)) return;
    for (const Node& n : nodes_) consumer_.expect(n.plan.node_id, NmtState::kOperational);
    phase_ = MasterPhase::kReady;
  }
}

void Master::begin_stop(std::int64_t now_ns, bool ramp_allowed) noexcept {
  (void)now_ns;
  if (phase_ == MasterPhase::kStopping || phase_ == MasterPhase::kStopped) return;
  if (!started_) {
    for (Node& n : nodes_) {
      can::Frame abort;
      if (n.sdo.abort(abort_code::kGeneral, abort)) push(abort);
    }
    phase_ = MasterPhase::kStopped;
    return;
  }
  for (Node& n : nodes_) {
    n.reached = !n.plan.commanded;  // a monitored node is not walked down
    n.zero_cycles_left = config_.stop_zero_torque_cycles;
    n.status.recovering = false;
    n.state_since_ns = now_ns;
  }
  phase_ = MasterPhase::kStopping;
  if (seq_active_) {  // a spin-up's transfer
    can::Frame abort;
    if (nodes_[config_.speed.node].sdo.abort(abort_code::kGeneral, abort)) push(abort);
    seq_active_ = false;
  }
  seq_pending_ = false;
  speed_step_ = SpeedStep::kIdle;
  if (ramp_allowed) begin_ramp_stop(now_ns);
}

bool Master::request_fault_reset(std::size_t i) noexcept {
  // Nothing leaves a drive's fault but the owner of that drive: not the master's, a monitored one.
  if (i >= nodes_.size() || !nodes_[i].plan.commanded) return false;
  Node& n = nodes_[i];
  n.walker.request_fault_reset();
  if (phase_ == MasterPhase::kReady) n.status.recovering = true;
  return true;
}

}  // namespace wtsim::canopen
