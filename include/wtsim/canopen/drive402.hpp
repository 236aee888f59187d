#pragma once
// The CiA 402 drive profile's state machine ("power drive system", IEC 61800-7-201): the device
// side (Drive402) and a master-side helper (Drive402Master) that walks a drive to a goal.
//
// States, and the statusword 0x6041 (mask 0x4F or 0x6F):
//
//   Not ready to switch on   & 0x4F == 0x00     Quick stop active      & 0x6F == 0x07
//   Switch on disabled       & 0x4F == 0x40     Fault reaction active  & 0x4F == 0x0F
//   Ready to switch on       & 0x6F == 0x21     Fault                  & 0x4F == 0x08
//   Switched on              & 0x6F == 0x23
//   Operation enabled        & 0x6F == 0x27
//
// Controlword 0x6040 commands (bit 7 fault reset, 3 enable operation, 2 quick stop (active low),
// 1 enable voltage, 0 switch on):
//
//   Shutdown           cw & 0x87 == 0x06   transitions 2, 6, 8
//   Switch on          cw & 0x8F == 0x07   3            (the same bits as Disable operation: 5)
//   Enable operation   cw & 0x8F == 0x0F   4, 16; from Ready to switch on: 3 + 4
//   Disable voltage    cw & 0x82 == 0x00   7, 9, 10, 12
//   Quick stop         cw & 0x86 == 0x02   7, 10, 11
//   Fault reset        bit 7 rising 0 → 1  15           (bit 7 held high: nothing more)
//
// The transitions (CiA 402 numbers them 0..16):
//
//    0 power on / reset        → Not ready to switch on
//    1 Not ready (automatic: finish_initialisation()) → Switch on disabled
//    2 Switch on disabled  → Ready to switch on   shutdown
//    3 Ready to switch on  → Switched on          switch on
//    4 Switched on         → Operation enabled    enable operation
//    5 Operation enabled   → Switched on          disable operation
//    6 Switched on         → Ready to switch on   shutdown
//    7 Ready to switch on  → Switch on disabled   quick stop or disable voltage
//    8 Operation enabled   → Ready to switch on   shutdown
//    9 Operation enabled   → Switch on disabled   disable voltage
//   10 Switched on         → Switch on disabled   quick stop or disable voltage
//   11 Operation enabled   → Quick stop active    quick stop
//   12 Quick stop active   → Switch on disabled   disable voltage, or the quick stop finished
//                                                 with quick-stop option code 0..4
//   13 any but fault reaction active / fault → Fault reaction active   a fault occurs
//   14 Fault reaction active → Fault              the fault reaction finished
//   15 Fault               → Switch on disabled   fault reset
//   16 Quick stop active   → Operation enabled    enable operation, quick-stop option 5..8
//
// "Switch on + enable operation" (0x0F) in Ready to switch on: the standard's command table gives
// transitions 3 + 4 ("automatic transition to Operation enabled after executing the Switched on
// state's functionality"), so the drive goes on to Operation enabled in the same call and the
// step reports 3 then 4. A drive that stops in Switched on is not what the standard says; the
// master helper sends 0x07 then 0x0F anyway, which every drive takes.
//
// Simplifications, as the owner (the emulator) sees them through torque_mode():
// - Quick stop (0x605A): the owner ramps the torque to zero (kRampToZero) and calls
//   quick_stop_finished(); option 1..4 then go to Switch on disabled (12), option 5..8 stay in
//   Quick stop active (target reached, bit 10 set) until enable operation (16) or disable voltage
//   (12). Option 0 ("disable drive function") takes 11 and 12 in one call: torque off at once.
// - Fault reaction (0x605E): option 0 ("disable drive, motor free") takes 13 and 14 in one call;
//   option 1..4 ramp to zero (kRampToZero) until fault_reaction_finished() (14).
// - 0x603F holds the error code of the last fault (CiA 402: "the last error"), and is cleared to
//   0 by the fault reset (transition 15), as most drives do.
//
// Statusword bits other than the state: bit 4 voltage enabled (the owner's voltage_present), bit
// 5 quick stop (1 in Ready to switch on, Switched on, Operation enabled; 0 otherwise), bit 7
// warning (owner), bit 9 remote (always 1: the controlword is always processed), bit 10 target
// reached (owner, in Operation enabled; and the finished quick stop with option 5..8), bit 11
// internal limit active (owner), bit 12 in CSP/CSV/CST "drive follows the command value" (1 in
// Operation enabled), in profile velocity (3) "speed is 0" (owner's speed_zero, in Operation
// enabled). Bits 8, 13, 14, 15 are 0.
//
// Modes: 0x6060 is refused (the caller answers SDO abort 0x06090030) unless its bit in the
// supported modes 0x6502 (mode m ≥ 1 is bit m − 1: CSP 8 bit 7, CSV 9 bit 8, CST 10 bit 9) is set;
// 0 ("no mode change") is accepted and keeps the active mode; the display 0x6061 follows at once.
//
// Pure (no clock, no bus) and real-time safe after construction: the cyclic calls neither
// allocate nor throw.

#include <cstdint>
#include <optional>

