#pragma once
// The converter and motor: what the drives on the bus do to the shaft, with no clock, socket or
// protocol inside (the CANopen side is bench::EmulatorNode's).
//
//   on_sync(t):       advance the shaft to t and sample it for the cycle's feedback (the TPDOs)
//   on_actuated(t):   the drives actuated their targets at this SYNC (a synchronous RPDO acts at
//                     the SYNC after the one of its cycle, CiA 301); the converter then takes
//                     (k0 + lambda0) T - T more (+ injected jitter), so that the torque acts
//                     (k0 + lambda0) T after the SYNC of the cycle that computed it, and holds it
//                     (zero-order hold) until the next one does. A torque whose instant has
//                     passed takes effect at once (counted late). A torque supersedes the
//                     torques of earlier cycles for the same machine not yet in effect that
//                     would take effect after it (counted superseded): the drive holds its
//                     newest target (only a shortened delay, or a jitter above T/2, does that).
//                     With a delay change, a cycle whose SYNC is at or after at_s takes the new
//                     delay (model::DelaySchedule).
//   set_now(t):       one machine's torque at once, outside the delay line: what a drive does on
//                     its own (its stop ramp, its power stage off), or a measured generator's
//                     own controller
//   advance_to(t):    integrate J_s omega' = tau - b omega in sub-steps (ContinuousPlant), with
//                     tau = drive motor - generator
//
// Fault injection (seeded, reproducible): dropped feedback (at random or in bursts), delay
// jitter, a frozen speed sensor. Real-time safe after construction.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <random>

#include "wtsim/dsp/histogram.hpp"
#include "wtsim/model/delay_schedule.hpp"
#include "wtsim/model/plant.hpp"

namespace wtsim::emulator {

struct FaultInjection {
  double drop_feedback_fraction = 0.0;  // each cycle's feedback dropped with this probability
  double delay_jitter_s = 0.0;          // the apply delay varies uniformly by +- this
  double freeze_speed_at_s = -1.0;      // >= 0: the reported speed freezes from then on
  // Bursts: burst_cycles feedbacks in a row dropped from burst_start_s on, again every
  // burst_every_s (0: once); burst_start_s < 0: none.
  double burst_start_s = -1.0;
  int burst_cycles = 0;
  double burst_every_s = 0.0;
  // A fraction of the drives' frames corrupted on the bus (can::CorruptingTransport; applied by
  // the harness, which owns the transport).
  double corrupt_frame_fraction = 0.0;
  std::uint64_t seed = 1;
};

struct EmulatorConfig {
  double period_s = 0.04;
  double inertia_kgm2 = 0.72;
  double viscous_friction_nms = 0.0;
  double delay_s = 0.18;  // (k0 + lambda0) T, from the SYNC of the command's cycle; >= period_s
  // From the cycle whose SYNC is at or after at_s (>= 0) on, a new delay (>= period_s).
  std::optional<model::DelayChange> delay_change;
  double substep_s = 1e-3;
  double initial_speed_radps = 0.0;
  double initial_torque_nm = 0.0;  // the drive motor's, held until the first actuation acts
  double initial_generator_torque_nm = 0.0;  // the generator's (a load), likewise
  // The drives fault (CiA 402 fault, EMCY 0x8250 RPDO timeout) when no RPDO came for this many
  // periods while they made torque (bench::EmulatorNode); 0: no watchdog.
  int watchdog_cycles = 5;
  // The drives' own torque limit (0x6072, as N·m of the drive's rated torque); unset: the drive
  // file's max_torque_permille. A fault injection: a drive that limits below the controller.
  std::optional<double> torque_limit_nm;
  FaultInjection faults;
};
// Setup: throws model::ParameterError naming the field.
void validate(const EmulatorConfig& c);
// The delay of each cycle's torque: delay_s, then delay_change's.
inline model::DelaySchedule delay_schedule(const EmulatorConfig& c) {
  return {c.delay_s, c.delay_change};
}

struct EmulatorStats {
  std::uint64_t syncs = 0;
  std::uint64_t actuations = 0;
  std::uint64_t commands_late = 0;        // took effect after their instant
  std::uint64_t commands_dropped = 0;     // delay line full
  std::uint64_t commands_superseded = 0;  // a newer cycle's torque took effect before them
  std::uint64_t feedback_dropped = 0;     // injected
  std::uint64_t direct_changes = 0;       // set_now() that changed a torque
};

inline constexpr unsigned kDrive = 1u, kGenerator = 2u;

struct ShaftSample {
  double speed_radps = 0.0;          // as the sensor reports it (frozen when injected)
  double drive_torque_nm = 0.0;      // the drive motor's torque in effect now
  double generator_torque_nm = 0.0;  // the generator's, in effect now (a load)
};

class EmulatorCore {
 public:
  static constexpr std::size_t kMaxPending = 128;

