#pragma once
// CiA 301 heartbeat: the frame codec, the producer (0x1017) and the consumer (0x1016).
//
//   heartbeat  COB-ID 0x700 + id  len 1  [0] NMT state: 0x00 boot-up, 0x04 stopped,
//                                            0x05 operational, 0x7F pre-operational
//
// Producer: 0x1017 is the producer time in ms (0 = no heartbeat). The boot-up counts as the first
// heartbeat, so the next one is due one period after it; writing 0x1017 starts the heartbeat at
// once. Heartbeats are due at t0 + k·period (no drift from late polls); when polls are late by
// more than a period the missed ones are skipped, never sent in a burst. After a reset the owner
// calls set_period_ms() with the reloaded 0x1017, then on_boot_up_sent() when the boot-up goes out.
//
// Consumer: each 0x1016 sub-index n (1..127) holds (node id << 16) | time in ms (bits 24..31
// reserved, 0); an entry with node 0, node > 127 or time 0 monitors nothing. Per monitored node:
//
//   not yet seen ──heartbeat──▶ alive ──no heartbeat for longer than the time──▶ lost
//   lost ──heartbeat──▶ alive         any ──boot-up──▶ not yet seen
//
// Monitoring starts with the first heartbeat (CiA 301). A boot-up means the node reset: it is
// reported, and the node is not monitored again until its next heartbeat (its 0x1017 is back to
// its default and may be 0 until the master configures it again). A loss is reported once.
//
// Time is passed in, in ns (int64, any epoch, monotonic). Pure and real-time safe after
// construction: fixed storage, no allocation, no exception on the cyclic path.

#include <array>
#include <cstdint>
#include <optional>

#include "wtsim/can/frame.hpp"
#include "wtsim/canopen/frame_error.hpp"
#include "wtsim/canopen/nmt.hpp"

namespace wtsim::canopen {

inline constexpr std::uint32_t kHeartbeatCobIdBase = 0x700;

// Real-time safe. The heartbeat (or, for kInitialisation, the boot-up) of node; nullopt when the
// node id is outside 1..127.
std::optional<can::Frame> encode_heartbeat(std::uint8_t node, NmtState state) noexcept;

struct HeartbeatDecoded {
  FrameError error = FrameError::kNone;
  std::uint8_t node = 0;
  NmtState state = NmtState::kInitialisation;  // kInitialisation: a boot-up
};
// Real-time safe. Checks COB-ID 0x701..0x77F, length 1 and a state byte of 0x00/0x04/0x05/0x7F.
HeartbeatDecoded decode_heartbeat(const can::Frame& f) noexcept;

class HeartbeatProducer {
 public:
  // Setup: throws std::invalid_argument unless 1 <= node_id <= 127. Production is off (0 ms)
  // until set_period_ms().
  explicit HeartbeatProducer(std::uint8_t node_id);

  // Real-time safe. 0x1017 written or reloaded: period in ms, 0 turns production off. The next
  // heartbeat is due at once (now_ns).
  void set_period_ms(std::uint16_t ms, std::int64_t now_ns) noexcept;
  std::uint16_t period_ms() const noexcept { return period_ms_; }

  // Real-time safe. The boot-up was sent at now_ns: it counts as a heartbeat, the next is due
  // one period later.
  void on_boot_up_sent(std::int64_t now_ns) noexcept;

  // Real-time safe. When a heartbeat is due at now_ns (production on, state not
  // Initialisation), fills `out` with 0x700 + id [state] and returns true.
  bool poll(std::int64_t now_ns, NmtState state, can::Frame& out) noexcept;

