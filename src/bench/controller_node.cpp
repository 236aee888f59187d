#include "wtsim/bench/controller_node.hpp"

#include <cmath>

#include "wtsim/canopen/pdo.hpp"

namespace wtsim::bench {

namespace {
constexpr std::uint16_t kStatusFaultBit = 0x0008;  // CiA 402 statusword bit 3
constexpr std::uint16_t kStatusLimitBit = 0x0800;  // bit 11: internal limit active
}  // namespace

ControllerNode::ControllerNode(control::ControllerCore& core, canopen::Master& master,
                               can::Transport& bus, GeneratorMode mode)
    : core_(core),
      master_(master),
      bus_(bus),
      mode_(mode),
      has_generator_(mode != GeneratorMode::kNone && master.node_count() > kGeneratorIndex) {}

void ControllerNode::start(std::int64_t now_ns) noexcept {
  run_started_ = false;
  master_.start(now_ns);
  flush();
}

void ControllerNode::flush() noexcept {
  can::Frame f;
  while (master_.pop_frame(f)) {
    if (bus_.send(f) != can::SendStatus::kOk) {
      ++stats_.send_failures;
    } else if (f.id == 0x080) {
      ++stats_.syncs_sent;
    } else if (f.id > 0x200 && f.id < 0x280) {
      ++stats_.rpdos_sent;
    }
  }
}

void ControllerNode::handle(const can::Frame& f, std::int64_t now_ns, bool before_sync) noexcept {
  if (f.id > canopen::kTpdo1CobIdBase && f.id < canopen::kTpdo1CobIdBase + 0x80) {
    const int i = master_.index_of(static_cast<std::uint8_t>(f.id - canopen::kTpdo1CobIdBase));
    if (before_sync && i >= 0) ++stats_.feedback_late;  // its cycle is over: not this one's
    if (!before_sync && i == static_cast<int>(kDriveIndex)) feedback_ns_ = now_ns;
  }
  if (!master_.on_frame(f, now_ns)) ++stats_.frames_rejected;
  flush();  // an SDO answer may have a next request
}

bool ControllerNode::all_fresh() const noexcept {
  for (std::size_t i = 0; i < master_.node_count(); ++i) {
    if (!master_.feedback(i).fresh) return false;
  }
  return true;
}

void ControllerNode::begin_cycle(std::int64_t now_ns) noexcept {
  event_count_ = 0;
  // Whatever is still queued belongs to the cycle before (or to no cycle): handled now, so that
  // the fresh marks below are this SYNC's only.
  can::Frame f;
  std::int64_t rx = 0;
  while (true) {
    const can::RecvStatus st = bus_.receive(f, 0, rx);
    if (st == can::RecvStatus::kDown) ++stats_.bus_down;
    if (st != can::RecvStatus::kMessage) break;
    handle(f, now_ns, true);
  }
  master_.begin_cycle(now_ns);
  flush();
}

model::FeedbackMsg ControllerNode::feedback() const noexcept {
  const canopen::NodeFeedback& d = master_.feedback(kDriveIndex);
  model::FeedbackMsg fb;
  fb.speed_radps = d.velocity_radps;
  double drive_nm = d.has_torque ? d.torque_nm : 0.0;
  double generator_nm = 0.0;
  std::uint8_t status = 0;
  const canopen::NodeStatus& ds = master_.status(kDriveIndex);
  if (ds.drive_state == canopen::DriveState::kOperationEnabled) status |= model::kStatusEnabled;
  if (d.statusword & kStatusFaultBit) status |= model::kStatusFault;
  if (d.statusword & kStatusLimitBit) status |= model::kStatusCommandRefused;
  if (has_generator_) {
    const canopen::NodeFeedback& g = master_.feedback(kGeneratorIndex);
    generator_nm = g.has_torque ? g.torque_nm : 0.0;
    if (g.statusword & kStatusFaultBit) status |= model::kStatusFault;
    if (mode_ == GeneratorMode::kCommanded && (g.statusword & kStatusLimitBit)) {
      status |= model::kStatusCommandRefused;
    }
  }
  fb.applied_torque_nm = drive_nm - generator_nm;
  fb.generator_torque_nm = generator_nm;
  fb.status = status;
  return fb;
}

void ControllerNode::take_events(double t) noexcept {
  canopen::MasterEvent e;
  while (master_.pop_event(e)) {
    if (event_count_ < events_.size()) {
      events_[event_count_++] = e;
    } else {
      ++events_dropped_;
    }
    if (!master_.ready()) continue;  // start-up: the master's own error handling
    switch (e.kind) {
      case canopen::MasterEventKind::kFault:
        core_.raise_fault(control::FaultCause::kDriveFault, t);
        break;
      case canopen::MasterEventKind::kHeartbeatLost:
        core_.raise_fault(control::FaultCause::kHeartbeatLost, t);
        break;
      case canopen::MasterEventKind::kLeftOperationEnabled: {
        const int i = master_.index_of(e.node);
        if (i >= 0 && master_.plan(static_cast<std::size_t>(i)).commanded) {
          core_.raise_fault(control::FaultCause::kDriveLost, t);
        }
        break;
      }
      case canopen::MasterEventKind::kLeftOperational:
      case canopen::MasterEventKind::kUnexpectedNmtState:
      case canopen::MasterEventKind::kBootUp:
        core_.raise_fault(control::FaultCause::kDriveLost, t);
        break;
      default:
        break;
    }
  }
}

bool ControllerNode::finish_cycle(double t, control::ControlRecord& rec,
                                  std::int64_t now_ns) noexcept {
  std::array<std::int16_t, canopen::kMasterMaxNodes> targets{};
  if (!master_.ready()) {
    finish_startup_cycle(now_ns);
    return false;
  }
  ++stats_.cycles;
  take_events(t);
  if (!run_started_) {
    run_started_ = true;
    // After a spin-up the shaft is within the tolerance of the start speed, not on it: the loop
    // starts in its steady state at the speed measured at t = 0.
    if (master_.speed_report().spun_up)
      core_.reset(t, master_.feedback(kDriveIndex).velocity_radps);
  }
  if (master_.failed()) core_.raise_fault(control::FaultCause::kDriveLost, t);
  fresh_ = master_.feedback(kDriveIndex).fresh &&
           (mode_ != GeneratorMode::kMeasured || master_.feedback(kGeneratorIndex).fresh);
  if (!fresh_) ++stats_.feedback_missing;
  if (fresh_) core_.cycle_timing(static_cast<double>(feedback_ns_) * 1e-9 - t);
  fb_ = feedback();
  if (fresh_ && (fb_.status & model::kStatusFault)) ++stats_.drive_faulted_cycles;
  if (fresh_ && (fb_.status & model::kStatusCommandRefused)) ++stats_.drive_limited_cycles;
  cmd_ = core_.step(fb_, fresh_, t, rec);
  if (cmd_.control & model::kControlResetFault) {
    for (std::size_t i = 0; i < master_.node_count(); ++i) {
      if (master_.plan(i).commanded) master_.request_fault_reset(i);
    }
  }
  const bool enable = (cmd_.control & model::kControlEnable) != 0;
  const double drive_nm = mode_ == GeneratorMode::kNone
                              ? cmd_.drive_torque_nm - cmd_.generator_torque_nm
                              : cmd_.drive_torque_nm;
  auto put = [&](std::size_t i, double nm) {
    const canopen::DriveUnits::Permille p = master_.plan(i).units.torque_permille(nm);
    if (p.clamped) ++stats_.targets_clamped;
    targets[i] = enable ? p.value : std::int16_t{0};
  };
  put(kDriveIndex, drive_nm);
  if (has_generator_ && mode_ == GeneratorMode::kCommanded) {
    put(kGeneratorIndex, cmd_.generator_torque_nm);
  }
  master_.finish_cycle(std::span<const std::int16_t>(targets.data(), master_.node_count()), now_ns);
  flush();
  return true;
}

void ControllerNode::finish_startup_cycle(std::int64_t now_ns) noexcept {
  take_events(0.0);  // nothing is raised into the core before the master is ready
  std::array<std::int16_t, canopen::kMasterMaxNodes> targets{};
  // (Also in the start-up cycle in which the switch was confirmed: the preset until the first
  // command, never a zero in between.)
  if (master_.phase() == canopen::MasterPhase::kSpinningUp ||
      (master_.ready() && master_.speed_report().spun_up)) {
    // The preset for the switch to CST: the compensated loop's steady state at the first Delta T
    // (net: the generator holds zero torque; a measured one's own torque added).
    const double w = master_.feedback(kDriveIndex).velocity_radps;
    double drive_nm = core_.steady_command(0.0, w);
    if (has_generator_ && mode_ == GeneratorMode::kMeasured) {
      const canopen::NodeFeedback& g = master_.feedback(kGeneratorIndex);
      if (g.has_torque) drive_nm += g.torque_nm;
    }
    targets[kDriveIndex] = master_.plan(kDriveIndex).units.torque_permille(drive_nm).value;
  }
  master_.finish_cycle(std::span<const std::int16_t>(targets.data(), master_.node_count()), now_ns);
  flush();
}

void ControllerNode::begin_stop(std::int64_t now_ns) noexcept {
  // A ramp to rest runs on the measured speed: not after a trip that says it is not to be
  // trusted (the drive is disabled and the shaft coasts).
  const control::FaultCause f = core_.fault();
  const bool speed_trusted = f != control::FaultCause::kSensorFrozen &&
                             f != control::FaultCause::kNonFinite &&
                             f != control::FaultCause::kFeedbackMissing;
  master_.begin_stop(now_ns, speed_trusted);
  flush();
}

}  // namespace wtsim::bench
