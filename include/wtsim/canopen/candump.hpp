#pragma once
// The bus log's line: a frame as `candump -L` writes it, "(1700000000.123456) vcan0 181#0F00..."
// (the timestamp in seconds of CLOCK_REALTIME, the interface, the id in hex, the data bytes in
// hex), written by the real-time programs' --bus-log and read back by wtsim identify
// (config/run_log.hpp). One codec, both directions. Reading also takes what candump writes
// beyond wtsim's frames: an 8-digit (extended) id, a remote frame (ID#R) and CAN FD
// (ID##<flags>DATA, up to 64 bytes). format_candump_line is real-time safe; parse_candump_line
// allocates only the reason it gives for a line that is not a frame.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "wtsim/can/frame.hpp"

namespace wtsim::canopen {

// One line of the log, as read.
struct CandumpLine {
  std::int64_t sec = 0;  // the timestamp's whole seconds
  double frac = 0.0;     // and its fraction
  std::uint32_t id = 0;
  bool extended = false;  // an 8-digit (29-bit) id
  bool rtr = false;       // a remote frame (no data)
  std::uint8_t len = 0;
  std::uint8_t data[64] = {};
};

// Reads one line into out: "" when it is a candump -L frame, else why not (what was expected,
// quoting the token). Blanks around the tokens are skipped; nothing after the frame is read.
std::string parse_candump_line(std::string_view line, CandumpLine& out);

// Writes f as one line without its newline, "(sec.usec) iface ID#DATA" (3-digit id, data in
// upper-case hex), at realtime_ns (CLOCK_REALTIME, ns); returns what snprintf returns.
int format_candump_line(char* buf, std::size_t size, std::int64_t realtime_ns,
                        std::string_view iface, const can::Frame& f) noexcept;

}  // namespace wtsim::canopen