namespace wtsim::canopen {

enum class DriveState : std::uint8_t {
  kNotReadyToSwitchOn,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
};
const char* to_string(DriveState s) noexcept;

// 0x60A9 for a velocity unit of 10^exponent min^-1 (CiA 402: prefix i8 in bits 24..31,
// numerator 0xB4 "revolution" in bits 16..23, denominator 0x47 "minute" in bits 8..15).
// Real-time safe.
constexpr std::uint32_t si_unit_velocity_rpm(std::int8_t exponent) noexcept {
  return std::uint32_t{static_cast<std::uint8_t>(exponent)} << 24 | 0x00B44700u;
}
// The inverse: the exponent e of a 0x60A9 that says 10^e min^-1 (-6..3); nullopt for any other
// unit (increments per second, a prefix beyond the range). Real-time safe.
constexpr std::optional<std::int8_t> si_unit_velocity_exponent(std::uint32_t si_unit) noexcept {
  const auto e = static_cast<std::int8_t>(static_cast<std::uint8_t>(si_unit >> 24));
  if ((si_unit & 0x00FFFFFFu) != 0x00B44700u || e < -6 || e > 3) return std::nullopt;
  return e;
}
// The exponent e of a velocity unit of 10^e min^-1, -6..3; nullopt when `rpm` is no such power
// of ten. Real-time safe.
std::optional<std::int8_t> velocity_unit_exponent(double rpm) noexcept;

// Statusword bit 9, remote: the drive follows the controlword (CiA 402 6041h).
inline constexpr std::uint16_t kStatuswordRemote = 1u << 9;

// Controlword values of the commands (bits 4..15 zero).
namespace controlword {
inline constexpr std::uint16_t kShutdown = 0x0006;
inline constexpr std::uint16_t kSwitchOn = 0x0007;
inline constexpr std::uint16_t kDisableOperation = 0x0007;
inline constexpr std::uint16_t kEnableOperation = 0x000F;
inline constexpr std::uint16_t kDisableVoltage = 0x0000;
inline constexpr std::uint16_t kQuickStop = 0x0002;
inline constexpr std::uint16_t kFaultReset = 0x0080;
}  // namespace controlword

enum class DriveCommand : std::uint8_t {
  kNone,  // bit 7 set: no state command (the fault reset is its rising edge, see Drive402)
  kShutdown,
  kSwitchOn,  // also "disable operation"
  kEnableOperation,
  kDisableVoltage,
  kQuickStop,
};
// Real-time safe. The command of a controlword, by the masks above.
DriveCommand decode_controlword(std::uint16_t cw) noexcept;

// Real-time safe. The state bits of the statusword for state s (the values of the table above).
std::uint16_t statusword_state_bits(DriveState s) noexcept;
// Real-time safe. The state a statusword reports; nullopt when it matches no row of the table.
std::optional<DriveState> decode_statusword(std::uint16_t sw) noexcept;

inline constexpr std::int8_t kModePv = 3;
inline constexpr std::int8_t kModeCsp = 8;
inline constexpr std::int8_t kModeCsv = 9;
inline constexpr std::int8_t kModeCst = 10;
// Real-time safe. The 0x6502 bit of mode m (1..16: bit m − 1); 0 for other values.
constexpr std::uint32_t supported_mode_bit(std::int8_t m) noexcept {
  return m >= 1 && m <= 16 ? (std::uint32_t{1} << (m - 1)) : 0u;
}

enum class TorqueMode : std::uint8_t {
  kOff,           // no torque: the power stage is off (motor free)
  kFollowTarget,  // Operation enabled: apply the target torque
  kRampToZero,    // quick stop or fault reaction: ramp the torque to zero, then hold zero
};

struct Drive402Config {
  std::uint32_t supported_modes = supported_mode_bit(kModeCst);  // 0x6502
  std::int8_t mode = kModeCst;                                   // 0x6060 at power on
  std::int16_t quick_stop_option = 2;      // 0x605A: 0..8 (2: quick stop ramp, then disabled)
  std::int16_t fault_reaction_option = 2;  // 0x605E: 0..4 (2: quick stop ramp)
};
// Setup: throws std::invalid_argument when no mode is supported, the power-on mode is neither 0
// nor supported, or an option code is outside the range above.
void validate(const Drive402Config& c);

// What the owner sets and the statusword reports (bits 4, 7, 10, 11).
struct DriveSignals {
  bool voltage_present = true;
  bool warning = false;
  bool target_reached = false;
  bool internal_limit = false;
  bool speed_zero = false;  // profile velocity (mode 3): statusword bit 12 "speed is 0"
};

// The result of one input.
struct DriveStep {
  std::int8_t transition = -1;  // the CiA 402 transition taken, 0..16; -1: none
  std::int8_t follow_on = -1;   // a second one taken in the same call (4 after 3, 12 after 11,
                                // 14 after 13); -1: none
  DriveState state = DriveState::kNotReadyToSwitchOn;
  std::uint16_t statusword = 0;
};

class Drive402 {
 public:
  // Setup: validate(c) (throws). The drive is in Not ready to switch on (transition 0).
  explicit Drive402(const Drive402Config& c = {});

