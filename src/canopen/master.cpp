// canopen::Master (see master.hpp): construction, the frame and event queues, the failure record,
// start(), and the frames in, each to its job (master_internal.hpp lists the files).

#include "wtsim/canopen/master.hpp"

namespace wtsim::canopen {

namespace {
const MasterConfig& validated(const MasterConfig& c) {
  validate(c);
  return c;
}
}  // namespace

Master::Master(const MasterConfig& c)
    : config_(validated(c)), producer_(c.node_id), sync_(c.sync_counter_overflow) {
  nodes_.reserve(c.nodes.size());
  const bool speed = c.speed.spin_up || c.speed.ramp_stop;
  for (std::size_t i = 0; i < c.nodes.size(); ++i)
    nodes_.emplace_back(c.nodes[i], speed && i == c.speed.node);
}

int Master::index_of(std::uint8_t id) const noexcept {
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (nodes_[i].plan.node_id == id) return static_cast<int>(i);
  }
  return -1;
}

void Master::push(const can::Frame& f) noexcept {
  if (frame_count_ == frames_.size()) {
    ++frames_dropped_;
    return;
  }
  frames_[(frame_head_ + frame_count_) % frames_.size()] = f;
  ++frame_count_;
}

bool Master::pop_frame(can::Frame& out) noexcept {
  if (frame_count_ == 0) return false;
  out = frames_[frame_head_];
  frame_head_ = (frame_head_ + 1) % frames_.size();
  --frame_count_;
  return true;
}

void Master::event(const MasterEvent& e) noexcept {
  if (event_count_ == events_.size()) {  // overwrite the oldest
    event_head_ = (event_head_ + 1) % events_.size();
    --event_count_;
    ++events_dropped_;
  }
  events_[(event_head_ + event_count_) % events_.size()] = e;
  ++event_count_;
}

bool Master::pop_event(MasterEvent& out) noexcept {
  if (event_count_ == 0) return false;
  out = events_[event_head_];
  event_head_ = (event_head_ + 1) % events_.size();
  --event_count_;
  return true;
}

MasterError Master::node_error(const Node& n, MasterErrorKind k, StartupStep s) const noexcept {
  MasterError e;
  e.kind = k;
  e.node = n.plan.node_id;
  e.step = s;
  e.statusword = n.status.statusword;
  e.controlword = n.status.controlword;
  e.has_state = n.status.drive_state.has_value();
  if (e.has_state) e.state = *n.status.drive_state;
  e.last_emcy = n.status.last_emcy.error_code;
  return e;
}

MasterError Master::sdo_error(const Node& n, const SdoOp& o, MasterErrorKind k) const noexcept {
  MasterError e = node_error(n, k, o.step);
  e.index = o.index;
  e.subindex = o.subindex;
  e.upload = o.upload;
  if (!o.upload) e.expected = o.value;  // the value written
  return e;
}

void Master::fail(MasterError e) noexcept {
  if (phase_ == MasterPhase::kFailed) return;
  if (!error_) error_ = e;  // the first error is the one kept (a stop after a failure may fail)
  // An SDO transfer in progress (another node's) is aborted.
  for (Node& n : nodes_) {
    can::Frame abort;
    if (n.sdo.abort(abort_code::kGeneral, abort)) push(abort);
  }
  phase_ = MasterPhase::kFailed;
}

bool Master::cycling() const noexcept {
  switch (phase_) {
    case MasterPhase::kEnabling:
    case MasterPhase::kSpinningUp:
    case MasterPhase::kReady:
    case MasterPhase::kStopping:
      return true;
    case MasterPhase::kFailed:
      return started_;
    default:
      return false;
  }
}

void Master::start(std::int64_t now_ns) noexcept {
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    Node& n = nodes_[i];
    can::Frame abort;
    if (n.sdo.abort(abort_code::kGeneral, abort)) push(abort);
    n.walker = Drive402Master{};
    n.op = 0;
    n.booted = false;
    n.reached = false;
    n.reset_sent = false;
    n.zero_cycles_left = 0;
    n.last_state.reset();
    n.state_since_ns = now_ns;
    n.status = NodeStatus{};
    n.status.node_id = n.plan.node_id;
    const bool has_torque = n.feedback.has_torque;
    n.feedback = NodeFeedback{};
    n.feedback.has_torque = has_torque;
    consumer_.set_entry(static_cast<std::uint8_t>(i + 1), 0);  // watched once configured
    consumer_.expect_any(n.plan.node_id);
  }
  error_ = MasterError{};
  supported_modes_ = 0;
  speed_step_ = SpeedStep::kIdle;
  seq_active_ = false;
  seq_pending_ = false;
  speed_report_ = SpeedReport{};
  started_ = false;
  cycle_begun_ = false;
  config_node_ = 0;
  reset_ns_ = now_ns;
  sync_.reset();
  phase_ = MasterPhase::kWaitBootUp;
  if (config_.broadcast_reset) {
    push(*encode_nmt(NmtCommand::kResetCommunication, 0));
  } else {
    for (const Node& n : nodes_) push(*encode_nmt(NmtCommand::kResetCommunication, n.plan.node_id));
  }
  producer_.set_period_ms(config_.heartbeat_ms, now_ns);
  supervise(now_ns);
}

// ---- the frames in ----

bool Master::on_frame(const can::Frame& f, std::int64_t now_ns) noexcept {
  if (phase_ == MasterPhase::kIdle) return false;
  const std::uint32_t id = f.id;
  for (Node& n : nodes_) {
    const std::uint8_t nid = n.plan.node_id;
    if (id == kHeartbeatCobIdBase + nid) {
      on_heartbeat(n, f, now_ns);
      return true;
    }
    if (id == n.sdo.response_id()) {
      on_sdo(n, f, now_ns);
      return true;
    }
    if (id == kEmcyCobIdBase + nid) {
      on_emcy(n, f, now_ns);
      return true;
    }
    if (id == 0x180u + nid) {
      on_tpdo(n, f, now_ns);
      return true;
    }
  }
  return false;
}

}  // namespace wtsim::canopen
