#include "wtsim/bench/emulator_node.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "wtsim/canopen/pdo.hpp"

namespace wtsim::bench {

namespace {
constexpr std::uint32_t kSyncId = 0x080;
constexpr std::uint32_t kRpdo1Base = 0x200;
constexpr std::uint16_t kEmcyRpdoTimeout = 0x8250;  // CiA 301: RPDO timeout
}  // namespace

EmulatorNode::EmulatorNode(emulator::EmulatorCore& core, canopen::DriveDevice& drive,
                           canopen::DriveDevice* generator, can::Transport& bus,
                           std::int64_t epoch_ns, GeneratorLaw law)
    : core_(core), bus_(bus), epoch_ns_(epoch_ns), law_(law) {
  machines_[count_++] = {&drive, emulator::kDrive, false, 0, false};
  if (generator != nullptr) {
    const bool local = law.torque_nm != nullptr;
    machines_[count_++] = {generator, emulator::kGenerator, local, 0, false};
  }
  watchdog_ns_ = core.config().watchdog_cycles > 0
                     ? static_cast<std::int64_t>(std::llround(core.config().watchdog_cycles *
                                                              core.config().period_s * 1e9))
                     : 0;
}

void EmulatorNode::power_on(std::int64_t now_ns) noexcept {
  origin_ns_ = now_ns;
  for (std::size_t i = 0; i < count_; ++i) {
    Machine& m = machines_[i];
    m.device->power_on(now_ns);
    if (m.local) {
      m.device->set_local_control(true, now_ns);
      m.device->local_mode(canopen::kModeCst, now_ns);
    }
  }
  flush(false);
}

bool EmulatorNode::any_fault() const noexcept {
  for (std::size_t i = 0; i < count_; ++i) {
    if (machines_[i].device->error_code() != 0) return true;
  }
  return false;
}

void EmulatorNode::flush(bool withhold_tpdos) noexcept {
  for (std::size_t i = 0; i < count_; ++i) {
    canopen::DriveDevice& d = *machines_[i].device;
    if (d.pending() == 0) continue;
    const std::uint32_t tpdo = canopen::kTpdo1CobIdBase + d.config().node_id;
    can::Frame f;
    while (d.pop(f)) {
      if (withhold_tpdos && f.id == tpdo) {
        ++stats_.tpdos_withheld;
        continue;
      }
      if (bus_.send(f) != can::SendStatus::kOk) ++stats_.send_failures;
    }
  }
}

void EmulatorNode::on_sync(const can::Frame& f, std::int64_t now_ns) noexcept {
  ++stats_.syncs;
  if (auto_epoch_) find_epoch(now_ns);
  const double t = core_time_s(now_ns);
  // Before t = 0 (an offline start-up, before set_epoch()) the shaft waits for the run, unless it
  // runs from power-up.
  const bool running = runs_ || now_ns >= epoch_ns_;
  const std::optional<emulator::ShaftSample> s =
      running ? core_.on_sync(t)
              : std::optional<emulator::ShaftSample>(emulator::ShaftSample{
                    core_.speed(), core_.drive_torque(), core_.generator_torque()});
  const emulator::ShaftSample v =
      s ? *s : emulator::ShaftSample{core_.speed(), core_.drive_torque(), core_.generator_torque()};
  // A measured generator's controller sets its torque from what it measures now.
  for (std::size_t i = 0; i < count_; ++i) {
    Machine& m = machines_[i];
    if (!m.local) continue;
    const double tg =
        law_.torque_nm(law_.context, v.speed_radps, epoch_found() ? time_s(now_ns) : 0.0);
    const canopen::DriveDevice& d = *m.device;
    const double permille = std::round(tg / d.torque_unit_nm());
    const auto target = static_cast<std::int16_t>(std::clamp(permille, -32768.0, 32767.0));
    if (m.device->local_enable(now_ns)) {
      m.device->local_command(canopen::controlword::kEnableOperation, target, now_ns);
    }
    // In effect at once: its TPDO of this SYNC reports it.
    core_.set_now(
        m.channel,
        m.device->torque_mode() == canopen::TorqueMode::kOff ? 0.0 : m.device->torque_command_nm(),
        t);
  }
  for (std::size_t i = 0; i < count_; ++i) {
    Machine& m = machines_[i];
    const double own =
        m.local ? (m.channel == emulator::kDrive ? core_.drive_torque() : core_.generator_torque())
                : (m.channel == emulator::kDrive ? v.drive_torque_nm : v.generator_torque_nm);
    m.device->set_actual(v.speed_radps, own);
    m.device->on_frame(f, now_ns);
  }
  // What the devices actuated at this SYNC: on the delay line for those that follow their
  // target; at once for a local one.
  double drive_nm = 0.0, generator_nm = 0.0;
  unsigned mask = 0;
  for (std::size_t i = 0; i < count_; ++i) {
    Machine& m = machines_[i];
    if (m.device->torque_mode() != canopen::TorqueMode::kFollowTarget) continue;
    if (m.local) continue;                 // set above
    if (m.device->speed_mode()) continue;  // its speed loop's, at once (own_torques)
    (m.channel == emulator::kDrive ? drive_nm : generator_nm) = m.device->torque_command_nm();
    mask |= m.channel;
  }
  if (running) core_.on_actuated(drive_nm, generator_nm, mask, t);
  flush(!s.has_value());
}

void EmulatorNode::handle(const can::Frame& f, std::int64_t now_ns) noexcept {
  settled_ns_ = kNotSettled;
  if (f.id == kSyncId) {
    on_sync(f, now_ns);
  } else {
    for (std::size_t i = 0; i < count_; ++i) {
      Machine& m = machines_[i];
      const bool rpdo = f.id == kRpdo1Base + m.device->config().node_id;
      const canopen::DriveDeviceCounters before = m.device->counters();
      m.device->on_frame(f, now_ns);
      if (!rpdo) continue;
      ++stats_.rpdos;
      const canopen::DriveDeviceCounters& after = m.device->counters();
      // Only an RPDO the device took feeds the watchdog (not one refused for its length, or
      // under local control, or outside NMT operational).
      if (after.rpdo_length_errors == before.rpdo_length_errors &&
          after.rpdo_refused_local == before.rpdo_refused_local &&
          after.frames_ignored == before.frames_ignored) {
        m.last_rpdo_ns = now_ns;
      }
    }
  }
  poll(now_ns);
}

void EmulatorNode::find_epoch(std::int64_t now_ns) noexcept {
  const bool velocity = machines_[0].device->speed_mode();
  if (velocity) spun_up_ = true;
  if (runs_ && epoch_found() && velocity && now_ns - epoch_ns_ < kEpochConfirmNs) {
    // The master spins the shaft up: its t = 0 is after the switch back to CST.
    epoch_ns_ = kNoEpoch;
    core_.set_schedule_epoch(kNothingScheduled);
  }
  // After the spin-up, the master's answer to 0x6061 = 10: it has the answer in the cycle of the
  // first SYNC after it (before that SYNC's TPDOs on the bus, or at the start of that cycle), and
  // its t = 0 is the SYNC after that one.
  const std::uint32_t confirmations = machines_[0].device->counters().cst_confirmations;
  const bool answered = confirmations != confirmations_seen_;
  confirmations_seen_ = confirmations;
  if (confirm_at_next_sync_) {
    confirm_at_next_sync_ = false;
    epoch_confirmed_ = true;
    set_epoch(now_ns);
    return;
  }
  if (runs_ && spun_up_ && !velocity && !epoch_confirmed_ && answered) confirm_at_next_sync_ = true;
  if (epoch_found() || (runs_ && velocity)) return;
  for (std::size_t i = 0; i < count_; ++i) {
    const Machine& m = machines_[i];
    if (!m.local && m.device->drive_state() != canopen::DriveState::kOperationEnabled) return;
  }
  set_epoch(now_ns);
}

void EmulatorNode::own_torques(std::int64_t now_ns) noexcept {
  const double t = core_time_s(now_ns);
  for (std::size_t i = 0; i < count_; ++i) {
    Machine& m = machines_[i];
    switch (m.device->torque_mode()) {
      case canopen::TorqueMode::kFollowTarget:
        // The drive's own speed loop (CSV, PV) acts at once; a target torque is on the delay
        // line, from each SYNC.
        if (m.device->speed_mode())
          core_.set_now(m.channel, m.device->speed_mode_torque(core_.speed(), now_ns), t);
        break;
      case canopen::TorqueMode::kRampToZero:
        core_.set_now(m.channel, m.device->torque_command_nm(), t);
        break;
      case canopen::TorqueMode::kOff:
        core_.set_now(m.channel, 0.0, t);
        break;
    }
  }
}

void EmulatorNode::poll(std::int64_t now_ns) noexcept {
  const double t = core_time_s(now_ns);
  const bool at_time = core_.time() == t;  // the shaft at now already: the poll is settled
  for (std::size_t i = 0; i < count_; ++i) {
    Machine& m = machines_[i];
    m.device->poll(now_ns);
    const bool enabled = m.device->drive_state() == canopen::DriveState::kOperationEnabled;
    if (!enabled || m.local) {
      m.armed = false;
    } else if (!m.armed) {
      m.armed = true;  // from entering Operation enabled
      m.last_rpdo_ns = now_ns;
    } else if (watchdog_ns_ > 0 && now_ns - m.last_rpdo_ns > watchdog_ns_) {
      m.device->raise_fault(kEmcyRpdoTimeout, now_ns);
      ++stats_.watchdog_trips;
      m.armed = false;
    }
  }
  own_torques(now_ns);
  core_.advance_to(t);
  stats_.output_overflows = 0;
  for (std::size_t i = 0; i < count_; ++i) {
    stats_.output_overflows += machines_[i].device->counters().output_overflows;
  }
  flush(false);
  settled_ns_ = at_time ? now_ns : kNotSettled;
}

}  // namespace wtsim::bench
