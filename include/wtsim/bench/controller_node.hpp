#pragma once
// The controller's side of the bus: the controller core behind the CANopen master
// (canopen::Master, drives in CST), the same offline and in real time. The owner keeps time and
// calls, every period:
//
//   begin_cycle(now)                 frames still queued are handled first (a TPDO among them
//                                    came after its cycle's deadline: counted late, not used),
//                                    then SYNC
//   receive(deadline, clock)         the TPDOs of this SYNC, until each node's is in or the
//                                    deadline passes (heartbeats, EMCY and SDO answers on the way)
//   finish_cycle(t, rec, now)        once the master is ready: the master's events into the
//                                    core's protection, the feedback in the core's units, the
//                                    core's step, its command as the RPDOs (‰ of each drive's
//                                    rated torque, the clamps counted); the start-up's and the
//                                    stop's cycles end with finish_startup_cycle(now) instead
//                                    (the master's own RPDOs, torque 0)
//
// Before the cycle, start(now) and pump(deadline, clock) run the master's start-up up to NMT
// start (SDO transfers: no cycle needed); the owner then cycles until master().ready() (or
// failed()). When the master spins the drive motor up (MasterConfig::speed.spin_up), the
// start-up cycles give it the preset for the switch to CST: the compensated loop's steady state
// at Delta T(0, the measured speed) (ControllerCore::steady_command), net (the generator holds
// zero torque; a measured generator's own torque is added); the first cycle with the master ready
// restarts the core in that steady state at the speed measured then (ControllerCore::reset).
// After a trip or a stop request, once core.stopped(): begin_stop(now), and cycles until
// master().stopped() (or failed()): torque 0, (with the ramp stop) the drive motor ramped to rest
// in its speed loop unless the trip says the measured speed is not to be trusted (sensor_frozen,
// non_finite, feedback_missing: it coasts), then the drives disabled (switched on but not
// enabled), and NMT pre-operational.
//
// Supervision into the core's protection (ControllerCore::raise_fault): a drive's fault bit
// (drive_fault), a lost heartbeat (heartbeat_lost), a node that reset, left NMT operational or
// (a commanded one) left Operation enabled (drive_lost), and the master failing (drive_lost). A
// measured generator may enable and disable itself: its own controller's business. Every master
// event of a cycle is kept for the owner to log (events()). The command's reset-fault bit becomes
// the master's fault reset (request_fault_reset) for each commanded drive: nothing else leaves a
// drive's fault.
//
// Timing: the drive motor's TPDO's arrival against the cycle's time goes to the core
// (ControllerCore::cycle_timing) before its step: a cycle whose SYNC went out late, or which the
// drives handled late, is marked off its time for the identification.
//
// The feedback: speed from the drive motor's velocity actual; applied torque drive - generator
// (their 0x6077); the generator's torque for Delta T when it is measured; status: enabled when
// the drive motor is in Operation enabled, fault when any node's statusword says so, refused
// when a commanded drive limits (statusword bit 11). Fresh when the drive motor's TPDO of this
// cycle came (and the measured generator's too).
//
// Real-time safe after construction.

#include <array>
#include <cstdint>
#include <span>

#include "wtsim/bench/bus_config.hpp"
#include "wtsim/can/transport.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/control/controller_core.hpp"

namespace wtsim::bench {

struct ControllerNodeStats {
  std::uint64_t cycles = 0;  // finish_cycle() with the master ready
  std::uint64_t feedback_missing = 0;
  std::uint64_t feedback_late = 0;  // TPDOs that came after their cycle's deadline
  std::uint64_t send_failures = 0;
  std::uint64_t bus_down = 0;
  std::uint64_t drive_faulted_cycles = 0;  // feedbacks reporting a drive fault
  std::uint64_t frames_rejected = 0;       // received frames the master does not use
  std::uint64_t targets_clamped = 0;       // torques beyond a drive's max (or its int16)
  std::uint64_t drive_limited_cycles = 0;  // fresh feedbacks with a drive limiting (bit 11)
  std::uint64_t syncs_sent = 0;            // SYNC frames the bus took
  std::uint64_t rpdos_sent = 0;            // RPDO1 frames the bus took, all nodes
};

class ControllerNode {
 public:
  static constexpr std::size_t kMaxEvents = 32;

