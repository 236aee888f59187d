#pragma once
// Asking a drive what it is, over SDO, without changing anything on it: the objects a drive file
// needs (config/drive_draft.hpp), read by SDO uploads (expedited or segmented) one at a time with
// an SdoClient, on the default SDO channel (0x600 + node requests, 0x580 + node answers).
//
// It sends SDO upload requests, upload segment requests and, on a timeout or a protocol error,
// the SDO abort of its own transfer; and, only when asked (enter_preoperational), one NMT "enter
// pre-operational" (000 [80 node]) before the first upload. Never an SDO download, never NMT
// start, stop or reset.
//
// The reads, in order:
//   1000:00; 1018:01..04; 1008:00; 6502:00, 6076:00, 60A9:00, 6072:00, 1017:00;
//   1016:01, 60C2:01, 60C2:02, 6007:00, 605A:00 (do they exist?); 6071:00, 606C:00, 6077:00;
//   per RPDO n = 1..4: 1400+n-1 :01 (COB-ID), :02 (type), 1600+n-1 :00, then :01..:sub0;
//   per TPDO n = 1..4: 1800+n-1 :01, :02, 1A00+n-1 :00, then :01..:sub0.
// A mapping's entries are read only when its sub0 was (at most 64 of them).
//
// Each read ends with the value (the bytes uploaded), an abort code (the drive's, e.g.
// 0x06020000 "object does not exist"; or this client's on a protocol error) or a timeout. When
// the first read times out without any answer from the node the probe fails at once
// (failed(), error(): "node 5 does not answer ..."); a later timeout is that read's outcome and
// the probe goes on.
//
// Pure: frames and time (int64 ns, any monotonic epoch) come in, frames go out through a queue
// the owner drains with pop_frame() after every call; no clock, socket or thread. Not real-time
// code: it allocates.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "wtsim/can/frame.hpp"
#include "wtsim/canopen/sdo.hpp"

namespace wtsim::canopen {

struct ProbeConfig {
  std::uint8_t node = 1;                      // 1..127
  std::int64_t sdo_timeout_ns = 500'000'000;  // each request to its answer
  bool enter_preoperational = false;          // NMT 000 [80 node] before the first upload
};

enum class ProbeOutcome : std::uint8_t { kNotAsked, kValue, kAborted, kTimedOut };
const char* to_string(ProbeOutcome o) noexcept;

struct ProbeRead {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  ProbeOutcome outcome = ProbeOutcome::kNotAsked;
  std::vector<std::uint8_t> data;  // kValue: the bytes uploaded
  std::uint32_t abort_code = 0;    // kAborted, kTimedOut (0x05040000)
  bool aborted_by_client = false;  // kAborted: this client's protocol abort, not the drive's

  // The first up to 4 bytes, little-endian.
  std::uint32_t value() const noexcept;
  // The bytes as text (a VISIBLE_STRING), up to a NUL.
  std::string text() const;
  // "1018:01 = 0x000004A3", "6007:00 aborted by the drive: 0x06020000 (Object does not exist
  // ...)", "6076:00 no answer within 500 ms".
  std::string describe(std::int64_t timeout_ns) const;
};

struct ProbeResult {
  std::uint8_t node = 0;
  std::int64_t sdo_timeout_ns = 0;
  std::vector<ProbeRead> reads;  // in the order asked
  bool answered = false;         // the node answered at least one request

  const ProbeRead* find(std::uint16_t index, std::uint8_t subindex) const noexcept;
};

class Probe {
 public:
  // Throws std::invalid_argument for a node outside 1..127 or a timeout <= 0.
  explicit Probe(const ProbeConfig& c);

  std::uint32_t response_id() const noexcept { return sdo_response_id(c_.node); }

  // Queues the NMT command (when asked) and the first upload.
  void start(std::int64_t now_ns);
  // A frame from the bus (frames other than 0x580 + node are ignored).
  void on_frame(const can::Frame& f, std::int64_t now_ns);
  // Timeouts; call at least every few ms (or at deadline_ns()).
  void poll(std::int64_t now_ns);
  // The next frame to send, oldest first.
  bool pop_frame(can::Frame& out);

  bool started() const noexcept { return started_; }
  bool done() const noexcept { return done_; }
  bool failed() const noexcept { return !error_.empty(); }
  const std::string& error() const noexcept { return error_; }
  // When the running transfer times out (0 when none runs).
  std::int64_t deadline_ns() const noexcept { return deadline_ns_; }
  const ProbeResult& result() const noexcept { return result_; }

 private:
  void add(std::uint16_t index, std::uint8_t subindex);
  void finish_read(std::int64_t now_ns);
  void next(std::int64_t now_ns);

  ProbeConfig c_;
  SdoClient sdo_;
  ProbeResult result_;
  std::size_t current_ = 0;
  bool started_ = false;
  bool done_ = false;
  std::string error_;
  std::int64_t deadline_ns_ = 0;
  std::deque<can::Frame> out_;
};

}  // namespace wtsim::canopen
