#pragma once
// Buses. A Transport moves CAN frames: SocketCAN (socketcan.hpp), or the offline bench's
// in-process frame bus (in_process_bus.hpp). What the frames mean is CANopen's
// (wtsim/canopen/). Every send/receive is real-time safe: non-blocking, returns a status, never
// throws.

#include <cstdint>

#include "wtsim/can/frame.hpp"

namespace wtsim::can {

enum class SendStatus { kOk, kBufferFull, kDown, kRefused, kError };
enum class RecvStatus { kMessage, kTimeout, kDown, kError };

struct BusStats {
  std::uint64_t sent = 0;
  std::uint64_t received = 0;
  std::uint64_t send_buffer_full = 0;  // ENOBUFS / EAGAIN: dropped, cycle not blocked
  std::uint64_t send_errors = 0;
  std::uint64_t rejected = 0;      // frames received that nobody here could use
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

}  // namespace wtsim::can
