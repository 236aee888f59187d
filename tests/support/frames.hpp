#pragma once
// CAN frames written out by hand in tests (the standard's byte sequences), and read back.

#include <cstdint>
#include <vector>

#include "wtsim/can/frame.hpp"

namespace wtsim::test {

using Bytes = std::vector<std::uint8_t>;

inline can::Frame frame(std::uint32_t id, const Bytes& b) {
  can::Frame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(b.size());
  for (std::size_t i = 0; i < b.size() && i < 8; ++i) f.data[i] = b[i];
  return f;
}

inline Bytes bytes(const can::Frame& f) {
  return Bytes(f.data, f.data + f.len);
}

}  // namespace wtsim::test