  // Real-time safe. Transition 1: initialisation is done (Not ready → Switch on disabled).
  DriveStep finish_initialisation() noexcept;
  // Real-time safe. The controlword 0x6040 was written (SDO or RPDO), each time it is.
  DriveStep on_controlword(std::uint16_t cw) noexcept;
  // Real-time safe. A fault occurred (transition 13 unless already in fault reaction / fault;
  // there only 0x603F takes the new code).
  DriveStep on_fault(std::uint16_t error_code) noexcept;
  // Real-time safe. The owner's fault reaction ramp is done (14).
  DriveStep fault_reaction_finished() noexcept;
  // Real-time safe. The owner's quick stop ramp is done (12 for option 0..4).
  DriveStep quick_stop_finished() noexcept;
  // Real-time safe. Power on again / NMT reset node: every value back to the configuration's,
  // Not ready to switch on (transition 0).
  DriveStep reset() noexcept;

  // Real-time safe. 0x6060 written: false (refused, nothing changed) unless 0 or supported.
  bool set_mode(std::int8_t mode) noexcept;
  // Real-time safe. 0x605A / 0x605E written: false (refused) outside 0..8 / 0..4.
  bool set_quick_stop_option(std::int16_t code) noexcept;
  bool set_fault_reaction_option(std::int16_t code) noexcept;
  // Real-time safe.
  void set_signals(const DriveSignals& s) noexcept { signals_ = s; }

  DriveState state() const noexcept { return state_; }
  // Real-time safe. 0x6041.
  std::uint16_t statusword() const noexcept;
  // Real-time safe. Torque may act only in Operation enabled.
  bool torque_allowed() const noexcept { return state_ == DriveState::kOperationEnabled; }
  // Real-time safe. What the power stage does now (see the simplifications above).
  TorqueMode torque_mode() const noexcept {
    switch (state_) {
      case DriveState::kOperationEnabled:
        return TorqueMode::kFollowTarget;
      case DriveState::kQuickStopActive:
      case DriveState::kFaultReactionActive:
        return TorqueMode::kRampToZero;
      default:
        return TorqueMode::kOff;
    }
  }
  std::uint16_t error_code() const noexcept { return error_code_; }                   // 0x603F
  std::int8_t mode() const noexcept { return mode_; }                                 // 0x6060
  std::int8_t mode_display() const noexcept { return mode_display_; }                 // 0x6061
  std::uint32_t supported_modes() const noexcept { return config_.supported_modes; }  // 0x6502
  std::int16_t quick_stop_option() const noexcept { return quick_stop_option_; }
  std::int16_t fault_reaction_option() const noexcept { return fault_reaction_option_; }

 private:
  DriveStep step(std::int8_t transition, std::int8_t follow_on = -1) const noexcept;
  DriveStep enter_fault_reaction(std::uint16_t error_code) noexcept;

  Drive402Config config_;
  DriveState state_ = DriveState::kNotReadyToSwitchOn;
  std::uint16_t last_cw_ = 0;
  std::uint16_t error_code_ = 0;
  std::int8_t mode_ = 0;
  std::int8_t mode_display_ = 0;
  std::int16_t quick_stop_option_ = 2;
  std::int16_t fault_reaction_option_ = 2;
  bool quick_stop_done_ = false;
  DriveSignals signals_;
};

// Where the master wants the drive.
enum class DriveGoal : std::uint8_t {
  kOperationEnabled,
  kSwitchedOn,  // the clean stop: switched on, operation disabled (no torque, power stage ready)
  kSwitchOnDisabled,
};

struct MasterStep {
  std::uint16_t controlword = controlword::kDisableVoltage;  // to send next
  bool reached = false;  // the drive is in the goal state (keep sending this controlword)
  bool fault = false;    // Fault reaction active or Fault: only a fault reset leads out
  std::optional<DriveState> state;  // decoded from the statusword; nullopt: no valid pattern
};

// The master side: from the drive's statusword and the goal, the next controlword. The path is
// the standard one, one transition per step: up 0x06 → 0x07 → 0x0F; Operation enabled → Switched
// on by 0x07 (5); to Switch on disabled by 0x00 (7, 9, 10); Quick stop active leaves by 0x00
// (12) and climbs again. Not ready to switch on, an unknown statusword, Fault reaction active and
// Fault get 0x00. A fault is never reset by the helper on its own: the caller asks for it.
class Drive402Master {
 public:
  // Real-time safe.
  MasterStep next(std::uint16_t statusword, DriveGoal goal) noexcept;
  // Real-time safe. Asks for one fault reset: the next controlword sent while the drive is in
  // Fault is 0x0080 (the rising edge of bit 7; the controlword before it had bit 7 low), and the
  // one after it drops bit 7 again. A request while the drive is not in Fault reaction active or
  // Fault is dropped.
  void request_fault_reset() noexcept { reset_requested_ = true; }
  bool fault_reset_pending() const noexcept { return reset_requested_; }

 private:
  bool reset_requested_ = false;
  std::uint16_t last_cw_ = controlword::kDisableVoltage;
};

}  // namespace wtsim::canopen
