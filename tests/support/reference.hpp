#pragma once
// Independent constructions used by the tests to check the library: written from the theory
// note's formulas directly, never through the library's own builders.

#include <cstddef>
#include <vector>

namespace wtsim::test {

// P(z) = (1 - l) z^-(k0+1) + l z^-(k0+2), as coefficients in z^-1.
inline std::vector<double> reference_p(int k0, double l) {
  std::vector<double> p(static_cast<std::size_t>(k0) + 3, 0.0);
  p[static_cast<std::size_t>(k0) + 1] = 1.0 - l;
  p[static_cast<std::size_t>(k0) + 2] = l;
  return p;
}

}  // namespace wtsim::test
