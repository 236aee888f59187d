#include "wtsim/rt/watchdog_gate.hpp"
#include "common.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace wtsim::rt {
namespace {

using test::kMs;

WatchdogGate::Config config(std::int64_t interval_ms, std::int64_t stall_ms = 0) {
  WatchdogGate::Config c;
  c.ready_after_cycles = 3;
  c.ping_interval_ns = interval_ms * kMs;
  c.stall_after_ns = stall_ms * kMs;
  return c;
}

// Drives the gate the way the writer thread does: every tick_ms of injected time, with the
// loop's counter given for that time. Returns the times (ms) of the pings.
struct Trace {
  std::vector<std::int64_t> ready, pings, stalled, resumed;
};
template <class Counter>
Trace run(WatchdogGate& g, std::int64_t from_ms, std::int64_t to_ms, std::int64_t tick_ms,
          Counter counter) {
  Trace t;
  for (std::int64_t ms = from_ms; ms < to_ms; ms += tick_ms) {
    const WatchdogGate::Decision d = g.update(counter(ms), ms * kMs);
    if (d.ready) t.ready.push_back(ms);
    if (d.ping) t.pings.push_back(ms);
    if (d.stalled) t.stalled.push_back(ms);
    if (d.resumed) t.resumed.push_back(ms);
  }
  return t;
}

// A 40 ms loop that starts at t = 0: cycles completed by time ms.
std::uint64_t loop40(std::int64_t ms) {
  return static_cast<std::uint64_t>(ms / 40);
}

TEST(WatchdogGate, ReadyOnlyAfterTheLoopHasRun) {
  WatchdogGate g(config(1000));
  // The loop has not started: no READY, no ping, however long.
  Trace t = run(g, 0, 10000, 50, [](std::int64_t) { return std::uint64_t{0}; });
  EXPECT_TRUE(t.ready.empty());
  EXPECT_TRUE(t.pings.empty());
  EXPECT_TRUE(t.stalled.empty());
  EXPECT_FALSE(g.ready());
  // Two cycles: still not.
  t = run(g, 10000, 12000, 50, [](std::int64_t) { return std::uint64_t{2}; });
  EXPECT_TRUE(t.ready.empty());
  EXPECT_TRUE(t.pings.empty());
  // The third cycle completes at 12 000 ms: READY once, at the first tick that sees it.
  t = run(g, 12000, 20000, 50, [](std::int64_t ms) {
    return std::uint64_t{3} + static_cast<std::uint64_t>((ms - 12000) / 40);
  });
  ASSERT_EQ(t.ready.size(), 1u);
  EXPECT_EQ(t.ready[0], 12000);
  EXPECT_TRUE(g.ready());
  ASSERT_FALSE(t.pings.empty());
  EXPECT_GT(t.pings[0], t.ready[0]);  // no ping before READY, none with it
}

TEST(WatchdogGate, AdvancingCounterPingsAtTheInterval) {
  WatchdogGate g(config(1000));
  const Trace t = run(g, 0, 20000, 50, loop40);
  ASSERT_EQ(t.ready.size(), 1u);
  EXPECT_EQ(t.ready[0], 150);  // 3 cycles at 120 ms, seen by the 150 ms tick
  // Every 1000 ms after READY, to the tick.
  ASSERT_EQ(t.pings.size(), 19u);
  for (std::size_t i = 0; i < t.pings.size(); ++i) {
    EXPECT_EQ(t.pings[i], 150 + 1000 * static_cast<std::int64_t>(i + 1));
  }
  EXPECT_TRUE(t.stalled.empty());
  EXPECT_TRUE(t.resumed.empty());
}

TEST(WatchdogGate, CoarseTicksStillPingOncePerTick) {
  // A writer thread that is late (ticks every 1700 ms against a 1000 ms interval): one ping per
  // tick, never a burst to catch up.
  WatchdogGate g(config(1000));
  const Trace t = run(g, 0, 17000, 1700, [](std::int64_t ms) { return loop40(ms + 200); });
  ASSERT_EQ(t.ready.size(), 1u);
  EXPECT_EQ(t.ready[0], 0);
  EXPECT_EQ(t.pings.size(), 9u);  // every tick after the READY one
}

TEST(WatchdogGate, StalledCounterStopsThePings) {
  WatchdogGate g(config(1000));
  // Runs for 5 s, then the loop hangs at cycle 125 for 60 s.
  const auto counter = [](std::int64_t ms) { return loop40(ms < 5000 ? ms : 5000); };
  const Trace running = run(g, 0, 5000, 50, counter);
  EXPECT_EQ(running.pings.size(), 4u);
  const Trace hung = run(g, 5000, 65000, 50, counter);
  // At most the one ping for cycles completed since the last ping, and only before the stall is
  // declared; then none, however long.
  EXPECT_LE(hung.pings.size(), 1u);
  ASSERT_EQ(hung.stalled.size(), 1u);
  for (const std::int64_t p : hung.pings) EXPECT_LE(p, hung.stalled[0]);
  EXPECT_LE(hung.stalled[0], 5000 + 1000 + 50);  // stall_after defaults to the ping interval
  EXPECT_TRUE(g.stalled());
  EXPECT_TRUE(hung.resumed.empty());
}

TEST(WatchdogGate, NoPingEverFollowsStalledUntilTheCounterMoves) {
  // Whatever the phase of the last cycle against the ticks: the gate never pings after it has
  // declared a stall, until the counter moves.
  for (std::int64_t hang_ms = 3000; hang_ms < 4000; hang_ms += 7) {
    for (const std::int64_t stall_ms : {0, 1000, 1500, 3000}) {
      WatchdogGate g(config(1000, stall_ms));
      bool stalled = false;
      for (std::int64_t ms = 0; ms < 20000; ms += 50) {
        const WatchdogGate::Decision d = g.update(loop40(ms < hang_ms ? ms : hang_ms), ms * kMs);
        if (stalled) {
          ASSERT_FALSE(d.ping) << "hang " << hang_ms << " ms, ping at " << ms << " ms";
        }
        stalled = stalled || d.stalled;
      }
      EXPECT_TRUE(stalled);
    }
  }
}

TEST(WatchdogGate, PingsComeBackWhenTheLoopResumes) {
  WatchdogGate g(config(500));
  // Hangs from 2 s to 6 s.
  const auto counter = [](std::int64_t ms) {
    if (ms < 2000) return loop40(ms);
    if (ms < 6000) return loop40(2000);
    return loop40(2000) + loop40(ms - 6000);
  };
  const Trace t = run(g, 0, 10000, 50, counter);
  ASSERT_EQ(t.stalled.size(), 1u);
  ASSERT_EQ(t.resumed.size(), 1u);
  EXPECT_GT(t.resumed[0], t.stalled[0]);
  EXPECT_GE(t.resumed[0], 6000);
  std::size_t after = 0;
  for (const std::int64_t p : t.pings) {
    EXPECT_TRUE(p <= t.stalled[0] || p >= t.resumed[0]) << "ping at " << p << " ms";
    if (p > t.resumed[0]) ++after;
  }
  EXPECT_GE(after, 6u);
}

TEST(WatchdogGate, WatchdogOffMeansReadyButNoPings) {
  WatchdogGate g(config(0));
  const Trace t = run(g, 0, 20000, 50, loop40);
  EXPECT_EQ(t.ready.size(), 1u);
  EXPECT_TRUE(t.pings.empty());
  EXPECT_TRUE(t.stalled.empty());  // no interval, no stall_after: never
}

TEST(WatchdogGate, NothingAfterStop) {
  WatchdogGate g(config(1000));
  Trace t = run(g, 0, 3000, 50, loop40);
  EXPECT_FALSE(t.pings.empty());
  g.stop();
  EXPECT_TRUE(g.stopped());
  t = run(g, 3000, 20000, 50, loop40);
  EXPECT_TRUE(t.ready.empty());
  EXPECT_TRUE(t.pings.empty());
  EXPECT_TRUE(t.stalled.empty());
}

}  // namespace
}  // namespace wtsim::rt
