#pragma once
// A classical CAN data frame: 11-bit identifier, 0..8 data bytes. What every transport moves and
// every CANopen codec (wtsim/canopen/) reads and writes. Real-time safe.

#include <cstdint>

namespace wtsim::can {

struct Frame {
  std::uint32_t id = 0;  // 11-bit standard identifier
  std::uint8_t len = 0;
  std::uint8_t data[8] = {};
};

}  // namespace wtsim::can
