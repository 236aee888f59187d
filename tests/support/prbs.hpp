#pragma once
// A PRBS-like test command for the identification tests: mean +- amplitude, switching with
// probability 1/2 each cycle (seeded).

#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

namespace wtsim::test {

inline std::vector<double> prbs(std::size_t n, double mean, double amplitude, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::bernoulli_distribution flip(0.5);
  std::vector<double> u(n);
  double level = 1.0;
  for (double& x : u) {
    if (flip(rng)) level = -level;
    x = mean + amplitude * level;
  }
  return u;
}

}  // namespace wtsim::test