 private:
  std::uint8_t node_id_;
  std::uint16_t period_ms_ = 0;
  std::int64_t next_due_ns_ = 0;
};

enum class HeartbeatStatus : std::uint8_t { kNotSeen, kAlive, kLost };

// What one received frame (or one poll) tells about one monitored node. A frame can carry more
// than one finding, hence flags.
struct HeartbeatEvent {
  static constexpr std::uint8_t kAlive = 0x01;            // first heartbeat, or back after a loss
  static constexpr std::uint8_t kLost = 0x02;             // no heartbeat within the time (poll)
  static constexpr std::uint8_t kBootUp = 0x04;           // boot-up seen: the node reset
  static constexpr std::uint8_t kStateChanged = 0x08;     // state differs from the last heartbeat
  static constexpr std::uint8_t kLeftOperational = 0x10;  // it was operational and is no more
  static constexpr std::uint8_t kUnexpectedState = 0x20;  // differs from expect(); once
  FrameError error = FrameError::kNone;  // a malformed frame on 0x701..0x77F (flags 0)
  std::uint8_t node = 0;
  std::uint8_t flags = 0;                         // 0: nothing to report
  NmtState state = NmtState::kInitialisation;     // reported now (kLost: the last one seen)
  NmtState previous = NmtState::kInitialisation;  // the one before (valid with kStateChanged)
  bool has(std::uint8_t flag) const noexcept { return (flags & flag) != 0; }
};

class HeartbeatConsumer {
 public:
  static constexpr std::size_t kMaxEntries = 127;  // 0x1016 sub-indices 1..127

  enum class EntryStatus : std::uint8_t {
    kOk,
    kBadSubIndex,      // outside 1..127 (SDO abort 0x06090011)
    kDuplicateNode,    // another entry already monitors that node (SDO abort 0x06040043)
    kReservedBitsSet,  // bits 24..31 not 0 (SDO abort 0x06090030)
  };

  // Real-time safe. 0x1016 sub-index `sub` written with (node << 16) | time_ms. The entry's node
  // is not monitored again until its next heartbeat; a refused value changes nothing.
  EntryStatus set_entry(std::uint8_t sub, std::uint32_t value) noexcept;
  // Real-time safe. The value of sub-index `sub` (0 when out of range or never written).
  std::uint32_t entry(std::uint8_t sub) const noexcept;

  // Real-time safe. From the next heartbeat of `node`, report (once per mismatch) a state other
  // than `state`; e.g. operational once the master has started the node.
  void expect(std::uint8_t node, NmtState state) noexcept;
  // Real-time safe. No expectation for `node` any more.
  void expect_any(std::uint8_t node) noexcept;

  // Real-time safe. A received frame at now_ns. Frames that are not heartbeats of a monitored
  // node give an event with flags 0.
  HeartbeatEvent on_frame(const can::Frame& f, std::int64_t now_ns) noexcept;

  // Real-time safe. Reports the next monitored node whose heartbeat is overdue at now_ns (now −
  // last heartbeat > its time) as kLost, once; call until it returns false.
  bool poll(std::int64_t now_ns, HeartbeatEvent& out) noexcept;

  // Real-time safe. The status and last reported state of `node` (kNotSeen / nullopt when not
  // monitored or not seen).
  HeartbeatStatus status(std::uint8_t node) const noexcept;
  std::optional<NmtState> last_state(std::uint8_t node) const noexcept;

 private:
  struct Slot {
    std::uint32_t value = 0;
    std::uint8_t node = 0;  // 0: monitors nothing
    std::int64_t time_ns = 0;
    HeartbeatStatus status = HeartbeatStatus::kNotSeen;
    std::int64_t last_ns = 0;
    bool has_state = false;
    NmtState state = NmtState::kInitialisation;
  };
  struct Expectation {
    bool active = false;
    NmtState state = NmtState::kOperational;
    bool reported = false;
  };
  Slot* find(std::uint8_t node) noexcept;
  const Slot* find(std::uint8_t node) const noexcept;

  std::array<Slot, kMaxEntries> slots_{};
  std::size_t end_ = 0;  // one past the last slot that monitors a node: the scans stop there
  std::array<Expectation, 128> expected_{};  // by node id
};

}  // namespace wtsim::canopen
