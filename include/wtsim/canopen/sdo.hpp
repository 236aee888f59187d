#pragma once
// SDO: confirmed access to an object dictionary (CiA 301 §7.2.4), server (device) and client
// (master) side, on the default channel of the predefined connection set: requests (client ->
// server) on 0x600 + node id, responses (server -> client) on 0x580 + node id. Every frame has 8
// bytes: a command byte, the index (u16 little-endian), the subindex, then 4 bytes of data; the
// segments carry a command byte and 7 data bytes.
//
//   command byte        client -> server                  server -> client
//   initiate download   001 0 nn e s: 0x23/27/2B/2F       011 00000 (0x60)
//                       (4/3/2/1 bytes expedited),
//                       0x21 (segmented, d = size u32)
//   download segment    000 t nnn c (7 - n bytes)         001 t 0000 (0x20 | t << 4)
//   initiate upload     010 00000 (0x40)                  010 0 nn e s: 0x43/47/4B/4F
//                                                         (expedited), 0x41 (segmented,
//                                                         d = size u32)
//   upload segment      011 t 0000 (0x60 | t << 4)        000 t nnn c (7 - n bytes)
//   abort               100 00000 (0x80), index, sub, code u32 (either side; never answered)
//
// n is the number of bytes at the end that hold no data; t, the toggle bit, is 0 in the first
// segment and alternates (a repeated t aborts with 0x05030000); c = 1 marks the last segment.
// Block transfers (command specifiers 5 and 6) are not supported: 0x05040001.
//
// The server does not know the NMT state: the caller gives it no frame in NMT stopped.
// Both sides are pure state machines: they take a frame and the time and give the frame to send.
// No clock, no socket; after construction (which allocates the transfer buffer) every method is
// real-time safe: no allocation, no exception.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <type_traits>
#include <vector>

#include "wtsim/can/frame.hpp"
#include "wtsim/canopen/object_dictionary.hpp"

namespace wtsim::canopen {

inline constexpr std::uint32_t sdo_request_id(std::uint8_t node) {
  return 0x600u + node;
}
inline constexpr std::uint32_t sdo_response_id(std::uint8_t node) {
  return 0x580u + node;
}

// A number as its little-endian bytes, and back (T: an integer type or float). Real-time safe.
template <class T>
void store_le_value(T v, std::uint8_t* out) noexcept {
  static_assert((std::is_integral_v<T> && sizeof(T) <= 4) || std::is_same_v<T, float>);
  std::uint32_t raw = 0;
  if constexpr (std::is_same_v<T, float>) {
    std::memcpy(&raw, &v, sizeof raw);
  } else {
    raw = static_cast<std::uint32_t>(v);
  }
  for (std::size_t i = 0; i < sizeof(T); ++i) out[i] = static_cast<std::uint8_t>(raw >> (8 * i));
}
template <class T>
T load_le_value(const std::uint8_t* in) noexcept {
  static_assert((std::is_integral_v<T> && sizeof(T) <= 4) || std::is_same_v<T, float>);
  std::uint32_t raw = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) raw |= std::uint32_t{in[i]} << (8 * i);
  if constexpr (std::is_same_v<T, float>) {
    float f = 0.0f;
    std::memcpy(&f, &raw, sizeof f);
    return f;
  } else if constexpr (std::is_same_v<T, bool>) {
    return raw != 0;
  } else {
    return static_cast<T>(static_cast<std::make_unsigned_t<T>>(raw));
  }
}

// An abort frame: 80 <index lo> <index hi> <sub> <code u32 LE>. Real-time safe.
can::Frame sdo_abort_frame(std::uint32_t cob_id, std::uint16_t index, std::uint8_t subindex,
                           std::uint32_t code) noexcept;

