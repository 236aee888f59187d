#include "wtsim/canopen/drive402.hpp"

#include <cmath>

#include <stdexcept>
#include <string>

namespace wtsim::canopen {
namespace {

// Statusword bits besides the state bits.
constexpr std::uint16_t kSwVoltageEnabled = 1u << 4;
constexpr std::uint16_t kSwQuickStop = 1u << 5;  // active low: 0 = quick stop active
constexpr std::uint16_t kSwWarning = 1u << 7;
constexpr std::uint16_t kSwTargetReached = 1u << 10;
constexpr std::uint16_t kSwInternalLimit = 1u << 11;
constexpr std::uint16_t kSwFollowsCommand = 1u << 12;  // CSP/CSV/CST: target used

constexpr std::uint16_t kCwFaultResetBit = 0x0080;

bool quick_stop_option_ok(std::int16_t c) noexcept {
  return c >= 0 && c <= 8;
}
bool fault_reaction_option_ok(std::int16_t c) noexcept {
  return c >= 0 && c <= 4;
}
bool stays_in_quick_stop(std::int16_t option) noexcept {
  return option >= 5 && option <= 8;
}
bool cyclic_mode(std::int8_t m) noexcept {
  return m == kModeCsp || m == kModeCsv || m == kModeCst;
}

}  // namespace

std::optional<std::int8_t> velocity_unit_exponent(double rpm) noexcept {
  const double e = std::log10(rpm);
  const double er = std::round(e);
  if (!std::isfinite(e) || std::abs(e - er) > 1e-9 || er < -6 || er > 3) return std::nullopt;
  return static_cast<std::int8_t>(er);
}

const char* to_string(DriveState s) noexcept {
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
      return "not ready to switch on";
    case DriveState::kSwitchOnDisabled:
      return "switch on disabled";
    case DriveState::kReadyToSwitchOn:
      return "ready to switch on";
    case DriveState::kSwitchedOn:
      return "switched on";
    case DriveState::kOperationEnabled:
      return "operation enabled";
    case DriveState::kQuickStopActive:
      return "quick stop active";
    case DriveState::kFaultReactionActive:
      return "fault reaction active";
    case DriveState::kFault:
      return "fault";
  }
  return "?";
}

DriveCommand decode_controlword(std::uint16_t cw) noexcept {
  // The masks of the command table; for bit 7 = 0 exactly one matches.
  if ((cw & 0x0082u) == 0x0000u) return DriveCommand::kDisableVoltage;
  if ((cw & 0x0086u) == 0x0002u) return DriveCommand::kQuickStop;
  if ((cw & 0x0087u) == 0x0006u) return DriveCommand::kShutdown;
  if ((cw & 0x008Fu) == 0x0007u) return DriveCommand::kSwitchOn;
  if ((cw & 0x008Fu) == 0x000Fu) return DriveCommand::kEnableOperation;
  return DriveCommand::kNone;
}

std::uint16_t statusword_state_bits(DriveState s) noexcept {
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
      return 0x0000;
    case DriveState::kSwitchOnDisabled:
      return 0x0040;
    case DriveState::kReadyToSwitchOn:
      return 0x0021;
    case DriveState::kSwitchedOn:
      return 0x0023;
    case DriveState::kOperationEnabled:
      return 0x0027;
    case DriveState::kQuickStopActive:
      return 0x0007;
    case DriveState::kFaultReactionActive:
      return 0x000F;
    case DriveState::kFault:
      return 0x0008;
  }
  return 0;
}

std::optional<DriveState> decode_statusword(std::uint16_t sw) noexcept {
  switch (sw & 0x004Fu) {
    case 0x0000u:
      return DriveState::kNotReadyToSwitchOn;
    case 0x0040u:
      return DriveState::kSwitchOnDisabled;
    case 0x000Fu:
      return DriveState::kFaultReactionActive;
    case 0x0008u:
      return DriveState::kFault;
    default:
      break;
  }
  switch (sw & 0x006Fu) {
    case 0x0021u:
      return DriveState::kReadyToSwitchOn;
    case 0x0023u:
      return DriveState::kSwitchedOn;
    case 0x0027u:
      return DriveState::kOperationEnabled;
    case 0x0007u:
      return DriveState::kQuickStopActive;
    default:
      return std::nullopt;
  }
}

void validate(const Drive402Config& c) {
  if ((c.supported_modes & 0xFFFFu) == 0) {
    throw std::invalid_argument(
        "CiA 402: no standard mode of operation in the supported modes "
        "(0x6502 bits 0..15 are all 0)");
  }
  if (c.mode != 0 && (c.supported_modes & supported_mode_bit(c.mode)) == 0) {
    throw std::invalid_argument("CiA 402: power-on mode of operation " + std::to_string(c.mode) +
                                " is not in the supported modes (0x6502)");
  }
  if (!quick_stop_option_ok(c.quick_stop_option)) {
    throw std::invalid_argument("CiA 402: quick stop option code (0x605A) " +
                                std::to_string(c.quick_stop_option) + " is outside 0..8");
  }
  if (!fault_reaction_option_ok(c.fault_reaction_option)) {
    throw std::invalid_argument("CiA 402: fault reaction option code (0x605E) " +
                                std::to_string(c.fault_reaction_option) + " is outside 0..4");
  }
}

