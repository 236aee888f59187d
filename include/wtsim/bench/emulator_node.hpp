#pragma once
// The emulator's side of the bus: the bench's drives as CiA 402 devices (canopen::DriveDevice)
// on one shaft (emulator::EmulatorCore), the same offline and in real time.
//
//   SYNC        the shaft advanced and sampled: each device's velocity and torque actual set
//               (set_actual) before it sees the SYNC, so its TPDO1 carries omega(t_k); the SYNC
//               actuates the RPDOs of the cycle before (CiA 301: a synchronous RPDO acts at the
//               next SYNC), and the torque of each drive in Operation enabled goes on the delay
//               line (EmulatorCore::on_actuated: in effect (k0 + lambda0) T after the SYNC of the
//               cycle that computed it). A cycle whose feedback the injected faults drop has its
//               TPDOs withheld.
//   otherwise   frames go to every device (each takes what is its own); each call ends with the
//               devices' timers (poll) and their torque when they act on their own: a stop ramp
//               or a fault reaction (CiA 402 quick stop / fault reaction, at 0x6087), the
//               drive's own speed loop in CSV or PV (DriveDevice::speed_mode_torque, at the
//               shaft's speed) and a power stage off act at once (EmulatorCore::set_now).
//
// A measured generator (GeneratorMode::kMeasured) has its own controller here, the equipment
// under test: the device runs under local control (its controlword and target set here, not by
// RPDO), enabled at power on, and at each SYNC its target is the generator law's torque at the
// sampled speed (law(speed, t)), in effect at once.
//
// Watchdog: a commanded drive in Operation enabled that gets no RPDO for watchdog_cycles periods
// faults (CiA 402 fault, EMCY 0x8250 "RPDO timeout", 0x603F set): its fault reaction ramps its
// torque to zero. The devices' heartbeat consumers (0x1016) fault them too (0x8130) when the
// master's heartbeat stops.
//
// Real-time safe after construction.

#include <array>
#include <cstdint>

#include "wtsim/can/transport.hpp"
#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/emulator/emulator_core.hpp"

namespace wtsim::bench {

struct EmulatorNodeStats {
  std::uint64_t syncs = 0;
  std::uint64_t rpdos = 0;           // RPDO1 frames received, all nodes
  std::uint64_t tpdos_withheld = 0;  // dropped by the injected faults
  std::uint64_t watchdog_trips = 0;  // drives faulted by the RPDO watchdog
  std::uint64_t send_failures = 0;
  std::uint64_t bus_down = 0;
  std::uint64_t output_overflows = 0;  // frames the devices could not queue
};

// The measured generator's own law: its torque (N·m, a load) at shaft speed w and time t.
struct GeneratorLaw {
  double (*torque_nm)(const void* context, double speed_radps, double t) = nullptr;
  const void* context = nullptr;
};

class EmulatorNode {
 public:
  // generator: null when the emulator does not host it. epoch_ns: the device time (ns) of the
  // core's t = 0. law: the measured generator's (required then; its device under local control).
  EmulatorNode(emulator::EmulatorCore& core, canopen::DriveDevice& drive,
               canopen::DriveDevice* generator, can::Transport& bus, std::int64_t epoch_ns,
               GeneratorLaw law = {});

  // Initialisation done: boot-ups on the bus.
  void power_on(std::int64_t now_ns) noexcept;
  // Every frame until the deadline (a past deadline: those queued), each at clock() (ns), then
  // poll(). Returns how many.
  template <typename Clock>
  int pump(std::int64_t deadline_ns, Clock&& clock) noexcept {
    int n = 0;
    can::Frame f;
    std::int64_t rx = 0;
    while (true) {
      const can::RecvStatus st = bus_.receive(f, deadline_ns, rx);
      if (st == can::RecvStatus::kDown) ++stats_.bus_down;
      if (st != can::RecvStatus::kMessage) break;
      handle(f, clock());
      ++n;
    }
    // handle() has just polled: at the same time (virtual time) and settled, a poll again would
    // leave everything as it is.
    const std::int64_t now_ns = clock();
    if (n == 0 || settled_ns_ != now_ns) poll(now_ns);
    return n;
  }
  void handle(const can::Frame& f, std::int64_t now_ns) noexcept;
  // The devices' timers, the watchdog, their own torque; frames out. Found the shaft at now_ns
  // already (the frame before it advanced it there), a poll is settled: one more at the same
  // time, with nothing in between, changes nothing (each device's timers fired, its state
  // published; its own torque set from the same speed; the shaft at that time already), and
  // pump() leaves it out.
  void poll(std::int64_t now_ns) noexcept;