// The device side: answers requests on 0x600 + the dictionary's node id from that dictionary
// (its sdo_read/sdo_write, so access, length, range and the write hooks apply). One transfer at a
// time; a new initiate request replaces an unfinished transfer. A segmented download is stored
// only when its last segment has arrived (all or nothing). Frames of another COB-ID, or with
// fewer than 8 bytes, are ignored.
class SdoServer {
 public:
  // Allocates a transfer buffer of od.max_entry_size() bytes. timeout_ns: a segmented transfer
  // idle for that long is aborted by poll() with 0x05040000.
  explicit SdoServer(ObjectDictionary& od, std::int64_t timeout_ns = 1'000'000'000);

  std::uint32_t request_id() const noexcept { return sdo_request_id(od_.node_id()); }
  std::uint32_t response_id() const noexcept { return sdo_response_id(od_.node_id()); }

  // Handles one received frame: true when `response` holds the frame to send. Real-time safe.
  bool on_frame(const can::Frame& request, std::int64_t now_ns, can::Frame& response) noexcept;
  // True (an abort 0x05040000 in `response`) when a segmented transfer has timed out.
  // Real-time safe.
  bool poll(std::int64_t now_ns, can::Frame& response) noexcept;
  // Drops any transfer in progress (NMT reset communication). Real-time safe.
  void reset() noexcept { phase_ = Phase::kIdle; }
  bool busy() const noexcept { return phase_ != Phase::kIdle; }

 private:
  enum class Phase { kIdle, kDownload, kUpload };
  can::Frame abort(std::uint16_t index, std::uint8_t sub, std::uint32_t code) noexcept;
  bool initiate_download(const can::Frame& f, std::int64_t now_ns, can::Frame& out) noexcept;
  bool download_segment(const can::Frame& f, std::int64_t now_ns, can::Frame& out) noexcept;
  bool initiate_upload(const can::Frame& f, std::int64_t now_ns, can::Frame& out) noexcept;
  bool upload_segment(const can::Frame& f, std::int64_t now_ns, can::Frame& out) noexcept;

  ObjectDictionary& od_;
  std::int64_t timeout_ns_;
  std::vector<std::uint8_t> buffer_;
  Phase phase_ = Phase::kIdle;
  std::uint16_t index_ = 0;
  std::uint8_t sub_ = 0;
  bool toggle_ = false;
  bool size_indicated_ = false;
  std::size_t size_ = 0;  // indicated (download) or total (upload) bytes
  std::size_t pos_ = 0;   // bytes transferred so far
  std::int64_t deadline_ns_ = 0;
};

// The master side: one transfer at a time, driven by the caller. start_upload/start_download
// give the first request; each response from the server, given to on_frame, gives the next
// request until the transfer is done, aborted (by the server: its code; by this client on a
// protocol error: the code it sends, e.g. 0x05030000 for a toggle bit not alternated) or timed
// out (poll(): no response within timeout_ns of the last request; an abort 0x05040000 is sent).
// A download of 1..4 bytes is expedited, a longer one (or an empty one) segmented with its size
// indicated.
class SdoClient {
 public:
  struct Config {
    std::uint8_t server_node = 1;           // 1..127
    std::int64_t timeout_ns = 500'000'000;  // abort a transfer with no response in this time
    std::size_t capacity = 256;             // the largest transfer, in bytes
  };
  enum class State { kIdle, kBusy, kDone, kAborted, kTimedOut };

  // Allocates the transfer buffer.
  explicit SdoClient(const Config& c);

  std::uint32_t request_id() const noexcept { return sdo_request_id(c_.server_node); }
  std::uint32_t response_id() const noexcept { return sdo_response_id(c_.server_node); }
  void set_timeout_ns(std::int64_t t) noexcept { c_.timeout_ns = t; }

  // Start a transfer: false (nothing to send, state unchanged) while one is running, or when the
  // data exceed the capacity. Real-time safe.
  bool start_upload(std::uint16_t index, std::uint8_t subindex, std::int64_t now_ns,
                    can::Frame& request) noexcept;
  bool start_download(std::uint16_t index, std::uint8_t subindex,
                      std::span<const std::uint8_t> data, std::int64_t now_ns,
                      can::Frame& request) noexcept;
  template <class T>
  bool start_download_value(std::uint16_t index, std::uint8_t subindex, T v, std::int64_t now_ns,
                            can::Frame& request) noexcept {
    std::uint8_t b[sizeof(T)];
    store_le_value(v, b);
    return start_download(index, subindex, b, now_ns, request);
  }

  // A frame from the bus: true when `next` holds the frame to send (a segment request, or an
  // abort). Frames of another COB-ID, or while no transfer runs, are ignored. Real-time safe.
  bool on_frame(const can::Frame& response, std::int64_t now_ns, can::Frame& next) noexcept;
  // True (and an abort frame 0x05040000 in `abort`, state kTimedOut) when the server has not
  // answered within the timeout. Real-time safe.
  bool poll(std::int64_t now_ns, can::Frame& abort) noexcept;
  // Aborts the running transfer with `code`: true with the abort frame to send. Real-time safe.
  bool abort(std::uint32_t code, can::Frame& out) noexcept;

  State state() const noexcept { return state_; }
  bool busy() const noexcept { return state_ == State::kBusy; }
  // The server's or this client's abort code (0x05040000 after a timeout); 0 otherwise.
  std::uint32_t abort_code() const noexcept { return abort_code_; }
  // The uploaded bytes (after kDone), or the bytes being downloaded.
  std::span<const std::uint8_t> data() const noexcept { return {buffer_.data(), size_}; }
  // The uploaded value when the transfer is done and its length is sizeof(T).
  template <class T>
  bool value(T& out) const noexcept {
    if (state_ != State::kDone || size_ != sizeof(T)) return false;
    out = load_le_value<T>(buffer_.data());
    return true;
  }

 private:
  enum class Phase { kUploadInitiate, kUploadSegment, kDownloadInitiate, kDownloadSegment };
  bool fail(std::uint32_t code, can::Frame& out) noexcept;
  void next_download_segment(can::Frame& out) noexcept;

  Config c_;
  std::vector<std::uint8_t> buffer_;
  State state_ = State::kIdle;
  Phase phase_ = Phase::kUploadInitiate;
  std::uint16_t index_ = 0;
  std::uint8_t sub_ = 0;
  bool toggle_ = false;
  bool expedited_ = false;
  bool size_indicated_ = false;
  std::size_t indicated_ = 0;
  std::size_t size_ = 0;  // bytes in buffer_ (upload: received so far; download: to send)
  std::size_t pos_ = 0;   // download: bytes sent so far
  bool last_sent_ = false;
  std::uint32_t abort_code_ = 0;
  std::int64_t deadline_ns_ = 0;
};

}  // namespace wtsim::canopen