  ControllerNode(control::ControllerCore& core, canopen::Master& master, can::Transport& bus,
                 GeneratorMode mode);

  // ---- start-up ----
  void start(std::int64_t now_ns) noexcept;
  // Frames until the deadline (a past deadline: those queued), the master's timers, its frames
  // out. clock() gives the time (ns) of each frame as it arrives.
  template <typename Clock>
  void pump(std::int64_t deadline_ns, Clock&& clock) noexcept {
    can::Frame f;
    std::int64_t rx = 0;
    while (true) {
      const can::RecvStatus st = bus_.receive(f, deadline_ns, rx);
      if (st == can::RecvStatus::kDown) ++stats_.bus_down;
      if (st != can::RecvStatus::kMessage) break;
      handle(f, clock(), false);
    }
    master_.poll(clock());
    flush();
  }

  // ---- the cycle ----
  void begin_cycle(std::int64_t now_ns) noexcept;
  // True when every node's TPDO of this cycle came.
  template <typename Clock>
  bool receive(std::int64_t deadline_ns, Clock&& clock) noexcept {
    can::Frame f;
    std::int64_t rx = 0;
    while (!all_fresh()) {
      const can::RecvStatus st = bus_.receive(f, deadline_ns, rx);
      if (st == can::RecvStatus::kDown) ++stats_.bus_down;
      if (st != can::RecvStatus::kMessage) break;
      handle(f, clock(), false);
    }
    return all_fresh();
  }
  // rec is filled once the master is ready (the core stepped); returns whether it was.
  bool finish_cycle(double t, control::ControlRecord& rec, std::int64_t now_ns) noexcept;
  // A cycle of the start-up or the stop: the master's RPDOs with torque 0, the core left alone
  // (also in the cycle in which the drives reach Operation enabled).
  void finish_startup_cycle(std::int64_t now_ns) noexcept;
  // The clean stop (see above).
  void begin_stop(std::int64_t now_ns) noexcept;

  // This cycle's master events (from begin_cycle on), oldest first.
  std::span<const canopen::MasterEvent> events() const noexcept {
    return {events_.data(), event_count_};
  }
  std::uint32_t events_dropped() const noexcept { return events_dropped_; }
  bool feedback_fresh() const noexcept { return fresh_; }
  const ControllerNodeStats& stats() const noexcept { return stats_; }
  const canopen::Master& master() const noexcept { return master_; }
  const model::FeedbackMsg& last_feedback() const noexcept { return fb_; }
  const model::CommandMsg& last_command() const noexcept { return cmd_; }

 private:
  void handle(const can::Frame& f, std::int64_t now_ns, bool before_sync) noexcept;
  bool all_fresh() const noexcept;
  void flush() noexcept;
  void take_events(double t) noexcept;
  model::FeedbackMsg feedback() const noexcept;

  control::ControllerCore& core_;
  canopen::Master& master_;
  can::Transport& bus_;
  GeneratorMode mode_;
  bool has_generator_;
  std::array<canopen::MasterEvent, kMaxEvents> events_{};
  std::size_t event_count_ = 0;
  std::uint32_t events_dropped_ = 0;
  bool fresh_ = false;
  bool run_started_ = false;      // the first cycle with the master ready is behind
  std::int64_t feedback_ns_ = 0;  // the drive motor's TPDO of this cycle: when it came
  model::FeedbackMsg fb_;
  model::CommandMsg cmd_;
  ControllerNodeStats stats_;
};

}  // namespace wtsim::bench
