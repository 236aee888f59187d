#include "wtsim/canopen/heartbeat.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace wtsim::canopen {
namespace {

constexpr std::int64_t kNsPerMs = 1'000'000;

bool valid_node(std::uint8_t node) noexcept {
  return node >= 1 && node <= 127;
}

bool known_state_byte(std::uint8_t b) noexcept {
  return b == 0x00 || b == 0x04 || b == 0x05 || b == 0x7F;
}

}  // namespace

std::optional<can::Frame> encode_heartbeat(std::uint8_t node, NmtState state) noexcept {
  if (!valid_node(node)) return std::nullopt;
  can::Frame f;
  f.id = kHeartbeatCobIdBase + node;
  f.len = 1;
  f.data[0] = static_cast<std::uint8_t>(state);
  return f;
}

HeartbeatDecoded decode_heartbeat(const can::Frame& f) noexcept {
  HeartbeatDecoded d;
  if (f.id <= kHeartbeatCobIdBase || f.id > kHeartbeatCobIdBase + 127) {
    d.error = FrameError::kWrongId;
    return d;
  }
  d.node = static_cast<std::uint8_t>(f.id - kHeartbeatCobIdBase);
  if (f.len != 1) {
    d.error = FrameError::kWrongLength;
    return d;
  }
  if (!known_state_byte(f.data[0])) {
    d.error = FrameError::kBadValue;
    return d;
  }
  d.state = static_cast<NmtState>(f.data[0]);
  return d;
}

// ---- producer ----

HeartbeatProducer::HeartbeatProducer(std::uint8_t node_id) : node_id_(node_id) {
  if (!valid_node(node_id)) {
    throw std::invalid_argument("heartbeat producer node id " + std::to_string(node_id) +
                                " is outside 1..127");
  }
}

void HeartbeatProducer::set_period_ms(std::uint16_t ms, std::int64_t now_ns) noexcept {
  period_ms_ = ms;
  next_due_ns_ = now_ns;  // "the heartbeat protocol begins immediately" (CiA 301)
}

void HeartbeatProducer::on_boot_up_sent(std::int64_t now_ns) noexcept {
  next_due_ns_ = now_ns + std::int64_t{period_ms_} * kNsPerMs;
}

bool HeartbeatProducer::poll(std::int64_t now_ns, NmtState state, can::Frame& out) noexcept {
  if (period_ms_ == 0 || state == NmtState::kInitialisation) return false;
  if (now_ns < next_due_ns_) return false;
  const std::int64_t period = std::int64_t{period_ms_} * kNsPerMs;
  // Due times stay on the grid t0 + k·period; a poll later than one whole period skips the
  // missed slots instead of sending them in a burst.
  next_due_ns_ += period;
  if (next_due_ns_ <= now_ns) next_due_ns_ += ((now_ns - next_due_ns_) / period + 1) * period;
  out = can::Frame{};
  out.id = kHeartbeatCobIdBase + node_id_;
  out.len = 1;
  out.data[0] = static_cast<std::uint8_t>(state);
  return true;
}

// ---- consumer ----

HeartbeatConsumer::EntryStatus HeartbeatConsumer::set_entry(std::uint8_t sub,
                                                            std::uint32_t value) noexcept {
  if (sub < 1 || sub > kMaxEntries) return EntryStatus::kBadSubIndex;
  if ((value & 0xFF000000u) != 0) return EntryStatus::kReservedBitsSet;
  const auto node = static_cast<std::uint8_t>((value >> 16) & 0xFFu);
  const std::uint32_t ms = value & 0xFFFFu;
  const bool active = valid_node(node) && ms != 0;
  if (active) {
    for (std::size_t i = 0; i < end_; ++i) {
      if (i != sub - 1u && slots_[i].node == node) return EntryStatus::kDuplicateNode;
    }
  }
  Slot& s = slots_[sub - 1u];
  s = Slot{};
  s.value = value;
  if (active) {
    s.node = node;
    s.time_ns = std::int64_t{ms} * kNsPerMs;
    end_ = std::max<std::size_t>(end_, sub);
  }
  while (end_ > 0 && slots_[end_ - 1].node == 0) --end_;
  return EntryStatus::kOk;
}

