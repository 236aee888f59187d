// Heartbeat (CiA 301): the frames, the producer's schedule and the consumer's findings, with
// injected time.

#include <gtest/gtest.h>

#include <cstdint>
#include <initializer_list>
#include <stdexcept>
#include <vector>

#include "../support/alloc_counter.hpp"
#include "../support/frames.hpp"
#include "common.hpp"
#include "wtsim/canopen/heartbeat.hpp"

namespace wtsim::canopen {
namespace {

using test::Bytes;
using test::bytes;
using test::frame;

using test::kMs;

TEST(canopen_HeartbeatCodec, FramesByteExact) {
  struct Row {
    std::uint8_t node;
    NmtState state;
    std::uint32_t id;
    std::uint8_t byte;
  };
  // CiA 301: 0x700 + id, one byte: 0x00 boot-up, 0x04 stopped, 0x05 operational, 0x7F pre-op.
  const Row rows[] = {{1, NmtState::kInitialisation, 0x701, 0x00},
                      {1, NmtState::kStopped, 0x701, 0x04},
                      {16, NmtState::kOperational, 0x710, 0x05},
                      {127, NmtState::kPreOperational, 0x77F, 0x7F}};
  for (const Row& r : rows) {
    const auto f = encode_heartbeat(r.node, r.state);
    ASSERT_TRUE(f.has_value());
    EXPECT_EQ(f->id, r.id);
    EXPECT_EQ(f->len, 1);
    EXPECT_EQ(f->data[0], r.byte);
    const HeartbeatDecoded d = decode_heartbeat(frame(r.id, {r.byte}));
    EXPECT_EQ(d.error, FrameError::kNone);
    EXPECT_EQ(d.node, r.node);
    EXPECT_EQ(d.state, r.state);
  }
  EXPECT_FALSE(encode_heartbeat(0, NmtState::kOperational).has_value());
  EXPECT_FALSE(encode_heartbeat(128, NmtState::kOperational).has_value());
}

TEST(canopen_HeartbeatCodec, MalformedFramesAreRejected) {
  EXPECT_EQ(decode_heartbeat(frame(0x701, {})).error, FrameError::kWrongLength);
  EXPECT_EQ(decode_heartbeat(frame(0x701, {0x05, 0x00})).error, FrameError::kWrongLength);
  EXPECT_EQ(decode_heartbeat(frame(0x701, {0x06})).error, FrameError::kBadValue);
  EXPECT_EQ(decode_heartbeat(frame(0x701, {0x85})).error, FrameError::kBadValue);  // no toggle
  EXPECT_EQ(decode_heartbeat(frame(0x700, {0x05})).error, FrameError::kWrongId);
  EXPECT_EQ(decode_heartbeat(frame(0x780, {0x05})).error, FrameError::kWrongId);
}

TEST(canopen_HeartbeatProducer, SendsOnAFixedGridFromTheBootUp) {
  HeartbeatProducer p(1);
  EXPECT_THROW(HeartbeatProducer(0), std::invalid_argument);
  can::Frame f;
  EXPECT_FALSE(p.poll(0, NmtState::kPreOperational, f));  // 0x1017 = 0: off
  p.set_period_ms(100, 0);
  p.on_boot_up_sent(0);  // the boot-up is the first heartbeat
  EXPECT_FALSE(p.poll(99 * kMs, NmtState::kPreOperational, f));
  ASSERT_TRUE(p.poll(100 * kMs, NmtState::kPreOperational, f));
  EXPECT_EQ(f.id, 0x701u);
  EXPECT_EQ(f.len, 1);
  EXPECT_EQ(f.data[0], 0x7F);
  EXPECT_FALSE(p.poll(100 * kMs, NmtState::kPreOperational, f));

  // Polled every 40 ms (the controller's cycle) from 120 ms: sent at 200, 320, 400, 520, 600,
  // ... — the first poll at or after each slot of the 100 ms grid: no drift.
  std::vector<std::int64_t> sent;
  for (std::int64_t t = 120 * kMs; t <= 10'000 * kMs; t += 40 * kMs) {
    if (p.poll(t, NmtState::kOperational, f)) {
      EXPECT_EQ(f.data[0], 0x05);
      sent.push_back(t);
    }
  }
  ASSERT_EQ(sent.size(), 99u);  // 200 .. 10000 ms (the one at 100 ms was sent above)
  EXPECT_EQ(sent[0], 200 * kMs);
  EXPECT_EQ(sent[1], 320 * kMs);
  EXPECT_EQ(sent[2], 400 * kMs);
  EXPECT_EQ(sent[3], 520 * kMs);
  EXPECT_EQ(sent.back(), 10'000 * kMs);

  // A stall of a second: one heartbeat when polled again, no burst, and back on the grid.
  ASSERT_TRUE(p.poll(11'050 * kMs, NmtState::kOperational, f));
  EXPECT_FALSE(p.poll(11'060 * kMs, NmtState::kOperational, f));
  EXPECT_FALSE(p.poll(11'099 * kMs, NmtState::kOperational, f));
  EXPECT_TRUE(p.poll(11'100 * kMs, NmtState::kOperational, f));

  // Stopped still sends (0x04); initialisation does not.
  EXPECT_TRUE(p.poll(11'200 * kMs, NmtState::kStopped, f));
  EXPECT_EQ(f.data[0], 0x04);
  EXPECT_FALSE(p.poll(11'300 * kMs, NmtState::kInitialisation, f));

  // Writing 0x1017 starts it at once; 0 stops it.
  p.set_period_ms(250, 12'000 * kMs);
  EXPECT_EQ(p.period_ms(), 250);
  EXPECT_TRUE(p.poll(12'000 * kMs, NmtState::kOperational, f));
  EXPECT_FALSE(p.poll(12'249 * kMs, NmtState::kOperational, f));
  EXPECT_TRUE(p.poll(12'250 * kMs, NmtState::kOperational, f));
  p.set_period_ms(0, 12'300 * kMs);
  EXPECT_FALSE(p.poll(20'000 * kMs, NmtState::kOperational, f));
}

TEST(canopen_HeartbeatConsumer, EntriesOf0x1016) {
  HeartbeatConsumer c;
  EXPECT_EQ(c.set_entry(1, (1u << 16) | 150), HeartbeatConsumer::EntryStatus::kOk);
  EXPECT_EQ(c.entry(1), 0x00010096u);
  EXPECT_EQ(c.set_entry(2, (1u << 16) | 300), HeartbeatConsumer::EntryStatus::kDuplicateNode);
  EXPECT_EQ(c.entry(2), 0u);
  EXPECT_EQ(c.set_entry(2, (1u << 16) | 0), HeartbeatConsumer::EntryStatus::kOk);  // unused
  EXPECT_EQ(c.set_entry(0, (2u << 16) | 150), HeartbeatConsumer::EntryStatus::kBadSubIndex);
  EXPECT_EQ(c.set_entry(128, (2u << 16) | 150), HeartbeatConsumer::EntryStatus::kBadSubIndex);
  EXPECT_EQ(c.set_entry(3, 0x01020096u), HeartbeatConsumer::EntryStatus::kReservedBitsSet);
  EXPECT_EQ(c.set_entry(1, (1u << 16) | 200), HeartbeatConsumer::EntryStatus::kOk);  // rewrite
  EXPECT_EQ(c.set_entry(127, (127u << 16) | 1000), HeartbeatConsumer::EntryStatus::kOk);
}

TEST(canopen_HeartbeatConsumer, NotMonitoredBeforeTheFirstHeartbeatThenLostOnceAfterItsTime) {
  HeartbeatConsumer c;
  ASSERT_EQ(c.set_entry(1, (5u << 16) | 150), HeartbeatConsumer::EntryStatus::kOk);
  HeartbeatEvent e;
  EXPECT_FALSE(c.poll(10'000 * kMs, e));  // never seen: nothing to lose
  EXPECT_EQ(c.status(5), HeartbeatStatus::kNotSeen);

  e = c.on_frame(frame(0x705, {0x7F}), 10'000 * kMs);
  EXPECT_EQ(e.node, 5);
  EXPECT_EQ(e.flags, HeartbeatEvent::kAlive);
  EXPECT_EQ(c.status(5), HeartbeatStatus::kAlive);
  EXPECT_EQ(c.last_state(5), NmtState::kPreOperational);
  e = c.on_frame(frame(0x705, {0x7F}), 10'100 * kMs);
  EXPECT_EQ(e.flags, 0);

  EXPECT_FALSE(c.poll(10'250 * kMs, e));  // exactly the time: not yet
  ASSERT_TRUE(c.poll(10'250 * kMs + 1, e));
  EXPECT_EQ(e.node, 5);
  EXPECT_EQ(e.flags, HeartbeatEvent::kLost);
  EXPECT_EQ(c.status(5), HeartbeatStatus::kLost);
  EXPECT_FALSE(c.poll(10'300 * kMs, e));  // once
  EXPECT_FALSE(c.poll(60'000 * kMs, e));

  e = c.on_frame(frame(0x705, {0x7F}), 61'000 * kMs);  // back
  EXPECT_EQ(e.flags, HeartbeatEvent::kAlive);
  EXPECT_EQ(c.status(5), HeartbeatStatus::kAlive);

  // Frames of nodes not monitored, and malformed ones of a monitored node, do not count.
  EXPECT_EQ(c.on_frame(frame(0x706, {0x05}), 61'100 * kMs).flags, 0);
  e = c.on_frame(frame(0x705, {0x05, 0x00}), 61'100 * kMs);
  EXPECT_EQ(e.error, FrameError::kWrongLength);
  EXPECT_EQ(e.flags, 0);
  EXPECT_TRUE(c.poll(61'151 * kMs, e));
}

// Every sub-index 1..127 is watched, the last one too; clearing an entry (the highest in use
// included) leaves the others watched, and a duplicate is found wherever it is.
TEST(canopen_HeartbeatConsumer, EveryEntryIsWatchedWhateverItsSubIndex) {
  HeartbeatConsumer c;
  ASSERT_EQ(c.set_entry(3, (5u << 16) | 100), HeartbeatConsumer::EntryStatus::kOk);
  ASSERT_EQ(c.set_entry(127, (9u << 16) | 200), HeartbeatConsumer::EntryStatus::kOk);
  EXPECT_EQ(c.set_entry(1, (9u << 16) | 50), HeartbeatConsumer::EntryStatus::kDuplicateNode);
  EXPECT_EQ(c.on_frame(frame(0x705, {0x05}), 0).flags, HeartbeatEvent::kAlive);
  EXPECT_EQ(c.on_frame(frame(0x709, {0x05}), 0).flags, HeartbeatEvent::kAlive);
  HeartbeatEvent e;
  ASSERT_TRUE(c.poll(150 * kMs, e));
  EXPECT_EQ(e.node, 5);
  EXPECT_FALSE(c.poll(150 * kMs, e));
  ASSERT_TRUE(c.poll(250 * kMs, e));
  EXPECT_EQ(e.node, 9);
  EXPECT_EQ(c.status(9), HeartbeatStatus::kLost);

  // The highest entry cleared: node 9 is no longer watched, node 5 still is.
  ASSERT_EQ(c.set_entry(127, 0), HeartbeatConsumer::EntryStatus::kOk);
  EXPECT_EQ(c.status(9), HeartbeatStatus::kNotSeen);
  EXPECT_EQ(c.on_frame(frame(0x709, {0x05}), 300 * kMs).flags, 0);
  EXPECT_EQ(c.on_frame(frame(0x705, {0x05}), 300 * kMs).flags, HeartbeatEvent::kAlive);
  ASSERT_TRUE(c.poll(401 * kMs, e));
  EXPECT_EQ(e.node, 5);
  EXPECT_FALSE(c.poll(10'000 * kMs, e));
  // Node 9 may be given to another entry now.
  EXPECT_EQ(c.set_entry(1, (9u << 16) | 50), HeartbeatConsumer::EntryStatus::kOk);
}

// The drive (node 1) and the controller (node 16) watch each other: each has a producer (100 ms
// and 40 ms) and a consumer of the other (250 ms and 150 ms). Time is a virtual 10 ms tick.
TEST(canopen_HeartbeatConsumer, LossInBothDirections) {
  HeartbeatProducer drive_p(1), ctrl_p(16);
  HeartbeatConsumer drive_c, ctrl_c;
  ASSERT_EQ(ctrl_c.set_entry(1, (1u << 16) | 250), HeartbeatConsumer::EntryStatus::kOk);
  ASSERT_EQ(drive_c.set_entry(1, (16u << 16) | 150), HeartbeatConsumer::EntryStatus::kOk);
  drive_p.set_period_ms(100, 0);
  ctrl_p.set_period_ms(40, 0);

  struct Seen {
    int alive = 0, lost = 0;
    std::int64_t lost_at = -1;
  } at_ctrl, at_drive;
  auto run = [&](std::int64_t from, std::int64_t to, bool drive_sends, bool ctrl_sends) {
    for (std::int64_t t = from; t < to; t += 10 * kMs) {
      can::Frame f;
      if (drive_p.poll(t, NmtState::kOperational, f) && drive_sends) {
        at_ctrl.alive += ctrl_c.on_frame(f, t).has(HeartbeatEvent::kAlive) ? 1 : 0;
      }
      if (ctrl_p.poll(t, NmtState::kOperational, f) && ctrl_sends) {
        at_drive.alive += drive_c.on_frame(f, t).has(HeartbeatEvent::kAlive) ? 1 : 0;
      }
      HeartbeatEvent e;
      while (ctrl_c.poll(t, e)) {
        EXPECT_EQ(e.node, 1);
        ++at_ctrl.lost;
        at_ctrl.lost_at = t;
      }
      while (drive_c.poll(t, e)) {
        EXPECT_EQ(e.node, 16);
        ++at_drive.lost;
        at_drive.lost_at = t;
      }
    }
  };
  run(0, 5'000 * kMs, true, true);
  EXPECT_EQ(at_ctrl.alive, 1);
  EXPECT_EQ(at_drive.alive, 1);
  EXPECT_EQ(at_ctrl.lost + at_drive.lost, 0);

  // The drive's heartbeat stops (its last one went out at 4900 ms): the controller reports it
  // lost once, at the first tick more than 250 ms after it.
  run(5'000 * kMs, 8'000 * kMs, false, true);
  EXPECT_EQ(at_ctrl.lost, 1);
  EXPECT_EQ(at_ctrl.lost_at, 5'160 * kMs);
  EXPECT_EQ(at_drive.lost, 0);
  EXPECT_EQ(ctrl_c.status(1), HeartbeatStatus::kLost);

  // Both run again, then the controller's stops (last at 9960 ms): the drive reports it.
  run(8'000 * kMs, 10'000 * kMs, true, true);
  EXPECT_EQ(at_ctrl.alive, 2);
  run(10'000 * kMs, 12'000 * kMs, true, false);
  EXPECT_EQ(at_drive.lost, 1);
  EXPECT_EQ(at_drive.lost_at, 10'120 * kMs);
  EXPECT_EQ(at_ctrl.lost, 1);  // the drive's side is fine
}

TEST(canopen_HeartbeatConsumer, ReportsANodeNotInTheExpectedStateOnceAndOneThatLeavesOperational) {
  HeartbeatConsumer c;
  ASSERT_EQ(c.set_entry(1, (1u << 16) | 250), HeartbeatConsumer::EntryStatus::kOk);
  std::int64_t t = 0;
  auto hb = [&](std::uint8_t state) {
    t += 100 * kMs;
    return c.on_frame(frame(0x701, {state}), t);
  };
  EXPECT_EQ(hb(0x7F).flags, HeartbeatEvent::kAlive);
  c.expect(1, NmtState::kOperational);  // the master has sent "start"
  HeartbeatEvent e = hb(0x7F);          // ... but the node still says pre-operational
  EXPECT_EQ(e.flags, HeartbeatEvent::kUnexpectedState);
  EXPECT_EQ(e.state, NmtState::kPreOperational);
  EXPECT_EQ(hb(0x7F).flags, 0);  // once
  e = hb(0x05);
  EXPECT_EQ(e.flags, HeartbeatEvent::kStateChanged);
  EXPECT_EQ(e.previous, NmtState::kPreOperational);
  EXPECT_EQ(hb(0x05).flags, 0);
  e = hb(0x7F);  // it falls back to pre-operational
  EXPECT_TRUE(e.has(HeartbeatEvent::kLeftOperational));
  EXPECT_TRUE(e.has(HeartbeatEvent::kStateChanged));
  EXPECT_TRUE(e.has(HeartbeatEvent::kUnexpectedState));
  EXPECT_EQ(e.previous, NmtState::kOperational);
  EXPECT_EQ(e.state, NmtState::kPreOperational);
  e = hb(0x05);
  EXPECT_EQ(e.flags, HeartbeatEvent::kStateChanged);
  e = hb(0x04);  // stopped
  EXPECT_EQ(e.flags, HeartbeatEvent::kStateChanged | HeartbeatEvent::kLeftOperational |
                         HeartbeatEvent::kUnexpectedState);
  c.expect_any(1);
  e = hb(0x7F);
  EXPECT_EQ(e.flags, HeartbeatEvent::kStateChanged);
}

TEST(canopen_HeartbeatConsumer, ABootUpMeansTheNodeResetAndSuspendsMonitoring) {
  HeartbeatConsumer c;
  ASSERT_EQ(c.set_entry(4, (3u << 16) | 150), HeartbeatConsumer::EntryStatus::kOk);
  EXPECT_EQ(c.on_frame(frame(0x703, {0x05}), 0).flags, HeartbeatEvent::kAlive);
  const HeartbeatEvent e = c.on_frame(frame(0x703, {0x00}), 100 * kMs);
  EXPECT_EQ(e.node, 3);
  EXPECT_TRUE(e.has(HeartbeatEvent::kBootUp));
  EXPECT_TRUE(e.has(HeartbeatEvent::kLeftOperational));
  EXPECT_EQ(e.state, NmtState::kInitialisation);
  EXPECT_EQ(e.previous, NmtState::kOperational);
  EXPECT_EQ(c.status(3), HeartbeatStatus::kNotSeen);
  HeartbeatEvent lost;
  EXPECT_FALSE(c.poll(10'000 * kMs, lost));  // its 0x1017 may be 0 until reconfigured
  EXPECT_EQ(c.on_frame(frame(0x703, {0x7F}), 10'000 * kMs).flags,
            HeartbeatEvent::kAlive | HeartbeatEvent::kStateChanged);
  EXPECT_TRUE(c.poll(10'151 * kMs, lost));
}

TEST(canopen_Heartbeat, CyclicCallsDoNotAllocate) {
  HeartbeatProducer p(1);
  HeartbeatConsumer c;
  ASSERT_EQ(c.set_entry(1, (1u << 16) | 150), HeartbeatConsumer::EntryStatus::kOk);
  c.expect(1, NmtState::kOperational);
  p.set_period_ms(100, 0);
  test::AllocationGuard guard;
  int lost = 0;
  for (std::int64_t t = 0; t < 20'000 * kMs; t += 10 * kMs) {
    can::Frame f;
    const bool silent = (t / (1'000 * kMs)) % 2 == 1;
    if (p.poll(t, (t / (3'000 * kMs)) % 2 ? NmtState::kOperational : NmtState::kPreOperational,
               f) &&
        !silent) {
      (void)c.on_frame(f, t);
    }
    HeartbeatEvent e;
    while (c.poll(t, e)) ++lost;
    (void)decode_heartbeat(f);
  }
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(lost, 10);
}

}  // namespace
}  // namespace wtsim::canopen
