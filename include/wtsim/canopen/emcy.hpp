#pragma once
// CiA 301 emergency (EMCY) and SYNC objects: codecs, the error codes a drive uses, and the SYNC
// counter.
//
//   EMCY  COB-ID 0x080 + id  len 8  [0..1] error code u16 LE  [2] error register (0x1001)
//                                   [3..7] manufacturer-specific bytes
//   SYNC  COB-ID 0x080       len 0, or len 1 [0] counter 1..overflow (0x1019 = 2..240)
//
// An EMCY with error code 0x0000 ("error reset / no error") says an error has gone; its error
// register then reports what is left. Pure and real-time safe.

#include <array>
#include <cstdint>
#include <optional>

#include "wtsim/can/frame.hpp"
#include "wtsim/canopen/frame_error.hpp"

namespace wtsim::canopen {

inline constexpr std::uint32_t kEmcyCobIdBase = 0x080;
inline constexpr std::uint32_t kSyncCobId = 0x080;

// Emergency error codes. The high byte is the class of CiA 301's table of emergency error codes
// (00xx no error, 10xx generic, 2xxx current, 3xxx voltage, 4xxx temperature, 50xx hardware,
// 6xxx software, 70xx additional modules, 8xxx monitoring, 90xx external, F0xx additional
// functions, FFxx device specific); the full codes of that table are marked [301], those that
// CiA 402 (IEC 61800-7-201, drive error codes) defines within the classes are marked [402].
namespace emcy_code {
inline constexpr std::uint16_t kNoError = 0x0000;                  // [301] error reset / no error
inline constexpr std::uint16_t kGeneric = 0x1000;                  // [301] generic error
inline constexpr std::uint16_t kContinuousOverCurrent = 0x2310;    // [402] current, output side
inline constexpr std::uint16_t kDcLinkOverVoltage = 0x3210;        // [402] voltage inside device
inline constexpr std::uint16_t kExcessTemperatureDrive = 0x4310;   // [402] drive temperature
inline constexpr std::uint16_t kParameterError = 0x6320;           // [402] software: data set
inline constexpr std::uint16_t kSensor = 0x7300;                   // [402] additional modules
inline constexpr std::uint16_t kCommunication = 0x8100;            // [301] communication generic
inline constexpr std::uint16_t kHeartbeatError = 0x8130;           // [301] life guard / heartbeat
inline constexpr std::uint16_t kUnexpectedSyncLength = 0x8240;     // [301] protocol error
inline constexpr std::uint16_t kVelocitySpeedController = 0x8400;  // [402] monitoring: control
inline constexpr std::uint16_t kFollowingError = 0x8611;           // [402] positioning control
}  // namespace emcy_code

// Error register 0x1001 bits (CiA 301). Bit 0 is set whenever any error is present.
namespace error_register {
inline constexpr std::uint8_t kGeneric = 0x01;
inline constexpr std::uint8_t kCurrent = 0x02;
inline constexpr std::uint8_t kVoltage = 0x04;
inline constexpr std::uint8_t kTemperature = 0x08;
inline constexpr std::uint8_t kCommunication = 0x10;  // overrun, error state, heartbeat
inline constexpr std::uint8_t kDeviceProfile = 0x20;
inline constexpr std::uint8_t kManufacturer = 0x80;
}  // namespace error_register

// Real-time safe. The error register bits that an error of `code` sets, from its class: 0 for
// 0x00xx; generic plus current (2xxx), voltage (3xxx), temperature (4xxx) or communication
// (81xx, 82xx); generic only otherwise. The owner ORs the bits of all present errors.
constexpr std::uint8_t error_register_for(std::uint16_t code) noexcept {
  if ((code & 0xFF00u) == 0x0000u) return 0;
  std::uint8_t r = error_register::kGeneric;
  switch (code >> 12) {
    case 0x2:
      r |= error_register::kCurrent;
      break;
    case 0x3:
      r |= error_register::kVoltage;
      break;
    case 0x4:
      r |= error_register::kTemperature;
      break;
    case 0x8:
      if ((code & 0xFF00u) == 0x8100u || (code & 0xFF00u) == 0x8200u) {
        r |= error_register::kCommunication;
      }
      break;
    default:
      break;
  }
  return r;
}

struct Emcy {
  std::uint16_t error_code = 0;
  std::uint8_t error_register = 0;
  std::array<std::uint8_t, 5> manufacturer{};
};

// Real-time safe. The EMCY frame of node; nullopt when the node id is outside 1..127.
std::optional<can::Frame> encode_emcy(std::uint8_t node, const Emcy& e) noexcept;

struct EmcyDecoded {
  FrameError error = FrameError::kNone;
  std::uint8_t node = 0;
  Emcy emcy;
};
// Real-time safe. Checks COB-ID 0x081..0x0FF and length 8.
EmcyDecoded decode_emcy(const can::Frame& f) noexcept;

// Real-time safe. A SYNC without counter (len 0).
can::Frame encode_sync() noexcept;
// Real-time safe. A SYNC with counter (len 1); nullopt unless 1 <= counter <= 240.
std::optional<can::Frame> encode_sync(std::uint8_t counter) noexcept;

struct SyncDecoded {
  FrameError error = FrameError::kNone;
  bool has_counter = false;
  std::uint8_t counter = 0;  // 1..240 when has_counter
};
// Real-time safe. Checks COB-ID 0x080, length 0 or 1, and a counter in 1..240.
SyncDecoded decode_sync(const can::Frame& f) noexcept;

// The SYNC producer's counter, after 0x1019 "synchronous counter overflow value": 0 means SYNC
// without counter; 2..240 means the counter runs 1, 2, ..., overflow, 1, ... (1 and 241..255
// are reserved by CiA 301).
class SyncCounter {
 public:
  // Setup: throws std::invalid_argument when overflow is 1 or above 240.
  explicit SyncCounter(std::uint8_t overflow = 240);
  std::uint8_t overflow() const noexcept { return overflow_; }
  // Real-time safe. The next SYNC to send, and advance the counter.
  can::Frame next_frame() noexcept;
  // Real-time safe. The counter the next SYNC carries (0 when there is no counter).
  std::uint8_t peek() const noexcept { return overflow_ == 0 ? 0 : next_; }
  // Real-time safe. The next SYNC carries 1 again (e.g. when the producer restarts).
  void reset() noexcept { next_ = 1; }

 private:
  std::uint8_t overflow_;
  std::uint8_t next_ = 1;
};

}  // namespace wtsim::canopen