Drive402::Drive402(const Drive402Config& c) : config_(c) {
  validate(c);
  reset();
}

DriveStep Drive402::reset() noexcept {
  state_ = DriveState::kNotReadyToSwitchOn;
  last_cw_ = 0;
  error_code_ = 0;
  mode_ = config_.mode;
  mode_display_ = config_.mode;
  quick_stop_option_ = config_.quick_stop_option;
  fault_reaction_option_ = config_.fault_reaction_option;
  quick_stop_done_ = false;
  return step(0);
}

DriveStep Drive402::step(std::int8_t transition, std::int8_t follow_on) const noexcept {
  DriveStep s;
  s.transition = transition;
  s.follow_on = follow_on;
  s.state = state_;
  s.statusword = statusword();
  return s;
}

DriveStep Drive402::finish_initialisation() noexcept {
  if (state_ != DriveState::kNotReadyToSwitchOn) return step(-1);
  state_ = DriveState::kSwitchOnDisabled;
  return step(1);
}

DriveStep Drive402::on_controlword(std::uint16_t cw) noexcept {
  const bool fault_reset_edge = (cw & kCwFaultResetBit) != 0 && (last_cw_ & kCwFaultResetBit) == 0;
  last_cw_ = cw;
  const DriveCommand c = decode_controlword(cw);
  switch (state_) {
    case DriveState::kNotReadyToSwitchOn:
    case DriveState::kFaultReactionActive:
      return step(-1);  // both leave automatically, never by a command
    case DriveState::kFault:
      if (!fault_reset_edge) return step(-1);
      state_ = DriveState::kSwitchOnDisabled;
      error_code_ = 0;
      return step(15);
    case DriveState::kSwitchOnDisabled:
      if (c != DriveCommand::kShutdown) return step(-1);
      state_ = DriveState::kReadyToSwitchOn;
      return step(2);
    case DriveState::kReadyToSwitchOn:
      if (c == DriveCommand::kSwitchOn) {
        state_ = DriveState::kSwitchedOn;
        return step(3);
      }
      if (c == DriveCommand::kEnableOperation) {  // "switch on + enable operation": 3 + 4
        state_ = DriveState::kOperationEnabled;
        return step(3, 4);
      }
      if (c == DriveCommand::kQuickStop || c == DriveCommand::kDisableVoltage) {
        state_ = DriveState::kSwitchOnDisabled;
        return step(7);
      }
      return step(-1);
    case DriveState::kSwitchedOn:
      if (c == DriveCommand::kEnableOperation) {
        state_ = DriveState::kOperationEnabled;
        return step(4);
      }
      if (c == DriveCommand::kShutdown) {
        state_ = DriveState::kReadyToSwitchOn;
        return step(6);
      }
      if (c == DriveCommand::kQuickStop || c == DriveCommand::kDisableVoltage) {
        state_ = DriveState::kSwitchOnDisabled;
        return step(10);
      }
      return step(-1);
    case DriveState::kOperationEnabled:
      if (c == DriveCommand::kSwitchOn) {  // disable operation
        state_ = DriveState::kSwitchedOn;
        return step(5);
      }
      if (c == DriveCommand::kShutdown) {
        state_ = DriveState::kReadyToSwitchOn;
        return step(8);
      }
      if (c == DriveCommand::kDisableVoltage) {
        state_ = DriveState::kSwitchOnDisabled;
        return step(9);
      }
      if (c == DriveCommand::kQuickStop) {
        quick_stop_done_ = false;
        if (quick_stop_option_ == 0) {  // disable drive function: no ramp, 11 then 12
          state_ = DriveState::kSwitchOnDisabled;
          return step(11, 12);
        }
        state_ = DriveState::kQuickStopActive;
        return step(11);
      }
      return step(-1);
    case DriveState::kQuickStopActive:
      if (c == DriveCommand::kDisableVoltage) {
        state_ = DriveState::kSwitchOnDisabled;
        return step(12);
      }
      if (c == DriveCommand::kEnableOperation && stays_in_quick_stop(quick_stop_option_)) {
        state_ = DriveState::kOperationEnabled;
        return step(16);
      }
      return step(-1);
  }
  return step(-1);
}

DriveStep Drive402::enter_fault_reaction(std::uint16_t error_code) noexcept {
  error_code_ = error_code;
  if (fault_reaction_option_ == 0) {  // disable drive, motor free: no reaction to wait for
    state_ = DriveState::kFault;
    return step(13, 14);
  }
  state_ = DriveState::kFaultReactionActive;
  return step(13);
}

