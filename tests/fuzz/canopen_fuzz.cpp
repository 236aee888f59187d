// libFuzzer target: arbitrary CAN frames into a CANopen drive (canopen::DriveDevice, powered on
// and NMT-started by a frame) and the controller's master (canopen::Master, started, its one
// node that drive), while the two also talk to each other and the master cycles every 40 ms.
//
// Input: records of 2 identifier bytes, 1 length byte and min(length, 8) data bytes. The
// identifier is the low 11 bits; the top 5 bits of the first byte steer the run: bit 7 set
// leaves the two sides' queues alone for this record, bits 3..6 (s) advance time by
// 1 + 2 s^2 ms before the frame. A length above 8 is kept as it is: no such frame exists on a
// classical CAN bus, and each side must refuse it (no answer, no change of state; a drive may
// report it with an EMCY).
//
// Checked (a failure traps): no crash or sanitizer report; the device's output queue never
// holds more than its capacity, nor the master's; frames longer than 8 bytes are refused.

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

#include "wtsim/can/frame.hpp"
#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/master.hpp"

namespace {

using wtsim::can::Frame;
using wtsim::canopen::DriveDevice;
using wtsim::canopen::Master;

constexpr std::uint8_t kDriveId = 1;
constexpr std::uint8_t kMasterId = 16;
constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kPeriodNs = 40 * kMs;

wtsim::canopen::DriveDeviceConfig device_config() {
  wtsim::canopen::DriveDeviceConfig c;
  c.node_id = kDriveId;
  c.rated_torque_mnm = 20'000;
  c.heartbeat_consumer = (std::uint32_t{kMasterId} << 16) | 300u;
  return c;
}

wtsim::canopen::MasterConfig master_config() {
  wtsim::canopen::MasterConfig m;
  m.node_id = kMasterId;
  wtsim::canopen::NodePlan p;
  p.node_id = kDriveId;
  p.units.rated_torque_nm = 20.0;
  p.units.max_torque_permille = 3000;
  p.verify_rated_torque = true;
  m.nodes.push_back(p);
  return m;
}

void check(bool ok) {
  if (!ok) __builtin_trap();
}

struct Pair {
  DriveDevice device{device_config()};
  Master master{master_config()};

  void check_queues() const {
    check(device.pending() <= DriveDevice::kQueueCapacity);
    check(master.frames_pending() <= Master::kFrameQueueCapacity);
  }
  // What each side queued reaches the other, until quiet (bounded).
  void exchange(std::int64_t now) {
    for (int round = 0; round < 16; ++round) {
      bool moved = false;
      Frame f;
      check_queues();
      while (master.pop_frame(f)) {
        moved = true;
        check(f.len <= 8);
        device.on_frame(f, now);
        check_queues();
      }
      while (device.pop(f)) {
        moved = true;
        check(f.len <= 8);
        (void)master.on_frame(f, now);
        check_queues();
      }
      if (!moved) return;
    }
  }
};

std::int32_t le32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  std::memcpy(&v, p, 4);
  return static_cast<std::int32_t>(v);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Pair p;
  std::int64_t now = 0;
  check(p.device.power_on(now));
  Frame start;  // NMT start remote node 1: 000 [01 01]
  start.id = 0x000;
  start.len = 2;
  start.data[0] = 0x01;
  start.data[1] = kDriveId;
  p.device.on_frame(start, now);
  Frame boot;  // its boot-up came before the master listened (the master's NMT reset asks again)
  while (p.device.pop(boot)) {
  }
  p.master.start(now);
  p.exchange(now);

  std::int64_t next_cycle = kPeriodNs;
  std::array<std::int16_t, 1> targets{};
  std::size_t i = 0;
  while (i + 3 <= size) {
    const std::uint8_t steer = data[i] >> 3;
    Frame f;
    f.id = (static_cast<std::uint32_t>(data[i]) << 8 | data[i + 1]) & 0x7FFu;
    f.len = data[i + 2];
    const std::size_t n = std::min<std::size_t>({f.len, 8, size - i - 3});
    std::memcpy(f.data, data + i + 3, n);
    i += 3 + n;
    const bool hold = (steer & 0x10) != 0;
    const std::int64_t s = steer & 0x0F;
    now += (1 + 2 * s * s) * kMs;

    // The master's cycles that fall due, with a shaft state and targets from the frame's bytes.
    while (next_cycle <= now) {
      p.device.set_actual(le32(f.data) * 1e-3, static_cast<std::int16_t>(le32(f.data + 4)) * 0.1);
      p.master.begin_cycle(next_cycle);
      p.exchange(next_cycle);
      targets[0] = static_cast<std::int16_t>(le32(f.data + 2));
      p.master.finish_cycle(std::span<const std::int16_t>(targets), next_cycle);
      p.exchange(next_cycle);
      next_cycle += kPeriodNs;
    }
    p.device.poll(now);
    p.master.poll(now);
    p.check_queues();

    if (f.len > 8) {
      // Refused by both: nothing answers it, nothing changes (the drive may send an EMCY).
      p.exchange(now);
      Frame out;
      while (p.device.pop(out)) (void)p.master.on_frame(out, now);
      while (p.master.pop_frame(out)) p.device.on_frame(out, now);
      p.device.poll(now);
      p.master.poll(now);
      while (p.device.pop(out)) (void)p.master.on_frame(out, now);
      while (p.master.pop_frame(out)) p.device.on_frame(out, now);
      const auto nmt = p.device.nmt_state();
      const auto state = p.device.drive_state();
      const std::uint16_t sw = p.device.statusword();
      const std::uint16_t error = p.device.error_code();
      p.device.on_frame(f, now);
      p.check_queues();
      check(p.device.nmt_state() == nmt && p.device.drive_state() == state &&
            p.device.statusword() == sw && p.device.error_code() == error);
      while (p.device.pop(out)) check(out.id == 0x080u + kDriveId);  // an EMCY at most

      const auto phase = p.master.phase();
      const std::size_t queued = p.master.frames_pending();
      const wtsim::canopen::NodeStatus before = p.master.status(0);
      const bool fresh = p.master.feedback(0).fresh;
      (void)p.master.on_frame(f, now);
      p.check_queues();
      const wtsim::canopen::NodeStatus& after = p.master.status(0);
      check(p.master.phase() == phase && p.master.frames_pending() == queued);
      check(after.tpdo_count == before.tpdo_count && after.emcy_count == before.emcy_count &&
            after.nmt_seen == before.nmt_seen && after.nmt == before.nmt);
      check(p.master.feedback(0).fresh == fresh);
      continue;
    }

    p.device.on_frame(f, now);
    p.check_queues();
    (void)p.master.on_frame(f, now);
    p.check_queues();
    if (!hold) p.exchange(now);
  }
  return 0;
}