  explicit EmulatorCore(const EmulatorConfig& c);

  // nullopt when the injected faults drop this cycle's feedback.
  std::optional<ShaftSample> on_sync(double t) noexcept;
  // The torques the drives actuated at the SYNC at t, on the delay line: the drive motor's and
  // the generator's (a load: it brakes the shaft). mask: which of them (kDrive | kGenerator).
  void on_actuated(double drive_nm, double generator_nm, unsigned mask, double t) noexcept;
  // One machine's torque replaced at t, at once, its scheduled torques dropped: what a drive does
  // on its own (its stop ramp, its power stage off), and a measured generator's own controller.
  void set_now(unsigned machine, double torque_nm, double t) noexcept;
  // Real-time safe. The scenario's t = 0 on this core's time axis: the injected faults and the
  // delay change are scheduled from it (default 0: the same axis). A shaft that runs from
  // power-up (bench::EmulatorNode::run_from_power_on) has its t = 0 at power-up and the
  // scenario's when the master's run begins. The scenario's time of a SYNC is a whole number of
  // periods from that epoch, as the master counts its cycles: the master sends its SYNCs on its
  // deadline grid, and the time a SYNC takes to be handled here (under a period's half) is not
  // the scenario's time.
  void set_schedule_epoch(double t_s) noexcept { schedule_epoch_s_ = t_s; }
  double schedule_epoch() const noexcept { return schedule_epoch_s_; }
  void advance_to(double t) noexcept;

  double time() const noexcept { return plant_.time(); }
  double speed() const noexcept { return plant_.speed(); }
  // Net torque on the shaft now: drive - generator.
  double applied_torque() const noexcept { return plant_.applied_torque(); }
  double drive_torque() const noexcept { return drive_; }
  double generator_torque() const noexcept { return generator_; }
  const EmulatorStats& stats() const noexcept { return stats_; }
  const EmulatorConfig& config() const noexcept { return c_; }
  // The delay each actuated torque was scheduled with, from its cycle's SYNC (seconds): of the
  // cycles before the delay change (every cycle without one), and of those from it on.
  const dsp::Histogram& applied_delay() const noexcept { return applied_delay_; }
  const dsp::Histogram& applied_delay_after_change() const noexcept { return applied_delay_after_; }

 private:
  bool in_burst(double t) const noexcept;
  double scenario_time(double t) const noexcept;  // of a SYNC at t (see set_schedule_epoch)
  double schedule_epoch_s_ = 0.0;
  void apply(double t) noexcept;  // the net torque drive_ - generator_, at t
  struct Pending {
    double time;
    double drive, generator;
    unsigned mask;
  };
  EmulatorConfig c_;
  model::DelaySchedule delay_;
  model::ContinuousPlant plant_;
  double drive_;
  double generator_;
  std::array<Pending, kMaxPending> pending_{};
  std::size_t count_ = 0;
  double last_sync_t_ = 0.0, previous_sync_t_ = 0.0;
  int syncs_seen_ = 0;  // up to 2
  double frozen_speed_ = 0.0;
  bool frozen_ = false;
  std::mt19937_64 rng_;
  dsp::Histogram applied_delay_, applied_delay_after_;
  EmulatorStats stats_;
};

}  // namespace wtsim::emulator
