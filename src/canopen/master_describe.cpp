// canopen::Master: the names of its phases, steps, errors and events, and describe(): an error in
// words (setup / not real-time: it allocates).

#include <cstdio>
#include <string>

#include "wtsim/canopen/hex.hpp"
#include "wtsim/canopen/master.hpp"

namespace wtsim::canopen {

const char* to_string(MasterPhase p) noexcept {
  switch (p) {
    case MasterPhase::kIdle:
      return "idle";
    case MasterPhase::kWaitBootUp:
      return "waiting for boot-up";
    case MasterPhase::kConfiguring:
      return "configuring";
    case MasterPhase::kEnabling:
      return "enabling";
    case MasterPhase::kSpinningUp:
      return "spinning up";
    case MasterPhase::kReady:
      return "ready";
    case MasterPhase::kStopping:
      return "stopping";
    case MasterPhase::kStopped:
      return "stopped";
    case MasterPhase::kFailed:
      return "failed";
  }
  return "?";
}

const char* to_string(StartupStep s) noexcept {
  switch (s) {
    case StartupStep::kNone:
      return "-";
    case StartupStep::kBootUp:
      return "boot-up";
    case StartupStep::kDeviceType:
      return "device type";
    case StartupStep::kIdentity:
      return "identity";
    case StartupStep::kRatedTorque:
      return "rated torque";
    case StartupStep::kVelocityUnit:
      return "velocity unit";
    case StartupStep::kConfigure:
      return "configure";
    case StartupStep::kEnable:
      return "enable (CiA 402)";
    case StartupStep::kSupportedModes:
      return "supported drive modes";
    case StartupStep::kSpinUp:
      return "spin-up";
    case StartupStep::kStop:
      return "stop (CiA 402)";
  }
  return "?";
}

const char* to_string(MasterErrorKind k) noexcept {
  switch (k) {
    case MasterErrorKind::kNone:
      return "none";
    case MasterErrorKind::kBootUpTimeout:
      return "boot-up timeout";
    case MasterErrorKind::kSdoAbort:
      return "SDO abort";
    case MasterErrorKind::kSdoTimeout:
      return "SDO timeout";
    case MasterErrorKind::kSdoLength:
      return "SDO length";
    case MasterErrorKind::kWrongValue:
      return "wrong value";
    case MasterErrorKind::kUnexpectedBootUp:
      return "unexpected boot-up";
    case MasterErrorKind::kHeartbeatLost:
      return "heartbeat lost";
    case MasterErrorKind::kLeftOperational:
      return "left operational";
    case MasterErrorKind::kNoTpdo:
      return "no TPDO";
    case MasterErrorKind::kStateTimeout:
      return "state timeout";
    case MasterErrorKind::kDriveFault:
      return "drive fault";
    case MasterErrorKind::kNoSpeedMode:
      return "no speed mode";
    case MasterErrorKind::kSpeedTimeout:
      return "speed timeout";
    case MasterErrorKind::kLeftOperationEnabled:
      return "left operation enabled";
  }
  return "?";
}

const char* to_string(MasterEventKind k) noexcept {
  switch (k) {
    case MasterEventKind::kHeartbeatLost:
      return "heartbeat lost";
    case MasterEventKind::kHeartbeatBack:
      return "heartbeat back";
    case MasterEventKind::kLeftOperational:
      return "left operational";
    case MasterEventKind::kUnexpectedNmtState:
      return "unexpected NMT state";
    case MasterEventKind::kBootUp:
      return "boot-up";
    case MasterEventKind::kEmcy:
      return "EMCY";
    case MasterEventKind::kFault:
      return "fault";
    case MasterEventKind::kFaultCleared:
      return "fault cleared";
    case MasterEventKind::kLeftOperationEnabled:
      return "left operation enabled";
  }
  return "?";
}

namespace {

std::string object(std::uint16_t index, std::uint8_t sub) {
  char b[16];
  std::snprintf(b, sizeof b, "%04X:%02X", static_cast<unsigned>(index), static_cast<unsigned>(sub));
  return b;
}

std::string radps(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f rad/s", v);
  return b;
}

std::string ms(std::int64_t ns) {
  return std::to_string(ns / 1'000'000) + " ms";
}

}  // namespace

std::string describe(const MasterError& e) {
  if (!e) return "no error";
  std::string s = "node " + std::to_string(e.node) + ": " + to_string(e.step) + ": ";
  const std::string sdo = std::string("SDO ") + (e.upload ? "upload " : "download ") +
                          object(e.index, e.subindex) +
                          (e.upload ? std::string() : " = " + std::to_string(e.expected));
  const std::string state =
      e.has_state ? std::string(to_string(e.state)) : std::string("no valid CiA 402 state");
  switch (e.kind) {
    case MasterErrorKind::kNone:
      break;
    case MasterErrorKind::kBootUpTimeout:
      s += "no boot-up (" + hex(0x700u + e.node, 3) + " [00]) within " + ms(e.timeout_ns) +
           " of the NMT reset communication";
      break;
    case MasterErrorKind::kSdoAbort:
      s += sdo + (e.aborted_by_master ? " aborted by the master: " : " aborted by the drive: ") +
           hex(e.abort_code, 8) + " (" + e.abort_text() + ")";
      break;
    case MasterErrorKind::kSdoTimeout:
      s += sdo + ": no answer within " + ms(e.timeout_ns) + " (abort " + hex(e.abort_code, 8) +
           " sent)";
      break;
    case MasterErrorKind::kSdoLength:
      s += sdo + ": the drive answered " + std::to_string(e.found) + " bytes, expected " +
           std::to_string(e.expected);
      break;
    case MasterErrorKind::kWrongValue:
      s += object(e.index, e.subindex) + " is " + hex(e.found, 8);
      if (e.step == StartupStep::kDeviceType) {
        s += " (profile " + std::to_string(e.found & 0xFFFFu) + "), expected profile " +
             std::to_string(e.expected) + " in the low 16 bits";
      } else if (e.step == StartupStep::kVelocityUnit) {
        s += ", expected " + hex(e.expected, 8) +
             " (the drive file's velocity_unit_rpm as 10^e min^-1: prefix e in bits 24..31)";
      } else if (e.step == StartupStep::kRatedTorque) {
        s += " (" + std::to_string(e.found) + " mN m), expected " + std::to_string(e.expected) +
             " mN m (the drive file's rated_torque_nm)";
      } else {
        s += ", expected " + hex(e.expected, 8);
      }
      break;
    case MasterErrorKind::kUnexpectedBootUp:
      s += "the node reset (boot-up " + hex(0x700u + e.node, 3) + " [00]) during start-up";
      break;
    case MasterErrorKind::kHeartbeatLost:
      s += "heartbeat lost (no " + hex(0x700u + e.node, 3) + " within " + ms(e.timeout_ns) + ")";
      break;
    case MasterErrorKind::kLeftOperational:
      s += "the node left NMT operational";
      break;
    case MasterErrorKind::kNoTpdo:
      s +=
          "no TPDO1 (" + hex(0x180u + e.node, 3) + ") within " + ms(e.timeout_ns) + " of NMT start";
      break;
    case MasterErrorKind::kStateTimeout:
      s += "6041:00 statusword " + hex(e.statusword, 4) + " (" + state + ") for " +
           ms(e.timeout_ns) + ", controlword " + hex(e.controlword, 4) + " sent";
      break;
    case MasterErrorKind::kDriveFault:
      s += "6041:00 statusword " + hex(e.statusword, 4) + " (" + state + "), last EMCY " +
           hex(e.last_emcy, 4) + "; clear it with a fault reset (--reset-drive-fault)";
      break;
    case MasterErrorKind::kNoSpeedMode:
      s += "6502:00 supported drive modes " + hex(e.found, 8) +
           " has neither CSV (bit 8) nor PV (bit 2), and the shaft at " + radps(e.speed_radps) +
           " is not within +/-" + radps(e.tolerance_radps) + " of the start speed " +
           radps(e.target_radps) + "; the drive is left disabled";
      break;
    case MasterErrorKind::kSpeedTimeout:
      s += "606C:00 at " + radps(e.speed_radps) + ", not within +/-" + radps(e.tolerance_radps) +
           " of " + radps(e.target_radps) + " within " + ms(e.timeout_ns) +
           " (1.5 x the speed step over the ramp, the hold and the margin); the drive is left "
           "disabled";
      break;
    case MasterErrorKind::kLeftOperationEnabled:
      s += "6041:00 statusword " + hex(e.statusword, 4) + " (" + state +
           "): the drive left Operation enabled; the drive is left disabled";
      break;
  }
  return s;
}

}  // namespace wtsim::canopen