  // The device time of the core's t = 0: SYNCs before it leave the shaft alone (it is sampled,
  // not advanced, and nothing is actuated on it).
  void set_epoch(std::int64_t epoch_ns) noexcept {
    epoch_ns_ = epoch_ns;
    if (runs_) core_.set_schedule_epoch(static_cast<double>(epoch_ns - origin_ns_) * 1e-9);
  }
  // For a master elsewhere (wtsim-emulator): t = 0 is its first cyclic SYNC, as the offline
  // bench's, found on the bus: the first SYNC that finds every commanded drive in Operation
  // enabled, looked at before the SYNC is handled. (The enabling controlword of the RPDO after
  // SYNC n is applied at SYNC n + 1, whose TPDO reports it; that makes the master ready, and its
  // first cycle is SYNC n + 2, the first to find the drives enabled already.) Until then the
  // shaft waits.
  void epoch_at_first_cycle() noexcept {
    auto_epoch_ = true;
    epoch_ns_ = kNoEpoch;
  }
  // A shaft that never waits, as a real one: its physics runs from power_on() (the core's t = 0
  // there), with whatever torque the drives make (none while they are not enabled). The scenario's
  // times (faults, delay change) still run from the epoch (set_epoch(), or found on the bus:
  // EmulatorCore::set_schedule_epoch); nothing is scheduled before it is known. Found on the bus,
  // the epoch of a run whose master spins the shaft up is the first SYNC that finds every
  // commanded drive in Operation enabled in CST after the drive motor's velocity mode: the rule
  // above gives a provisional epoch, and a velocity mode within kEpochConfirmNs of it (the
  // master's spin-up, which begins within a cycle or two of Operation enabled) makes the search
  // start again. The drive is in CST a SYNC or more before its master knows it: a master that
  // confirms the switch on 0x6061 by SDO (canopen::Master, whose first cycle is the SYNC after the
  // cycle in which it has the answer) moves the epoch, once, to the second SYNC after the drive
  // motor answered 10. Call before power_on().
  void run_from_power_on() noexcept {
    runs_ = true;
    core_.set_schedule_epoch(kNothingScheduled);
  }
  bool runs_from_power_on() const noexcept { return runs_; }
  bool epoch_found() const noexcept { return epoch_ns_ != kNoEpoch; }
  std::int64_t epoch_ns() const noexcept { return epoch_ns_; }
  double time_s(std::int64_t now_ns) const noexcept {
    return static_cast<double>(now_ns - epoch_ns_) * 1e-9;
  }
  const EmulatorNodeStats& stats() const noexcept { return stats_; }
  bool any_fault() const noexcept;

 private:
  struct Machine {
    canopen::DriveDevice* device = nullptr;
    unsigned channel = 0;  // emulator::kDrive / kGenerator
    bool local = false;    // under local control (a measured generator)
    std::int64_t last_rpdo_ns = 0;
    bool armed = false;  // in Operation enabled with an RPDO seen since
  };
  void on_sync(const can::Frame& f, std::int64_t now_ns) noexcept;
  void own_torques(std::int64_t now_ns) noexcept;
  void flush(bool withhold_tpdos) noexcept;

  // The core's time of now: from power-up when the shaft runs from it, else the scenario's.
  double core_time_s(std::int64_t now_ns) const noexcept {
    return runs_ ? static_cast<double>(now_ns - origin_ns_) * 1e-9 : time_s(now_ns);
  }
  void find_epoch(std::int64_t now_ns) noexcept;

  static constexpr std::int64_t kNoEpoch = INT64_MAX;
  static constexpr std::int64_t kNotSettled = INT64_MIN;
  static constexpr double kNothingScheduled = 1e12;  // s: the schedule's epoch while unknown
  static constexpr std::int64_t kEpochConfirmNs = 1'000'000'000;
  bool runs_ = false;
  std::int64_t origin_ns_ = 0;  // power-up
  emulator::EmulatorCore& core_;
  can::Transport& bus_;
  std::int64_t epoch_ns_;
  bool auto_epoch_ = false;
  bool spun_up_ = false;                  // the drive motor has been in a velocity mode
  bool confirm_at_next_sync_ = false;     // the master has its answer to 0x6061 = 10
  bool epoch_confirmed_ = false;          // the epoch moved to the master's confirmation
  std::uint32_t confirmations_seen_ = 0;  // the drive motor's, at the last SYNC
  GeneratorLaw law_;
  std::array<Machine, 2> machines_{};
  std::size_t count_ = 0;
  std::int64_t watchdog_ns_ = 0;
  std::int64_t settled_ns_ = kNotSettled;  // the time of the last poll when settled, until next
  EmulatorNodeStats stats_;
};

}  // namespace wtsim::bench
