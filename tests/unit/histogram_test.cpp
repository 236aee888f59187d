#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "wtsim/dsp/histogram.hpp"

namespace wtsim::dsp {
namespace {

TEST(Histogram, PercentilesAgainstSortedSamples) {
  Histogram h(1e-6, 100000);  // 1 us bins up to 100 ms
  std::mt19937 rng(5);
  std::lognormal_distribution<double> d(std::log(300e-6), 1.0);
  std::vector<double> x(20000);
  for (double& v : x) {
    v = d(rng);
    h.record(v);
  }
  std::sort(x.begin(), x.end());
  for (double p : {0.5, 0.9, 0.99}) {
    const double exact = x[static_cast<std::size_t>(std::ceil(p * x.size())) - 1];
    // The upper edge of the bin holding that rank: within one bin width above.
    EXPECT_GE(h.percentile(p), exact - 1e-12) << p;
    EXPECT_LE(h.percentile(p), exact + 1e-6 + 1e-12) << p;
  }
  EXPECT_EQ(h.max(), x.back());
  EXPECT_EQ(h.min(), x.front());
  EXPECT_EQ(h.count(), x.size());
  EXPECT_DOUBLE_EQ(h.range(), 0.1);  // the bins' top
  // Values beyond the last bin still count, and the max is exact.
  h.record(5.0);
  EXPECT_EQ(h.max(), 5.0);
  EXPECT_EQ(h.percentile(1.0), 5.0);
}

}  // namespace
}  // namespace wtsim::dsp
