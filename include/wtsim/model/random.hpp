#pragma once
// Seeded randomness that is the same on every platform: values are taken from mt19937_64's raw
// output (its sequence is fixed by the standard), never from a std distribution (whose output
// is not). Real-time safe.

#include <random>

namespace wtsim::model {

// Uniform in [0, 1): the top 53 bits of one draw.
inline double uniform01(std::mt19937_64& rng) noexcept {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

}  // namespace wtsim::model