std::uint32_t HeartbeatConsumer::entry(std::uint8_t sub) const noexcept {
  if (sub < 1 || sub > kMaxEntries) return 0;
  return slots_[sub - 1u].value;
}

void HeartbeatConsumer::expect(std::uint8_t node, NmtState state) noexcept {
  if (node > 127) return;
  expected_[node] = Expectation{true, state, false};
}

void HeartbeatConsumer::expect_any(std::uint8_t node) noexcept {
  if (node > 127) return;
  expected_[node] = Expectation{};
}

HeartbeatConsumer::Slot* HeartbeatConsumer::find(std::uint8_t node) noexcept {
  if (!valid_node(node)) return nullptr;
  for (std::size_t i = 0; i < end_; ++i) {
    if (slots_[i].node == node) return &slots_[i];
  }
  return nullptr;
}

const HeartbeatConsumer::Slot* HeartbeatConsumer::find(std::uint8_t node) const noexcept {
  if (!valid_node(node)) return nullptr;
  for (std::size_t i = 0; i < end_; ++i) {
    if (slots_[i].node == node) return &slots_[i];
  }
  return nullptr;
}

HeartbeatEvent HeartbeatConsumer::on_frame(const can::Frame& f, std::int64_t now_ns) noexcept {
  HeartbeatEvent e;
  if (f.id <= kHeartbeatCobIdBase || f.id > kHeartbeatCobIdBase + 127) return e;  // not ours
  const HeartbeatDecoded d = decode_heartbeat(f);
  e.node = d.node;
  Slot* s = find(d.node);
  if (s == nullptr) return e;  // not monitored
  if (d.error != FrameError::kNone) {
    e.error = d.error;  // not a heartbeat: it neither feeds nor changes the monitoring
    return e;
  }
  e.state = d.state;
  e.previous = s->has_state ? s->state : d.state;
  const bool was_operational = s->has_state && s->state == NmtState::kOperational;
  Expectation& x = expected_[d.node];

  if (d.state == NmtState::kInitialisation) {  // boot-up: the node reset
    e.flags |= HeartbeatEvent::kBootUp;
    if (was_operational) e.flags |= HeartbeatEvent::kLeftOperational;
    if (s->has_state && s->state != d.state) e.flags |= HeartbeatEvent::kStateChanged;
    s->status = HeartbeatStatus::kNotSeen;  // monitoring restarts with its next heartbeat
    s->has_state = true;
    s->state = d.state;
    x.reported = false;
    return e;
  }

  if (s->status != HeartbeatStatus::kAlive) e.flags |= HeartbeatEvent::kAlive;
  if (s->has_state && s->state != d.state) {
    e.flags |= HeartbeatEvent::kStateChanged;
    if (was_operational) e.flags |= HeartbeatEvent::kLeftOperational;
  }
  if (x.active) {
    if (d.state != x.state) {
      if (!x.reported) e.flags |= HeartbeatEvent::kUnexpectedState;
      x.reported = true;
    } else {
      x.reported = false;
    }
  }
  s->status = HeartbeatStatus::kAlive;
  s->last_ns = now_ns;
  s->has_state = true;
  s->state = d.state;
  return e;
}

bool HeartbeatConsumer::poll(std::int64_t now_ns, HeartbeatEvent& out) noexcept {
  for (std::size_t i = 0; i < end_; ++i) {
    Slot& s = slots_[i];
    if (s.node == 0 || s.status != HeartbeatStatus::kAlive) continue;
    if (now_ns - s.last_ns <= s.time_ns) continue;
    s.status = HeartbeatStatus::kLost;
    out = HeartbeatEvent{};
    out.node = s.node;
    out.flags = HeartbeatEvent::kLost;
    out.state = s.state;
    out.previous = s.state;
    return true;
  }
  return false;
}

HeartbeatStatus HeartbeatConsumer::status(std::uint8_t node) const noexcept {
  const Slot* s = find(node);
  return s == nullptr ? HeartbeatStatus::kNotSeen : s->status;
}

std::optional<NmtState> HeartbeatConsumer::last_state(std::uint8_t node) const noexcept {
  const Slot* s = find(node);
  if (s == nullptr || !s->has_state) return std::nullopt;
  return s->state;
}

}  // namespace wtsim::canopen
