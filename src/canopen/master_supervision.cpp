// canopen::Master, the supervision: heartbeats (the consumer, and the master's own), EMCY, the
// start-up's and the stop's timeouts; poll().

#include "wtsim/canopen/master.hpp"

namespace wtsim::canopen {

void Master::on_heartbeat(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept {
  const HeartbeatDecoded d = decode_heartbeat(f);
  if (d.error != FrameError::kNone) return;
  NodeStatus& s = n.status;
  s.nmt_seen = true;
  s.nmt = d.state;
  const HeartbeatEvent he = consumer_.on_frame(f, now_ns);
  s.heartbeat = consumer_.status(n.plan.node_id);
  auto emit = [&](MasterEventKind k) {
    MasterEvent ev;
    ev.kind = k;
    ev.node = n.plan.node_id;
    ev.time_ns = now_ns;
    ev.nmt = d.state;
    event(ev);
  };
  if (he.has(HeartbeatEvent::kLeftOperational)) {
    s.left_operational = true;
    emit(MasterEventKind::kLeftOperational);
  }
  if (d.state == NmtState::kInitialisation) {  // a boot-up
    if (phase_ == MasterPhase::kWaitBootUp) {
      n.booted = true;
      bool all = true;
      for (const Node& m : nodes_) all = all && m.booted;
      if (all) {
        phase_ = MasterPhase::kConfiguring;
        config_node_ = 0;
        start_op(now_ns);
      }
      return;
    }
    // The node reset: its configuration is gone, its PDOs stopped; no torque for it.
    s.reset_seen = true;
    s.heartbeat_lost = false;
    s.drive_state.reset();
    emit(MasterEventKind::kBootUp);
    if (phase_ == MasterPhase::kConfiguring || phase_ == MasterPhase::kEnabling ||
        phase_ == MasterPhase::kSpinningUp || phase_ == MasterPhase::kStopping) {
      fail(node_error(n, MasterErrorKind::kUnexpectedBootUp,
                      phase_ == MasterPhase::kStopping     ? StartupStep::kStop
                      : phase_ == MasterPhase::kEnabling   ? StartupStep::kEnable
                      : phase_ == MasterPhase::kSpinningUp ? StartupStep::kSpinUp
                                                           : StartupStep::kConfigure));
    }
    return;
  }
  if (he.has(HeartbeatEvent::kAlive) && s.heartbeat_lost) {
    s.heartbeat_lost = false;
    emit(MasterEventKind::kHeartbeatBack);
  }
  if (he.has(HeartbeatEvent::kLeftOperational) &&
      (phase_ == MasterPhase::kEnabling || phase_ == MasterPhase::kSpinningUp)) {
    MasterError e =
        node_error(n, MasterErrorKind::kLeftOperational,
                   phase_ == MasterPhase::kEnabling ? StartupStep::kEnable : StartupStep::kSpinUp);
    e.index = 0x1017;
    fail(e);
  }
  if (he.has(HeartbeatEvent::kUnexpectedState)) emit(MasterEventKind::kUnexpectedNmtState);
}

void Master::on_emcy(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept {
  const EmcyDecoded d = decode_emcy(f);
  if (d.error != FrameError::kNone) return;
  NodeStatus& s = n.status;
  s.emcy_history[s.emcy_count % kEmcyHistory] = EmcyRecord{d.emcy, now_ns};
  ++s.emcy_count;
  s.last_emcy = d.emcy;
  MasterEvent ev;
  ev.kind = MasterEventKind::kEmcy;
  ev.node = n.plan.node_id;
  ev.time_ns = now_ns;
  ev.emcy = d.emcy;
  event(ev);
}

void Master::consume_heartbeat_events(std::int64_t now_ns) noexcept {
  HeartbeatEvent he;
  while (consumer_.poll(now_ns, he)) {
    const int i = index_of(he.node);
    if (i < 0) continue;
    Node& n = nodes_[static_cast<std::size_t>(i)];
    n.status.heartbeat_lost = true;
    n.status.heartbeat = HeartbeatStatus::kLost;
    MasterEvent ev;
    ev.kind = MasterEventKind::kHeartbeatLost;
    ev.node = he.node;
    ev.time_ns = now_ns;
    ev.nmt = he.state;
    event(ev);
    if (phase_ == MasterPhase::kConfiguring || phase_ == MasterPhase::kEnabling ||
        phase_ == MasterPhase::kSpinningUp) {
      MasterError e = node_error(n, MasterErrorKind::kHeartbeatLost,
                                 phase_ == MasterPhase::kEnabling     ? StartupStep::kEnable
                                 : phase_ == MasterPhase::kSpinningUp ? StartupStep::kSpinUp
                                                                      : StartupStep::kConfigure);
      e.index = 0x1017;
      e.timeout_ns = std::int64_t{n.plan.heartbeat_consumer_ms} * 1'000'000;
      fail(e);
    }
  }
}

void Master::check_timeouts(std::int64_t now_ns) noexcept {
  if (seq_active_) {
    Node& n = nodes_[config_.speed.node];
    can::Frame abort;
    if (n.sdo.poll(now_ns, abort)) {
      push(abort);
      MasterError e = sdo_error(n, seq_[seq_pos_], MasterErrorKind::kSdoTimeout);
      e.abort_code = n.sdo.abort_code();
      e.aborted_by_master = true;
      e.timeout_ns = n.plan.timeouts.sdo_ns;
      seq_active_ = false;
      fail(e);
      return;
    }
  }
  switch (phase_) {
    case MasterPhase::kWaitBootUp:
      for (const Node& n : nodes_) {
        if (!n.booted && now_ns - reset_ns_ >= n.plan.timeouts.boot_up_ns) {
          MasterError e = node_error(n, MasterErrorKind::kBootUpTimeout, StartupStep::kBootUp);
          e.timeout_ns = n.plan.timeouts.boot_up_ns;
          fail(e);
          return;
        }
      }
      break;
    case MasterPhase::kConfiguring: {
      Node& n = nodes_[config_node_];
      can::Frame abort;
      if (n.sdo.poll(now_ns, abort)) {
        push(abort);
        MasterError e = sdo_error(n, n.ops[n.op], MasterErrorKind::kSdoTimeout);
        e.abort_code = n.sdo.abort_code();
        e.aborted_by_master = true;
        e.timeout_ns = n.plan.timeouts.sdo_ns;
        fail(e);
      }
      break;
    }
    case MasterPhase::kSpinningUp: {
      const Node& n = nodes_[config_.speed.node];
      if (now_ns - speed_since_ns_ >= speed_limit_ns_) {
        fail(speed_error(n, MasterErrorKind::kSpeedTimeout, StartupStep::kSpinUp));
        return;
      }
      break;
    }
    case MasterPhase::kEnabling:
    case MasterPhase::kStopping: {
      const StartupStep step =
          phase_ == MasterPhase::kEnabling ? StartupStep::kEnable : StartupStep::kStop;
      const bool ramping = phase_ == MasterPhase::kStopping &&
                           (speed_step_ == SpeedStep::kSelect || speed_step_ == SpeedStep::kRamp);
      if (ramping && now_ns - speed_since_ns_ >= speed_limit_ns_) {
        fail(speed_error(nodes_[config_.speed.node], MasterErrorKind::kSpeedTimeout,
                         StartupStep::kStop));
        return;
      }
      for (std::size_t i = 0; i < nodes_.size(); ++i) {
        const Node& n = nodes_[i];
        if (n.reached || (ramping && i == config_.speed.node)) continue;
        const std::int64_t limit = n.plan.timeouts.state_step_ns;
        if (!n.status.statusword_seen) {
          // Stopping: a node never heard of counts as done (stop_step()).
          if (phase_ == MasterPhase::kEnabling && now_ns - enable_ns_ >= limit) {
            MasterError e = node_error(n, MasterErrorKind::kNoTpdo, step);
            e.index = 0x6041;
            e.timeout_ns = limit;
            fail(e);
            return;
          }
        } else if (n.plan.commanded && now_ns - n.state_since_ns >= limit) {
          // (A monitored node's 402 state is its own controller's: it times nothing out.)
          MasterError e = node_error(n, MasterErrorKind::kStateTimeout, step);
          e.index = 0x6041;
          e.timeout_ns = limit;
          fail(e);
          return;
        }
      }
      break;
    }
    default:
      break;
  }
}

void Master::supervise(std::int64_t now_ns) noexcept {
  check_timeouts(now_ns);
  consume_heartbeat_events(now_ns);
  can::Frame hb;
  if (phase_ != MasterPhase::kIdle && producer_.poll(now_ns, NmtState::kOperational, hb)) push(hb);
}

void Master::poll(std::int64_t now_ns) noexcept {
  if (phase_ == MasterPhase::kIdle) return;
  supervise(now_ns);
}

}  // namespace wtsim::canopen
