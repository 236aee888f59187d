#pragma once
// Buses. A Transport moves CAN frames (SocketCAN, or the in-process frame bus); a Link moves
// messages: a FrameLink runs them through the codec over a Transport, the ideal in-process
// link passes them as they are (no quantization; the offline analysis default).
// Every send/receive is real-time safe: non-blocking, returns a status, never throws.

#include <cstdint>

#include "wtsim/can/codec.hpp"
#include "wtsim/can/messages.hpp"

namespace wtsim::can {

enum class SendStatus { kOk, kBufferFull, kDown, kRefused, kError };
enum class RecvStatus { kMessage, kTimeout, kDown, kError };

struct BusStats {
  std::uint64_t sent = 0;
  std::uint64_t received = 0;
  std::uint64_t send_buffer_full = 0;  // ENOBUFS / EAGAIN: dropped, cycle not blocked
  std::uint64_t send_errors = 0;
  std::uint64_t rejected = 0;      // frames not ours, wrong length, bad values
  std::uint64_t clamped = 0;       // values clamped to their signal's range before sending
  std::uint64_t refused = 0;       // non-finite values, never sent
  std::uint64_t error_frames = 0;  // CAN error frames seen
  std::uint64_t bus_off = 0;
  std::uint64_t controller_problems = 0;
  std::uint64_t rx_overflow_drops = 0;  // the kernel's receive-queue drop counter
  std::uint64_t down_events = 0;        // interface found down
};

class Transport {
 public:
  virtual ~Transport() = default;
  virtual SendStatus send(const Frame& f) noexcept = 0;
  // Waits until a frame arrives or CLOCK_MONOTONIC reaches deadline_ns (a deadline in the past
  // polls). rx_time_ns gets the kernel receive timestamp (CLOCK_REALTIME) or 0.
  virtual RecvStatus receive(Frame& f, std::int64_t deadline_ns,
                             std::int64_t& rx_time_ns) noexcept = 0;
  virtual BusStats& stats() noexcept = 0;
};

class Link {
 public:
  virtual ~Link() = default;
  virtual SendStatus send(const Message& m) noexcept = 0;
  virtual RecvStatus receive(Message& m, std::int64_t deadline_ns) noexcept = 0;
  virtual BusStats& stats() noexcept = 0;
};

// Messages through the codec over a frame transport. Frames that do not decode are counted as
// rejected and skipped; heartbeats are counted and passed on.
class FrameLink final : public Link {
 public:
  FrameLink(Transport& t, const Codec& codec) : t_(t), codec_(codec) {}
  SendStatus send(const Message& m) noexcept override;
  RecvStatus receive(Message& m, std::int64_t deadline_ns) noexcept override;
  BusStats& stats() noexcept override { return t_.stats(); }
  // The frame of the last send() or receive() (for bus logs).
  const Frame& last_frame() const noexcept { return last_; }
  std::int64_t last_rx_time_ns() const noexcept { return last_rx_ns_; }

 private:
  Transport& t_;
  const Codec& codec_;
  Frame last_;
  std::int64_t last_rx_ns_ = 0;
};

}  // namespace wtsim::can
