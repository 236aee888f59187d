// libFuzzer target: arbitrary CAN frames through the codec. Decoding must never crash; a frame
// that decodes must re-encode to a frame that decodes to the same values.
#include <cstdint>
#include <cstring>

#include "wtsim/can/codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace wtsim::can;
  static const Codec codec(CodecConfig{});
  if (size < 3) return 0;
  Frame f;
  f.id = (static_cast<std::uint32_t>(data[0]) << 8 | data[1]) & 0x7FF;
  f.len = data[2];  // may be > 8: must be rejected, not read past
  std::memcpy(f.data, data + 3, std::min<std::size_t>(8, size - 3));
  const Codec::Decoded d = codec.decode(f);
  if (d.error != Codec::DecodeError::kNone) return 0;
  Frame g;
  switch (d.kind) {
    case Codec::Decoded::Kind::kCommand:
      if (codec.encode(d.command, g) != EncodeStatus::kOk) __builtin_trap();
      if (codec.decode(g).command.drive_torque_nm != d.command.drive_torque_nm) __builtin_trap();
      break;
    case Codec::Decoded::Kind::kFeedback:
      if (codec.encode(d.feedback, g) != EncodeStatus::kOk) __builtin_trap();
      if (codec.decode(g).feedback.speed_radps != d.feedback.speed_radps) __builtin_trap();
      break;
    case Codec::Decoded::Kind::kSync:
      if (codec.decode(codec.encode(d.sync)).sync.counter != d.sync.counter) __builtin_trap();
      break;
    case Codec::Decoded::Kind::kHeartbeat:
      break;
  }
  return 0;
}