DriveStep Drive402::on_fault(std::uint16_t error_code) noexcept {
  if (state_ == DriveState::kFaultReactionActive || state_ == DriveState::kFault) {
    error_code_ = error_code;  // 0x603F: the last error
    return step(-1);
  }
  return enter_fault_reaction(error_code);
}

DriveStep Drive402::fault_reaction_finished() noexcept {
  if (state_ != DriveState::kFaultReactionActive) return step(-1);
  state_ = DriveState::kFault;
  return step(14);
}

DriveStep Drive402::quick_stop_finished() noexcept {
  if (state_ != DriveState::kQuickStopActive) return step(-1);
  quick_stop_done_ = true;
  if (stays_in_quick_stop(quick_stop_option_)) return step(-1);
  state_ = DriveState::kSwitchOnDisabled;
  return step(12);
}

bool Drive402::set_mode(std::int8_t mode) noexcept {
  if (mode == 0) {  // "no mode change"
    mode_ = 0;
    return true;
  }
  if ((config_.supported_modes & supported_mode_bit(mode)) == 0) return false;
  mode_ = mode;
  mode_display_ = mode;
  return true;
}

bool Drive402::set_quick_stop_option(std::int16_t code) noexcept {
  if (!quick_stop_option_ok(code)) return false;
  quick_stop_option_ = code;
  return true;
}

bool Drive402::set_fault_reaction_option(std::int16_t code) noexcept {
  if (!fault_reaction_option_ok(code)) return false;
  fault_reaction_option_ = code;
  return true;
}

std::uint16_t Drive402::statusword() const noexcept {
  std::uint16_t sw = statusword_state_bits(state_);
  if (signals_.voltage_present) sw |= kSwVoltageEnabled;
  if (state_ == DriveState::kReadyToSwitchOn || state_ == DriveState::kSwitchedOn ||
      state_ == DriveState::kOperationEnabled) {
    sw |= kSwQuickStop;
  }
  if (signals_.warning) sw |= kSwWarning;
  sw |= kStatuswordRemote;
  const bool enabled = state_ == DriveState::kOperationEnabled;
  if ((enabled && signals_.target_reached) ||
      (state_ == DriveState::kQuickStopActive && quick_stop_done_)) {
    sw |= kSwTargetReached;
  }
  if (signals_.internal_limit) sw |= kSwInternalLimit;
  if (enabled && cyclic_mode(mode_display_)) sw |= kSwFollowsCommand;
  if (enabled && mode_display_ == kModePv && signals_.speed_zero) sw |= kSwFollowsCommand;
  return sw;
}

// ---- master side ----

MasterStep Drive402Master::next(std::uint16_t statusword, DriveGoal goal) noexcept {
  MasterStep m;
  m.state = decode_statusword(statusword);
  std::uint16_t cw = controlword::kDisableVoltage;
  if (!m.state) {
    reset_requested_ = false;
  } else {
    const DriveState s = *m.state;
    switch (s) {
      case DriveState::kNotReadyToSwitchOn:
      case DriveState::kQuickStopActive:
        cw = controlword::kDisableVoltage;
        break;
      case DriveState::kFaultReactionActive:
        cw = controlword::kDisableVoltage;
        m.fault = true;
        break;
      case DriveState::kFault:
        m.fault = true;
        // The reset is a rising edge of bit 7: only after a controlword with bit 7 low.
        if (reset_requested_ && (last_cw_ & controlword::kFaultReset) == 0) {
          cw = controlword::kFaultReset;
          reset_requested_ = false;
        } else {
          cw = controlword::kDisableVoltage;
        }
        break;
      case DriveState::kSwitchOnDisabled:
        cw = goal == DriveGoal::kSwitchOnDisabled ? controlword::kDisableVoltage
                                                  : controlword::kShutdown;
        m.reached = goal == DriveGoal::kSwitchOnDisabled;
        break;
      case DriveState::kReadyToSwitchOn:
        cw = goal == DriveGoal::kSwitchOnDisabled ? controlword::kDisableVoltage
                                                  : controlword::kSwitchOn;
        break;
      case DriveState::kSwitchedOn:
        cw = goal == DriveGoal::kOperationEnabled ? controlword::kEnableOperation
             : goal == DriveGoal::kSwitchedOn     ? controlword::kSwitchOn
                                                  : controlword::kDisableVoltage;
        m.reached = goal == DriveGoal::kSwitchedOn;
        break;
      case DriveState::kOperationEnabled:
        cw = goal == DriveGoal::kOperationEnabled ? controlword::kEnableOperation
             : goal == DriveGoal::kSwitchedOn     ? controlword::kDisableOperation
                                                  : controlword::kDisableVoltage;
        m.reached = goal == DriveGoal::kOperationEnabled;
        break;
    }
    if (!m.fault) reset_requested_ = false;  // only a drive in fault takes a reset
  }
  last_cw_ = cw;
  m.controlword = cw;
  return m;
}

}  // namespace wtsim::canopen
