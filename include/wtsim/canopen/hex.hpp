#pragma once
// Hexadecimal text of the dictionary's numbers (indices, sub-indices, COB-IDs, values), as the
// EDS files, the error messages and the drive files write them: upper case, zero-padded to at
// least min_digits. Not real-time code: it allocates.

#include <cstdint>
#include <string>

namespace wtsim::canopen {

// "1A00" (hex_digits(0x1A00, 4)), "5" (hex_digits(5, 1)).
inline std::string hex_digits(std::uint64_t v, int min_digits = 1) {
  std::string s;
  do {
    s.insert(s.begin(), "0123456789ABCDEF"[v & 0xF]);
    v >>= 4;
  } while (v != 0);
  if (static_cast<int>(s.size()) < min_digits) {
    s.insert(0, static_cast<std::size_t>(min_digits) - s.size(), '0');
  }
  return s;
}

// "0x1A00" (hex(0x1A00, 4)).
inline std::string hex(std::uint64_t v, int min_digits = 1) {
  return "0x" + hex_digits(v, min_digits);
}

}  // namespace wtsim::canopen
