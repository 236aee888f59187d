#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <thread>
#include <vector>

#include "../support/alloc_counter.hpp"
#include "wtsim/rt/histogram.hpp"
#include "wtsim/rt/realtime.hpp"
#include "wtsim/rt/spsc_ring.hpp"

namespace wtsim::rt {
namespace {

TEST(SpscRing, OrderAcrossThreadsAndNoLoss) {
  SpscRing<std::uint64_t> ring(1024);
  constexpr std::uint64_t kItems = 200000;
  std::vector<std::uint64_t> got;
  got.reserve(kItems);
  std::thread consumer([&] {
    std::uint64_t v;
    while (got.size() < kItems) {
      if (ring.try_pop(v)) got.push_back(v);
    }
  });
  for (std::uint64_t i = 0; i < kItems;) {
    if (ring.try_push(i)) ++i;  // full: retry (the RT thread would count and drop instead)
  }
  consumer.join();
  ASSERT_EQ(got.size(), kItems);
  for (std::uint64_t i = 0; i < kItems; ++i) ASSERT_EQ(got[i], i);
}

TEST(SpscRing, FullRingDropsAndCountsWithoutAllocating) {
  SpscRing<int> ring(8);
  EXPECT_EQ(ring.capacity(), 8u);
  test::AllocationGuard guard;
  int pushed = 0;
  for (int i = 0; i < 20; ++i) pushed += ring.try_push(i) ? 1 : 0;
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(pushed, 8);
  EXPECT_EQ(ring.dropped(), 12u);
  int v = -1;
  ASSERT_TRUE(ring.try_pop(v));
  EXPECT_EQ(v, 0);
}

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
  // Values beyond the last bin still count, and the max is exact.
  h.record(5.0);
  EXPECT_EQ(h.max(), 5.0);
  EXPECT_EQ(h.percentile(1.0), 5.0);
}

TEST(PeriodicTimer, SkipsMissedSlotsAndCountsThem) {
  const std::int64_t period = 2000000;  // 2 ms
  PeriodicTimer t(period);
  const std::int64_t start = monotonic_ns() - 5 * period - 1000;  // 5 slots in the past
  t.start(start);
  EXPECT_EQ(t.finish_cycle(), 5);  // the next deadline is the first one still ahead
  EXPECT_GT(t.deadline(), monotonic_ns());
  EXPECT_LE(t.deadline(), monotonic_ns() + period);
  EXPECT_EQ(t.overruns(), 5);
  EXPECT_EQ(t.consecutive_overruns(), 1);
  t.wait();
  EXPECT_EQ(t.finish_cycle(), 0);  // on time: the streak ends
  EXPECT_EQ(t.consecutive_overruns(), 0);
}

}  // namespace
}  // namespace wtsim::rt
