#include "wtsim/canopen/master.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace wtsim::canopen {

namespace {

constexpr std::uint16_t kSwFault = 0x0008;  // statusword bit 3

constexpr std::uint16_t entry_index(std::uint32_t e) {
  return static_cast<std::uint16_t>(e >> 16);
}
constexpr std::uint8_t entry_bits(std::uint32_t e) {
  return static_cast<std::uint8_t>(e);
}

// Common checks of a mapping: 1..8 entries of whole bytes, at most 64 bits in all.
const char* mapping_shape_problem(std::span<const std::uint32_t> entries) noexcept {
  if (entries.empty() || entries.size() > kPdoMaxEntries) return "1 to 8 entries";
  unsigned bits = 0;
  for (const std::uint32_t e : entries) {
    if (entry_bits(e) == 0 || entry_bits(e) % 8 != 0) return "entries of whole bytes";
    bits += entry_bits(e);
  }
  if (bits > 64) return "at most 64 bits in all";
  return nullptr;
}

int count_of(std::span<const std::uint32_t> entries, std::uint32_t wanted) noexcept {
  return static_cast<int>(std::count(entries.begin(), entries.end(), wanted));
}

int count_index(std::span<const std::uint32_t> entries, std::uint16_t index) noexcept {
  int n = 0;
  for (const std::uint32_t e : entries) n += entry_index(e) == index ? 1 : 0;
  return n;
}

bool in_list(std::span<const std::uint32_t> entries, std::uint32_t wanted) noexcept {
  return count_of(entries, wanted) > 0;
}

std::uint16_t le16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}

constexpr double kRpmToRadps = 2.0 * std::numbers::pi / 60.0;

}  // namespace

const char* rpdo1_mapping_problem(std::span<const std::uint32_t> entries) noexcept {
  if (const char* p = mapping_shape_problem(entries)) return p;
  if (count_of(entries, pdo_map_entry(0x6040, 0, 16)) != 1 ||
      count_of(entries, pdo_map_entry(0x6071, 0, 16)) != 1 || entries.size() != 2) {
    return "exactly 0x6040:00/16 (controlword) and 0x6071:00/16 (target torque)";
  }
  return nullptr;
}

const char* tpdo1_mapping_problem(std::span<const std::uint32_t> entries) noexcept {
  if (const char* p = mapping_shape_problem(entries)) return p;
  if (count_of(entries, pdo_map_entry(0x6041, 0, 16)) != 1 || count_index(entries, 0x6041) != 1)
    return "0x6041:00/16 (statusword) once";
  if (count_of(entries, pdo_map_entry(0x606C, 0, 32)) != 1 || count_index(entries, 0x606C) != 1)
    return "0x606C:00/32 (velocity actual value) once";
  if (count_index(entries, 0x6077) > 1 ||
      (count_index(entries, 0x6077) == 1 && !in_list(entries, pdo_map_entry(0x6077, 0, 16))))
    return "0x6077:00/16 (torque actual value) at most once";
  return nullptr;
}

// ---- units ----

DriveUnits::Permille DriveUnits::torque_permille(double torque_nm) const noexcept {
  Permille p;
  const double v = 1000.0 * torque_nm / rated_torque_nm;
  if (!std::isfinite(v)) {
    p.clamped = true;
    return p;
  }
  const double lim = max_torque_permille;
  const double r = std::round(v);
  if (r > lim || r < -lim) p.clamped = true;
  p.value = static_cast<std::int16_t>(std::clamp(r, -lim, lim));
  return p;
}

double DriveUnits::torque_nm(std::int32_t permille) const noexcept {
  return permille * rated_torque_nm / 1000.0;
}

double DriveUnits::velocity_radps(std::int32_t raw) const noexcept {
  return raw * velocity_unit_rpm * kRpmToRadps;
}

std::int32_t DriveUnits::velocity_raw(double radps) const noexcept {
  const double v = std::round(radps / (velocity_unit_rpm * kRpmToRadps));
  if (!std::isfinite(v)) return 0;
  return static_cast<std::int32_t>(std::clamp(v, -2147483648.0, 2147483647.0));
}

std::uint32_t DriveUnits::rated_torque_mnm() const noexcept {
  return static_cast<std::uint32_t>(std::llround(rated_torque_nm * 1000.0));
}

// ---- validation ----

namespace {
// 0x60A9 for the unit; 0 when it is no power of ten.
std::uint32_t velocity_unit_object(double rpm) {
  const std::optional<std::int8_t> e = velocity_unit_exponent(rpm);
  return e ? si_unit_velocity_rpm(*e) : 0u;
}
}  // namespace

void validate(const NodePlan& p) {
  auto need = [&](bool ok, const std::string& what) {
    if (!ok) {
      throw std::invalid_argument("CANopen node " + std::to_string(p.node_id) + ": " + what);
    }
  };
  need(p.node_id >= 1 && p.node_id <= 127, "node id outside 1..127");
  need(std::isfinite(p.units.rated_torque_nm) && p.units.rated_torque_nm > 0.0 &&
           p.units.rated_torque_nm < 4.0e6,
       "rated torque must be in (0, 4e6) N m");
  need(p.units.max_torque_permille >= 1, "max torque must be 1..32767 per thousand");
  need(std::isfinite(p.units.velocity_unit_rpm) && p.units.velocity_unit_rpm > 0.0,
       "velocity unit must be > 0 min^-1");
  need(!p.verify_velocity_unit || velocity_unit_object(p.units.velocity_unit_rpm) != 0,
       "verify_velocity_unit needs a velocity unit that is a power of ten, 1e-6 to 1e3 min^-1");
  need(p.heartbeat_consumer_ms == 0 ||
           (p.heartbeat_producer_ms > 0 && p.heartbeat_consumer_ms > p.heartbeat_producer_ms),
       "heartbeat consumer time must be 0 (off) or above the producer time (and the producer on)");
  need(p.timeouts.boot_up_ns > 0 && p.timeouts.sdo_ns > 0 && p.timeouts.state_step_ns > 0,
       "timeouts must be positive");
  need(p.sdo_writes.size() <= kMaxSdoWrites,
       "at most " + std::to_string(kMaxSdoWrites) + " SDO writes");
  for (const SdoWrite& w : p.sdo_writes) {
    need(w.size >= 1 && w.size <= 4, "SDO write size must be 1..4 bytes");
    need(w.size == 4 || (w.value >> (8 * w.size)) == 0, "SDO write value does not fit its size");
  }
  if (p.pdo_mapping.configure) {
    need(p.commanded || in_list(p.pdo_mapping.tpdo1, pdo_map_entry(0x6077, 0, 16)),
         "a monitored node's TPDO1 mapping needs 0x6077:00/16 (torque actual value)");
    if (const char* why = rpdo1_mapping_problem(p.pdo_mapping.rpdo1))
      need(false, std::string("RPDO1 mapping needs ") + why);
    if (const char* why = tpdo1_mapping_problem(p.pdo_mapping.tpdo1))
      need(false, std::string("TPDO1 mapping needs ") + why);
  }
}

void validate(const MasterConfig& c) {
  if (c.nodes.empty() || c.nodes.size() > kMasterMaxNodes)
    throw std::invalid_argument("CANopen master: 1 to " + std::to_string(kMasterMaxNodes) +
                                " nodes");
  if (c.node_id < 1 || c.node_id > 127)
    throw std::invalid_argument("CANopen master: its node id outside 1..127");
  if (c.sync_counter_overflow == 1 || c.sync_counter_overflow > 240)
    throw std::invalid_argument("CANopen master: SYNC counter overflow must be 0 or 2..240");
  if (c.stop_zero_torque_cycles < 0 || c.stop_zero_torque_cycles > 100)
    throw std::invalid_argument("CANopen master: stop_zero_torque_cycles must be 0..100");
  for (std::size_t i = 0; i < c.nodes.size(); ++i) {
    validate(c.nodes[i]);
    if (c.nodes[i].node_id == c.node_id)
      throw std::invalid_argument("CANopen master: node id " + std::to_string(c.node_id) +
                                  " is the master's own");
    for (std::size_t j = 0; j < i; ++j) {
      if (c.nodes[j].node_id == c.nodes[i].node_id)
        throw std::invalid_argument("CANopen master: node id " +
                                    std::to_string(c.nodes[i].node_id) + " given twice");
    }
  }
  if (std::none_of(c.nodes.begin(), c.nodes.end(), [](const NodePlan& p) { return p.commanded; }))
    throw std::invalid_argument("CANopen master: no commanded node (every node is monitored)");
  const SpeedPhasesConfig& v = c.speed;
  if (v.spin_up || v.ramp_stop) {
    auto need = [](bool ok, const char* what) {
      if (!ok) throw std::invalid_argument(std::string("CANopen master: speed phases: ") + what);
    };
    need(v.node < c.nodes.size() && c.nodes[v.node].commanded,
         "the node must be one of the nodes, and commanded");
    need(std::isfinite(v.target_radps), "the target speed must be finite");
    need(std::isfinite(v.accel_radps2) && v.accel_radps2 > 0.0, "accel_radps2 must be > 0");
    need(std::isfinite(v.decel_radps2) && v.decel_radps2 > 0.0, "decel_radps2 must be > 0");
    need(std::isfinite(v.tolerance_radps) && v.tolerance_radps > 0.0,
         "tolerance_radps must be > 0");
    need(v.hold_ns >= 0 && v.margin_ns >= 0, "hold and margin must be >= 0");
  }
}

// ---- names ----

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

std::string hex(std::uint32_t v, int digits) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%0*X", digits, static_cast<unsigned>(v));
  return b;
}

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

// ---- the master ----

Master::Node::Node(const NodePlan& p, bool speed_node)
    : plan(p), sdo(SdoClient::Config{p.node_id, p.timeouts.sdo_ns, 16}) {
  status.node_id = p.node_id;
  auto upload = [&](StartupStep step, std::uint16_t index, std::uint8_t sub, std::uint32_t v,
                    SdoOp::Check check) {
    SdoOp o;
    o.upload = true;
    o.step = step;
    o.index = index;
    o.subindex = sub;
    o.size = 4;
    o.value = v;
    o.check = check;
    ops.push_back(o);
  };
  auto download = [&](std::uint16_t index, std::uint8_t sub, std::uint8_t size, std::uint32_t v) {
    SdoOp o;
    o.step = StartupStep::kConfigure;
    o.index = index;
    o.subindex = sub;
    o.size = size;
    o.value = v;
    ops.push_back(o);
  };
  upload(StartupStep::kDeviceType, 0x1000, 0, p.device_profile, SdoOp::Check::kLow16);
  if (p.identity) {
    upload(StartupStep::kIdentity, 0x1018, 1, p.identity->vendor_id, SdoOp::Check::kEqual);
    upload(StartupStep::kIdentity, 0x1018, 2, p.identity->product_code, SdoOp::Check::kEqual);
  }
  if (p.verify_rated_torque) {
    upload(StartupStep::kRatedTorque, 0x6076, 0, p.units.rated_torque_mnm(), SdoOp::Check::kEqual);
  }
  if (p.verify_velocity_unit) {
    upload(StartupStep::kVelocityUnit, 0x60A9, 0, velocity_unit_object(p.units.velocity_unit_rpm),
           SdoOp::Check::kEqual);
  }
  if (p.commanded) download(0x6060, 0, 1, static_cast<std::uint8_t>(kModeCst));  // else: its own
  const std::span<const std::uint32_t> rmap =
      p.pdo_mapping.configure ? std::span<const std::uint32_t>(p.pdo_mapping.rpdo1)
                              : std::span<const std::uint32_t>(kDefaultRpdo1Mapping);
  const std::span<const std::uint32_t> tmap =
      p.pdo_mapping.configure ? std::span<const std::uint32_t>(p.pdo_mapping.tpdo1)
                              : std::span<const std::uint32_t>(kDefaultTpdo1Mapping);
  if (p.pdo_mapping.configure) {
    // CiA 301 §7.5.2.36: not valid, (transmission type), sub0 = 0, entries, sub0 = n, valid.
    auto remap = [&](std::uint16_t comm, std::uint16_t map, std::uint32_t cob,
                     std::span<const std::uint32_t> entries) {
      download(comm, 1, 4, cob | kPdoNotValid);
      download(comm, 2, 1, 1);
      download(map, 0, 1, 0);
      for (std::size_t k = 0; k < entries.size(); ++k)
        download(map, static_cast<std::uint8_t>(k + 1), 4, entries[k]);
      download(map, 0, 1, static_cast<std::uint8_t>(entries.size()));
      download(comm, 1, 4, cob);
    };
    remap(0x1400, 0x1600, 0x200u + p.node_id, rmap);
    remap(0x1800, 0x1A00, 0x180u + p.node_id, tmap);
  }
  download(0x1017, 0, 2, p.heartbeat_producer_ms);
  for (const SdoWrite& w : p.sdo_writes) download(w.index, w.subindex, w.size, w.value);
  if (speed_node) {
    // The speed phases: the drive's modes, and for CSV the target velocity in RPDO2 (after the
    // drive file's writes: a default layout that leaves RPDO2 not valid is the master's to set).
    upload(StartupStep::kSupportedModes, 0x6502, 0, 0, SdoOp::Check::kNone);
    ops.back().keep_modes = true;
    const std::size_t first = ops.size();
    const std::uint32_t cob = 0x300u + p.node_id;
    download(0x1401, 1, 4, cob | kPdoNotValid);
    download(0x1401, 2, 1, 1);
    download(0x1601, 0, 1, 0);
    download(0x1601, 1, 4, pdo_map_entry(0x60FF, 0, 32));
    download(0x1601, 0, 1, 1);
    download(0x1401, 1, 4, cob);
    for (std::size_t k = first; k < ops.size(); ++k) ops[k].csv_only = true;
  }

  std::uint8_t off = 0;
  for (const std::uint32_t e : rmap) {
    if (entry_index(e) == 0x6040) rpdo.controlword = static_cast<std::int8_t>(off);
    if (entry_index(e) == 0x6071) rpdo.target = static_cast<std::int8_t>(off);
    off = static_cast<std::uint8_t>(off + entry_bits(e) / 8);
  }
  rpdo.length = off;
  off = 0;
  for (const std::uint32_t e : tmap) {
    if (entry_index(e) == 0x6041) tpdo.statusword = static_cast<std::int8_t>(off);
    if (entry_index(e) == 0x606C) tpdo.velocity = static_cast<std::int8_t>(off);
    if (entry_index(e) == 0x6077) tpdo.torque = static_cast<std::int8_t>(off);
    off = static_cast<std::uint8_t>(off + entry_bits(e) / 8);
  }
  tpdo.length = off;
  feedback.has_torque = tpdo.torque >= 0;
}

namespace {
const MasterConfig& validated(const MasterConfig& c) {
  validate(c);
  return c;
}
}  // namespace

Master::Master(const MasterConfig& c)
    : config_(validated(c)), producer_(c.node_id), sync_(c.sync_counter_overflow) {
  nodes_.reserve(c.nodes.size());
  const bool speed = c.speed.spin_up || c.speed.ramp_stop;
  for (std::size_t i = 0; i < c.nodes.size(); ++i)
    nodes_.emplace_back(c.nodes[i], speed && i == c.speed.node);
}

int Master::index_of(std::uint8_t id) const noexcept {
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (nodes_[i].plan.node_id == id) return static_cast<int>(i);
  }
  return -1;
}

void Master::push(const can::Frame& f) noexcept {
  if (frame_count_ == frames_.size()) {
    ++frames_dropped_;
    return;
  }
  frames_[(frame_head_ + frame_count_) % frames_.size()] = f;
  ++frame_count_;
}

bool Master::pop_frame(can::Frame& out) noexcept {
  if (frame_count_ == 0) return false;
  out = frames_[frame_head_];
  frame_head_ = (frame_head_ + 1) % frames_.size();
  --frame_count_;
  return true;
}

void Master::event(const MasterEvent& e) noexcept {
  if (event_count_ == events_.size()) {  // overwrite the oldest
    event_head_ = (event_head_ + 1) % events_.size();
    --event_count_;
    ++events_dropped_;
  }
  events_[(event_head_ + event_count_) % events_.size()] = e;
  ++event_count_;
}

bool Master::pop_event(MasterEvent& out) noexcept {
  if (event_count_ == 0) return false;
  out = events_[event_head_];
  event_head_ = (event_head_ + 1) % events_.size();
  --event_count_;
  return true;
}

MasterError Master::node_error(const Node& n, MasterErrorKind k, StartupStep s) const noexcept {
  MasterError e;
  e.kind = k;
  e.node = n.plan.node_id;
  e.step = s;
  e.statusword = n.status.statusword;
  e.controlword = n.status.controlword;
  e.has_state = n.status.drive_state.has_value();
  if (e.has_state) e.state = *n.status.drive_state;
  e.last_emcy = n.status.last_emcy.error_code;
  return e;
}

MasterError Master::sdo_error(const Node& n, const SdoOp& o, MasterErrorKind k) const noexcept {
  MasterError e = node_error(n, k, o.step);
  e.index = o.index;
  e.subindex = o.subindex;
  e.upload = o.upload;
  if (!o.upload) e.expected = o.value;  // the value written
  return e;
}

void Master::fail(MasterError e) noexcept {
  if (phase_ == MasterPhase::kFailed) return;
  if (!error_) error_ = e;  // the first error is the one kept (a stop after a failure may fail)
  // An SDO transfer in progress (another node's) is aborted.
  for (Node& n : nodes_) {
    can::Frame abort;
    if (n.sdo.abort(abort_code::kGeneral, abort)) push(abort);
  }
  phase_ = MasterPhase::kFailed;
}

bool Master::cycling() const noexcept {
  switch (phase_) {
    case MasterPhase::kEnabling:
    case MasterPhase::kSpinningUp:
    case MasterPhase::kReady:
    case MasterPhase::kStopping:
      return true;
    case MasterPhase::kFailed:
      return started_;
    default:
      return false;
  }
}

void Master::start(std::int64_t now_ns) noexcept {
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    Node& n = nodes_[i];
    can::Frame abort;
    if (n.sdo.abort(abort_code::kGeneral, abort)) push(abort);
    n.walker = Drive402Master{};
    n.op = 0;
    n.booted = false;
    n.reached = false;
    n.reset_sent = false;
    n.zero_cycles_left = 0;
    n.last_state.reset();
    n.state_since_ns = now_ns;
    n.status = NodeStatus{};
    n.status.node_id = n.plan.node_id;
    const bool has_torque = n.feedback.has_torque;
    n.feedback = NodeFeedback{};
    n.feedback.has_torque = has_torque;
    consumer_.set_entry(static_cast<std::uint8_t>(i + 1), 0);  // watched once configured
    consumer_.expect_any(n.plan.node_id);
  }
  error_ = MasterError{};
  supported_modes_ = 0;
  speed_step_ = SpeedStep::kIdle;
  seq_active_ = false;
  seq_pending_ = false;
  speed_report_ = SpeedReport{};
  started_ = false;
  cycle_begun_ = false;
  config_node_ = 0;
  reset_ns_ = now_ns;
  sync_.reset();
  phase_ = MasterPhase::kWaitBootUp;
  if (config_.broadcast_reset) {
    push(*encode_nmt(NmtCommand::kResetCommunication, 0));
  } else {
    for (const Node& n : nodes_) push(*encode_nmt(NmtCommand::kResetCommunication, n.plan.node_id));
  }
  producer_.set_period_ms(config_.heartbeat_ms, now_ns);
  supervise(now_ns);
}

// ---- start-up: SDO ----

bool Master::start_transfer(Node& n, const SdoOp& o, std::int64_t now_ns) noexcept {
  can::Frame req;
  bool ok = false;
  if (o.upload) {
    ok = n.sdo.start_upload(o.index, o.subindex, now_ns, req);
  } else {
    std::uint8_t b[4];
    store_le_value(o.value, b);
    ok = n.sdo.start_download(o.index, o.subindex, std::span<const std::uint8_t>(b, o.size), now_ns,
                              req);
  }
  if (ok) push(req);
  return ok;
}

void Master::start_op(std::int64_t now_ns) noexcept {
  Node& n = nodes_[config_node_];
  start_transfer(n, n.ops[n.op], now_ns);
}

namespace {
// An upload's value of 1, 2 or 4 bytes (sign-extended when `sign`), as u32.
bool upload_value(const SdoClient& sdo, std::uint8_t size, std::uint32_t& v) noexcept {
  if (size == 1) {
    std::uint8_t b = 0;
    if (!sdo.value(b)) return false;
    v = b;
    return true;
  }
  if (size == 2) {
    std::uint16_t w = 0;
    if (!sdo.value(w)) return false;
    v = w;
    return true;
  }
  return sdo.value(v);
}
}  // namespace

bool Master::take_answer(Node& n, const SdoOp& o, const can::Frame& f, std::int64_t now_ns,
                         std::uint32_t& value) noexcept {
  can::Frame next;
  const bool send = n.sdo.on_frame(f, now_ns, next);
  if (send) push(next);
  switch (n.sdo.state()) {
    case SdoClient::State::kDone: {
      if (!o.upload) return true;
      if (!upload_value(n.sdo, o.size, value)) {
        MasterError e = sdo_error(n, o, MasterErrorKind::kSdoLength);
        e.expected = o.size;
        e.found = static_cast<std::uint32_t>(n.sdo.data().size());
        fail(e);
        return false;
      }
      const bool ok = o.check == SdoOp::Check::kLow16   ? (value & 0xFFFFu) == o.value
                      : o.check == SdoOp::Check::kEqual ? value == o.value
                                                        : true;
      if (!ok) {
        MasterError e = sdo_error(n, o, MasterErrorKind::kWrongValue);
        e.expected = o.value;
        e.found = value;
        fail(e);
      }
      return ok;
    }
    case SdoClient::State::kAborted: {
      MasterError e = sdo_error(n, o, MasterErrorKind::kSdoAbort);
      e.abort_code = n.sdo.abort_code();
      e.aborted_by_master = send;
      fail(e);
      return false;
    }
    default:
      return false;
  }
}

void Master::op_done(std::uint32_t value, std::int64_t now_ns) noexcept {
  Node& n = nodes_[config_node_];
  if (n.ops[n.op].keep_modes) supported_modes_ = value;
  const bool csv = (supported_modes_ & supported_mode_bit(kModeCsv)) != 0;
  while (++n.op < n.ops.size() && n.ops[n.op].csv_only && !csv) {
  }
  if (n.op < n.ops.size()) {
    start_op(now_ns);
    return;
  }
  // This node is configured: its heartbeat (0x1017 written) is watched from its next one.
  if (n.plan.heartbeat_consumer_ms > 0) {
    consumer_.set_entry(static_cast<std::uint8_t>(config_node_ + 1),
                        std::uint32_t{n.plan.node_id} << 16 | n.plan.heartbeat_consumer_ms);
  }
  if (++config_node_ < nodes_.size()) {
    start_op(now_ns);
    return;
  }
  // Every node configured: NMT start, each by its id; the cycle walks them up.
  for (Node& m : nodes_) {
    push(*encode_nmt(NmtCommand::kStart, m.plan.node_id));
    m.state_since_ns = now_ns;
  }
  started_ = true;
  enable_ns_ = now_ns;
  phase_ = MasterPhase::kEnabling;
}

void Master::on_sdo(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept {
  if (phase_ == MasterPhase::kSpinningUp || phase_ == MasterPhase::kStopping) {
    on_seq_sdo(n, f, now_ns);
    return;
  }
  if (phase_ != MasterPhase::kConfiguring || &n != &nodes_[config_node_]) return;
  std::uint32_t v = 0;
  if (take_answer(n, n.ops[n.op], f, now_ns, v)) op_done(v, now_ns);
}

// ---- supervision ----

void Master::on_heartbeat(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept {
  const HeartbeatDecoded d = decode_heartbeat(f);
  if (d.error != FrameError::kNone) return;
  NodeStatus& s = n.status;
  s.nmt_seen = true;
  s.nmt = d.state;
  const HeartbeatEvent he = consumer_.on_frame(f, now_ns);
  s.heartbeat = consumer_.status(n.plan.node_id);
  auto emit = [&](MasterEventKind k) {
    MasterEvent ev;
    ev.kind = k;
    ev.node = n.plan.node_id;
    ev.time_ns = now_ns;
    ev.nmt = d.state;
    event(ev);
  };
  if (he.has(HeartbeatEvent::kLeftOperational)) {
    s.left_operational = true;
    emit(MasterEventKind::kLeftOperational);
  }
  if (d.state == NmtState::kInitialisation) {  // a boot-up
    if (phase_ == MasterPhase::kWaitBootUp) {
      n.booted = true;
      bool all = true;
      for (const Node& m : nodes_) all = all && m.booted;
      if (all) {
        phase_ = MasterPhase::kConfiguring;
        config_node_ = 0;
        start_op(now_ns);
      }
      return;
    }
    // The node reset: its configuration is gone, its PDOs stopped; no torque for it.
    s.reset_seen = true;
    s.heartbeat_lost = false;
    s.drive_state.reset();
    emit(MasterEventKind::kBootUp);
    if (phase_ == MasterPhase::kConfiguring || phase_ == MasterPhase::kEnabling ||
        phase_ == MasterPhase::kSpinningUp || phase_ == MasterPhase::kStopping) {
      fail(node_error(n, MasterErrorKind::kUnexpectedBootUp,
                      phase_ == MasterPhase::kStopping     ? StartupStep::kStop
                      : phase_ == MasterPhase::kEnabling   ? StartupStep::kEnable
                      : phase_ == MasterPhase::kSpinningUp ? StartupStep::kSpinUp
                                                           : StartupStep::kConfigure));
    }
    return;
  }
  if (he.has(HeartbeatEvent::kAlive) && s.heartbeat_lost) {
    s.heartbeat_lost = false;
    emit(MasterEventKind::kHeartbeatBack);
  }
  if (he.has(HeartbeatEvent::kLeftOperational) &&
      (phase_ == MasterPhase::kEnabling || phase_ == MasterPhase::kSpinningUp)) {
    MasterError e =
        node_error(n, MasterErrorKind::kLeftOperational,
                   phase_ == MasterPhase::kEnabling ? StartupStep::kEnable : StartupStep::kSpinUp);
    e.index = 0x1017;
    fail(e);
  }
  if (he.has(HeartbeatEvent::kUnexpectedState)) emit(MasterEventKind::kUnexpectedNmtState);
}

void Master::on_emcy(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept {
  const EmcyDecoded d = decode_emcy(f);
  if (d.error != FrameError::kNone) return;
  NodeStatus& s = n.status;
  s.emcy_history[s.emcy_count % kEmcyHistory] = EmcyRecord{d.emcy, now_ns};
  ++s.emcy_count;
  s.last_emcy = d.emcy;
  MasterEvent ev;
  ev.kind = MasterEventKind::kEmcy;
  ev.node = n.plan.node_id;
  ev.time_ns = now_ns;
  ev.emcy = d.emcy;
  event(ev);
}

void Master::on_tpdo(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept {
  if (!started_ || !cycling()) return;
  if (f.len != n.tpdo.length) {
    ++n.status.tpdo_length_errors;
    return;
  }
  NodeFeedback& fb = n.feedback;
  NodeStatus& s = n.status;
  const std::uint16_t sw = le16(&f.data[n.tpdo.statusword]);
  fb.fresh = true;
  fb.valid = true;
  fb.time_ns = now_ns;
  fb.statusword = sw;
  fb.velocity_raw = load_le_value<std::int32_t>(&f.data[n.tpdo.velocity]);
  fb.velocity_radps = n.plan.units.velocity_radps(fb.velocity_raw);
  if (n.tpdo.torque >= 0) {
    fb.torque_permille = load_le_value<std::int16_t>(&f.data[n.tpdo.torque]);
    fb.torque_nm = n.plan.units.torque_nm(fb.torque_permille);
  }
  ++s.tpdo_count;

  const std::optional<DriveState> st = decode_statusword(sw);
  const bool was_oe = s.drive_state == DriveState::kOperationEnabled;
  const bool fault = (sw & kSwFault) != 0;
  if (!s.statusword_seen || st != n.last_state) {
    n.last_state = st;
    n.state_since_ns = now_ns;
  }
  auto emit = [&](MasterEventKind k) {
    MasterEvent ev;
    ev.kind = k;
    ev.node = n.plan.node_id;
    ev.time_ns = now_ns;
    ev.statusword = sw;
    event(ev);
  };
  if (fault && !s.fault) emit(MasterEventKind::kFault);
  if (!fault && s.fault) emit(MasterEventKind::kFaultCleared);
  if (phase_ == MasterPhase::kReady && was_oe && st != DriveState::kOperationEnabled && !fault)
    emit(MasterEventKind::kLeftOperationEnabled);
  s.statusword_seen = true;
  s.statusword = sw;
  s.drive_state = st;
  s.fault = fault;
}

bool Master::on_frame(const can::Frame& f, std::int64_t now_ns) noexcept {
  if (phase_ == MasterPhase::kIdle) return false;
  const std::uint32_t id = f.id;
  for (Node& n : nodes_) {
    const std::uint8_t nid = n.plan.node_id;
    if (id == kHeartbeatCobIdBase + nid) {
      on_heartbeat(n, f, now_ns);
      return true;
    }
    if (id == n.sdo.response_id()) {
      on_sdo(n, f, now_ns);
      return true;
    }
    if (id == kEmcyCobIdBase + nid) {
      on_emcy(n, f, now_ns);
      return true;
    }
    if (id == 0x180u + nid) {
      on_tpdo(n, f, now_ns);
      return true;
    }
  }
  return false;
}

void Master::consume_heartbeat_events(std::int64_t now_ns) noexcept {
  HeartbeatEvent he;
  while (consumer_.poll(now_ns, he)) {
    const int i = index_of(he.node);
    if (i < 0) continue;
    Node& n = nodes_[static_cast<std::size_t>(i)];
    n.status.heartbeat_lost = true;
    n.status.heartbeat = HeartbeatStatus::kLost;
    MasterEvent ev;
    ev.kind = MasterEventKind::kHeartbeatLost;
    ev.node = he.node;
    ev.time_ns = now_ns;
    ev.nmt = he.state;
    event(ev);
    if (phase_ == MasterPhase::kConfiguring || phase_ == MasterPhase::kEnabling ||
        phase_ == MasterPhase::kSpinningUp) {
      MasterError e = node_error(n, MasterErrorKind::kHeartbeatLost,
                                 phase_ == MasterPhase::kEnabling     ? StartupStep::kEnable
                                 : phase_ == MasterPhase::kSpinningUp ? StartupStep::kSpinUp
                                                                      : StartupStep::kConfigure);
      e.index = 0x1017;
      e.timeout_ns = std::int64_t{n.plan.heartbeat_consumer_ms} * 1'000'000;
      fail(e);
    }
  }
}

void Master::check_timeouts(std::int64_t now_ns) noexcept {
  if (seq_active_) {
    Node& n = nodes_[config_.speed.node];
    can::Frame abort;
    if (n.sdo.poll(now_ns, abort)) {
      push(abort);
      MasterError e = sdo_error(n, seq_[seq_pos_], MasterErrorKind::kSdoTimeout);
      e.abort_code = n.sdo.abort_code();
      e.aborted_by_master = true;
      e.timeout_ns = n.plan.timeouts.sdo_ns;
      seq_active_ = false;
      fail(e);
      return;
    }
  }
  switch (phase_) {
    case MasterPhase::kWaitBootUp:
      for (const Node& n : nodes_) {
        if (!n.booted && now_ns - reset_ns_ >= n.plan.timeouts.boot_up_ns) {
          MasterError e = node_error(n, MasterErrorKind::kBootUpTimeout, StartupStep::kBootUp);
          e.timeout_ns = n.plan.timeouts.boot_up_ns;
          fail(e);
          return;
        }
      }
      break;
    case MasterPhase::kConfiguring: {
      Node& n = nodes_[config_node_];
      can::Frame abort;
      if (n.sdo.poll(now_ns, abort)) {
        push(abort);
        MasterError e = sdo_error(n, n.ops[n.op], MasterErrorKind::kSdoTimeout);
        e.abort_code = n.sdo.abort_code();
        e.aborted_by_master = true;
        e.timeout_ns = n.plan.timeouts.sdo_ns;
        fail(e);
      }
      break;
    }
    case MasterPhase::kSpinningUp: {
      const Node& n = nodes_[config_.speed.node];
      if (now_ns - speed_since_ns_ >= speed_limit_ns_) {
        fail(speed_error(n, MasterErrorKind::kSpeedTimeout, StartupStep::kSpinUp));
        return;
      }
      break;
    }
    case MasterPhase::kEnabling:
    case MasterPhase::kStopping: {
      const StartupStep step =
          phase_ == MasterPhase::kEnabling ? StartupStep::kEnable : StartupStep::kStop;
      const bool ramping = phase_ == MasterPhase::kStopping &&
                           (speed_step_ == SpeedStep::kSelect || speed_step_ == SpeedStep::kRamp);
      if (ramping && now_ns - speed_since_ns_ >= speed_limit_ns_) {
        fail(speed_error(nodes_[config_.speed.node], MasterErrorKind::kSpeedTimeout,
                         StartupStep::kStop));
        return;
      }
      for (std::size_t i = 0; i < nodes_.size(); ++i) {
        const Node& n = nodes_[i];
        if (n.reached || (ramping && i == config_.speed.node)) continue;
        const std::int64_t limit = n.plan.timeouts.state_step_ns;
        if (!n.status.statusword_seen) {
          // Stopping: a node never heard of counts as done (stop_step()).
          if (phase_ == MasterPhase::kEnabling && now_ns - enable_ns_ >= limit) {
            MasterError e = node_error(n, MasterErrorKind::kNoTpdo, step);
            e.index = 0x6041;
            e.timeout_ns = limit;
            fail(e);
            return;
          }
        } else if (n.plan.commanded && now_ns - n.state_since_ns >= limit) {
          // (A monitored node's 402 state is its own controller's: it times nothing out.)
          MasterError e = node_error(n, MasterErrorKind::kStateTimeout, step);
          e.index = 0x6041;
          e.timeout_ns = limit;
          fail(e);
          return;
        }
      }
      break;
    }
    default:
      break;
  }
}

void Master::supervise(std::int64_t now_ns) noexcept {
  check_timeouts(now_ns);
  consume_heartbeat_events(now_ns);
  can::Frame hb;
  if (phase_ != MasterPhase::kIdle && producer_.poll(now_ns, NmtState::kOperational, hb)) push(hb);
}

void Master::poll(std::int64_t now_ns) noexcept {
  if (phase_ == MasterPhase::kIdle) return;
  supervise(now_ns);
}

// ---- the cycle ----

void Master::begin_cycle(std::int64_t now_ns) noexcept {
  if (phase_ == MasterPhase::kIdle) return;
  check_timeouts(now_ns);
  consume_heartbeat_events(now_ns);
  if (cycling()) {
    for (Node& n : nodes_) {
      if (cycle_begun_ && !n.feedback.fresh) ++n.status.tpdo_missed;
      n.feedback.fresh = false;
    }
    cycle_begun_ = true;
    push(sync_.next_frame());
  }
  can::Frame hb;
  if (producer_.poll(now_ns, NmtState::kOperational, hb)) push(hb);
}

std::uint16_t Master::enable_step(Node& n, std::int64_t now_ns) noexcept {
  if (!n.status.statusword_seen) return controlword::kDisableVoltage;
  const MasterStep m = n.walker.next(n.status.statusword, DriveGoal::kOperationEnabled);
  if (m.controlword & controlword::kFaultReset) n.reset_sent = true;
  if (m.fault) {
    if (!n.reset_sent) {
      MasterError e = node_error(n, MasterErrorKind::kDriveFault, StartupStep::kEnable);
      e.index = 0x6041;
      fail(e);
    }
  } else {
    n.reset_sent = false;
  }
  (void)now_ns;
  n.reached = m.reached;
  return m.controlword;
}

std::uint16_t Master::run_step(Node& n) noexcept {
  NodeStatus& s = n.status;
  const bool oe = s.drive_state == DriveState::kOperationEnabled;
  const DriveGoal goal =
      (oe || s.recovering) ? DriveGoal::kOperationEnabled : DriveGoal::kSwitchOnDisabled;
  const MasterStep m = n.walker.next(s.statusword, goal);
  if (s.recovering && m.reached) s.recovering = false;
  return m.controlword;
}

std::uint16_t Master::stop_step(Node& n) noexcept {
  const NodeStatus& s = n.status;
  if (n.reached) return s.controlword;
  if (!s.statusword_seen || s.heartbeat_lost || !s.drive_state) {
    if (!s.statusword_seen || s.heartbeat_lost) n.reached = true;
    return controlword::kDisableVoltage;
  }
  switch (*s.drive_state) {
    case DriveState::kOperationEnabled:
      if (n.zero_cycles_left > 0) {
        --n.zero_cycles_left;
        return controlword::kEnableOperation;  // torque 0 actuated while still controlled
      }
      return controlword::kDisableOperation;  // 5 → Switched on
    case DriveState::kSwitchedOn:
      return controlword::kShutdown;  // 6 → Ready to switch on
    case DriveState::kReadyToSwitchOn:
      n.reached = true;
      return controlword::kShutdown;
    case DriveState::kSwitchOnDisabled:
    case DriveState::kFault:
    case DriveState::kNotReadyToSwitchOn:
      n.reached = true;
      return controlword::kDisableVoltage;
    case DriveState::kQuickStopActive:
    case DriveState::kFaultReactionActive:
      return controlword::kDisableVoltage;  // wait for Switch on disabled / Fault
  }
  return controlword::kDisableVoltage;
}

void Master::finish_cycle(std::span<const std::int16_t> targets, std::int64_t now_ns) noexcept {
  if (!cycling()) return;
  const bool torque_phase = phase_ == MasterPhase::kReady;
  std::array<std::uint16_t, kMasterMaxNodes> cw{};
  std::array<std::int16_t, kMasterMaxNodes> torque{};
  std::array<bool, kMasterMaxNodes> velocity{};  // RPDO2 with 0x60FF (CSV)
  bool all_reached = true;
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    Node& n = nodes_[i];
    NodeStatus& s = n.status;
    if (!n.plan.commanded) {
      // Monitored: no RPDO. Enabling waits for its first TPDO1 only; the stop counts it as done
      // (begin_stop()).
      if (phase_ == MasterPhase::kEnabling) n.reached = s.statusword_seen;
      all_reached = all_reached && n.reached;
      continue;
    }
    const bool recovering = s.recovering;  // torque only from the cycle after the recovery
    switch (phase_) {
      case MasterPhase::kEnabling:
        cw[i] = enable_step(n, now_ns);
        break;
      case MasterPhase::kSpinningUp:
        // Every commanded drive stays in Operation enabled (the others at torque 0).
        cw[i] = controlword::kEnableOperation;
        if (s.drive_state != DriveState::kOperationEnabled || s.fault) {
          fail(node_error(
              n, s.fault ? MasterErrorKind::kDriveFault : MasterErrorKind::kLeftOperationEnabled,
              StartupStep::kSpinUp));
        } else if (i == config_.speed.node) {
          speed_cycle(n, i < targets.size() ? targets[i] : std::int16_t{0}, now_ns, torque[i],
                      velocity[i]);
        }
        break;
      case MasterPhase::kReady:
        cw[i] = run_step(n);
        break;
      case MasterPhase::kStopping:
        if (i == config_.speed.node &&
            (speed_step_ == SpeedStep::kSelect || speed_step_ == SpeedStep::kRamp)) {
          if (s.drive_state == DriveState::kOperationEnabled && !s.fault && !s.heartbeat_lost) {
            cw[i] = controlword::kEnableOperation;  // its speed loop ramps it to rest
            std::int16_t zero = 0;
            speed_cycle(n, 0, now_ns, zero, velocity[i]);
            all_reached = false;
            continue;
          }
          speed_step_ = SpeedStep::kDone;  // the drive's own reaction
        }
        cw[i] = stop_step(n);
        if (i == config_.speed.node && !speed_report_.disabled &&
            cw[i] != controlword::kEnableOperation) {
          speed_report_.disabled = true;
          speed_report_.disable_speed_radps = n.feedback.velocity_radps;
        }
        break;
      default:
        cw[i] = controlword::kDisableVoltage;
        break;
    }
    all_reached = all_reached && n.reached;
    const bool enabled = s.drive_state == DriveState::kOperationEnabled && !s.fault &&
                         !recovering && !s.recovering && !s.heartbeat_lost;
    if (torque_phase && enabled) {
      const std::int16_t t = i < targets.size() ? targets[i] : std::int16_t{0};
      const std::int16_t lim = n.plan.units.max_torque_permille;
      if (t > lim || t < -lim) ++s.clamped_targets;
      torque[i] = std::clamp<std::int16_t>(t, static_cast<std::int16_t>(-lim), lim);
    }
  }
  if (phase_ == MasterPhase::kFailed) {  // failed in this cycle: everything off
    cw.fill(controlword::kDisableVoltage);
    torque.fill(0);
    velocity.fill(false);
  }
  if (phase_ == MasterPhase::kStopping && all_reached) {
    // Not to a monitored node: its own controller still runs it, and leaving NMT operational
    // would fault it.
    for (const Node& n : nodes_) {
      if (n.plan.commanded) push(*encode_nmt(NmtCommand::kEnterPreOperational, n.plan.node_id));
    }
    for (const Node& n : nodes_) consumer_.expect_any(n.plan.node_id);
    phase_ = MasterPhase::kStopped;
    return;
  }
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    Node& n = nodes_[i];
    if (!n.plan.commanded) continue;  // never an RPDO to a monitored node
    can::Frame f;
    f.id = 0x200u + n.plan.node_id;
    f.len = n.rpdo.length;
    store_le_value(cw[i], &f.data[n.rpdo.controlword]);
    store_le_value(torque[i], &f.data[n.rpdo.target]);
    n.status.controlword = cw[i];
    n.status.target_permille = torque[i];
    push(f);
    if (velocity[i]) {
      can::Frame v;
      v.id = 0x300u + n.plan.node_id;
      v.len = 4;
      store_le_value(n.plan.units.velocity_raw(velocity_ref_radps_), v.data);
      push(v);
    }
  }
  if (phase_ == MasterPhase::kEnabling && all_reached) {
    if (config_.speed.spin_up && begin_spin_up(now_ns)) return;
    for (const Node& n : nodes_) consumer_.expect(n.plan.node_id, NmtState::kOperational);
    phase_ = MasterPhase::kReady;
  }
}

void Master::begin_stop(std::int64_t now_ns, bool ramp_allowed) noexcept {
  (void)now_ns;
  if (phase_ == MasterPhase::kStopping || phase_ == MasterPhase::kStopped) return;
  if (!started_) {
    for (Node& n : nodes_) {
      can::Frame abort;
      if (n.sdo.abort(abort_code::kGeneral, abort)) push(abort);
    }
    phase_ = MasterPhase::kStopped;
    return;
  }
  for (Node& n : nodes_) {
    n.reached = !n.plan.commanded;  // a monitored node is not walked down
    n.zero_cycles_left = config_.stop_zero_torque_cycles;
    n.status.recovering = false;
    n.state_since_ns = now_ns;
  }
  phase_ = MasterPhase::kStopping;
  if (seq_active_) {  // a spin-up's transfer
    can::Frame abort;
    if (nodes_[config_.speed.node].sdo.abort(abort_code::kGeneral, abort)) push(abort);
    seq_active_ = false;
  }
  seq_pending_ = false;
  speed_step_ = SpeedStep::kIdle;
  if (ramp_allowed) begin_ramp_stop(now_ns);
}

// ---- the speed phases ----

std::int8_t Master::speed_mode() const noexcept {
  if (supported_modes_ & supported_mode_bit(kModeCsv)) return kModeCsv;
  if (supported_modes_ & supported_mode_bit(kModePv)) return kModePv;
  return 0;
}

MasterError Master::speed_error(const Node& n, MasterErrorKind k, StartupStep s) const noexcept {
  MasterError e = node_error(n, k, s);
  e.index = k == MasterErrorKind::kNoSpeedMode ? 0x6502 : 0x606C;
  e.found = supported_modes_;
  e.speed_radps = n.feedback.velocity_radps;
  e.target_radps = speed_goal_radps_;
  e.tolerance_radps = config_.speed.tolerance_radps;
  e.timeout_ns = speed_limit_ns_;
  return e;
}

void Master::seq_clear() noexcept {
  seq_count_ = 0;
  seq_pos_ = 0;
  seq_active_ = false;
}

void Master::seq_add(bool upload, std::uint16_t index, std::uint8_t sub, std::uint8_t size,
                     std::uint32_t value) noexcept {
  if (seq_count_ == seq_.size()) return;
  SdoOp& o = seq_[seq_count_++];
  o = SdoOp{};
  o.upload = upload;
  o.step = phase_ == MasterPhase::kStopping ? StartupStep::kStop : StartupStep::kSpinUp;
  o.index = index;
  o.subindex = sub;
  o.size = size;
  o.value = value;
  o.check = upload ? SdoOp::Check::kEqual : SdoOp::Check::kNone;
}

void Master::seq_start(std::int64_t now_ns) noexcept {
  seq_active_ = start_transfer(nodes_[config_.speed.node], seq_[seq_pos_], now_ns);
}

void Master::on_seq_sdo(Node& n, const can::Frame& f, std::int64_t now_ns) noexcept {
  if (!seq_active_ || &n != &nodes_[config_.speed.node]) return;
  std::uint32_t v = 0;
  const bool done = take_answer(n, seq_[seq_pos_], f, now_ns, v);
  if (phase_ == MasterPhase::kFailed) seq_active_ = false;
  if (!done) return;
  if (++seq_pos_ < seq_count_) {
    seq_start(now_ns);
  } else {
    seq_active_ = false;
    seq_done(now_ns);
  }
}

void Master::seq_done(std::int64_t now_ns) noexcept {
  const Node& n = nodes_[config_.speed.node];
  switch (speed_step_) {
    case SpeedStep::kSelect:  // in the velocity mode: the ramp (and the hold)
      speed_step_ = SpeedStep::kRamp;
      hold_since_ns_ = -1;
      break;
    case SpeedStep::kSwitch:  // 6061 says CST: t = 0
      speed_report_.spun_up = true;
      speed_report_.spin_up_ns = now_ns - speed_since_ns_;
      speed_report_.speed_at_t0_radps = n.feedback.velocity_radps;
      speed_step_ = SpeedStep::kIdle;
      for (const Node& m : nodes_) consumer_.expect(m.plan.node_id, NmtState::kOperational);
      phase_ = MasterPhase::kReady;
      break;
    default:
      break;
  }
}

bool Master::begin_spin_up(std::int64_t now_ns) noexcept {
  const SpeedPhasesConfig& c = config_.speed;
  Node& n = nodes_[c.node];
  const double w0 = n.feedback.velocity_radps;
  speed_report_ = SpeedReport{};
  speed_report_.start_speed_radps = w0;
  speed_goal_radps_ = c.target_radps;
  const double step = std::abs(c.target_radps - w0);
  speed_since_ns_ = now_ns;
  speed_limit_ns_ = static_cast<std::int64_t>(std::llround(1.5 * step / c.accel_radps2 * 1e9)) +
                    c.hold_ns + c.margin_ns;
  const std::int8_t mode = speed_mode();
  if (mode == 0) {
    if (step <= c.tolerance_radps) return false;  // at speed already: t = 0 now
    fail(speed_error(n, MasterErrorKind::kNoSpeedMode, StartupStep::kSpinUp));
    return true;
  }
  speed_report_.mode = mode;
  phase_ = MasterPhase::kSpinningUp;
  seq_clear();
  const DriveUnits& u = n.plan.units;
  if (mode == kModePv) {
    const auto ramp = static_cast<std::uint32_t>(std::max(1, u.velocity_raw(c.accel_radps2)));
    seq_add(false, 0x6083, 0, 4, ramp);
    seq_add(false, 0x6084, 0, 4, ramp);
    seq_add(false, 0x60FF, 0, 4, static_cast<std::uint32_t>(u.velocity_raw(c.target_radps)));
  }
  seq_add(false, 0x6060, 0, 1, static_cast<std::uint8_t>(mode));
  seq_add(true, 0x6061, 0, 1, static_cast<std::uint8_t>(mode));
  velocity_ref_radps_ = w0;
  ramp_radps2_ = c.accel_radps2;
  last_cycle_ns_ = now_ns;
  speed_step_ = SpeedStep::kSelect;
  seq_pending_ = true;  // from the next cycle: the RPDO2 with 0x60FF acted first
  return true;
}

bool Master::begin_ramp_stop(std::int64_t now_ns) noexcept {
  const SpeedPhasesConfig& c = config_.speed;
  if (!c.ramp_stop) return false;
  Node& n = nodes_[c.node];
  const NodeStatus& s = n.status;
  const std::int8_t mode = speed_mode();
  const double w = n.feedback.velocity_radps;
  if (mode == 0 || s.drive_state != DriveState::kOperationEnabled || s.fault || s.heartbeat_lost ||
      !n.feedback.valid || std::abs(w) <= c.tolerance_radps) {
    return false;
  }
  speed_report_.mode = mode;
  speed_goal_radps_ = 0.0;
  speed_since_ns_ = now_ns;
  speed_limit_ns_ =
      static_cast<std::int64_t>(std::llround(1.5 * std::abs(w) / c.decel_radps2 * 1e9)) +
      c.hold_ns + c.margin_ns;
  seq_clear();
  const DriveUnits& u = n.plan.units;
  if (mode == kModePv) {
    const auto ramp = static_cast<std::uint32_t>(std::max(1, u.velocity_raw(c.decel_radps2)));
    seq_add(false, 0x6083, 0, 4, ramp);
    seq_add(false, 0x6084, 0, 4, ramp);
    seq_add(false, 0x60FF, 0, 4, 0);
  }
  seq_add(false, 0x6060, 0, 1, static_cast<std::uint8_t>(mode));
  seq_add(true, 0x6061, 0, 1, static_cast<std::uint8_t>(mode));
  velocity_ref_radps_ = w;
  ramp_radps2_ = c.decel_radps2;
  last_cycle_ns_ = now_ns;
  speed_step_ = SpeedStep::kSelect;
  seq_pending_ = true;  // from the next cycle: the RPDO2 with 0x60FF acted first
  return true;
}

void Master::speed_cycle(Node& n, std::int16_t target, std::int64_t now_ns, std::int16_t& torque,
                         bool& send_velocity) noexcept {
  const SpeedPhasesConfig& c = config_.speed;
  const double dt = std::max<std::int64_t>(0, now_ns - last_cycle_ns_) * 1e-9;
  last_cycle_ns_ = now_ns;
  const bool csv = speed_report_.mode == kModeCsv;
  const bool spin = phase_ == MasterPhase::kSpinningUp;
  const NodeFeedback& fb = n.feedback;
  torque = 0;
  if (speed_step_ == SpeedStep::kSelect && seq_pending_) {
    seq_pending_ = false;
    seq_start(now_ns);
  }
  auto preset = [&] {
    const std::int16_t lim = n.plan.units.max_torque_permille;
    torque = std::clamp<std::int16_t>(target, static_cast<std::int16_t>(-lim), lim);
    speed_report_.preset_torque_nm = n.plan.units.torque_nm(torque);
  };
  if (speed_step_ == SpeedStep::kRamp) {
    if (csv) {
      const double d = speed_goal_radps_ - velocity_ref_radps_;
      const double dv = ramp_radps2_ * dt;
      velocity_ref_radps_ =
          std::abs(d) <= dv ? speed_goal_radps_ : velocity_ref_radps_ + std::copysign(dv, d);
    }
    const bool at_end = !csv || velocity_ref_radps_ == speed_goal_radps_;
    if (fb.fresh) {
      const bool within = std::abs(fb.velocity_radps - speed_goal_radps_) <= c.tolerance_radps;
      if (at_end && within) {
        if (hold_since_ns_ < 0) hold_since_ns_ = now_ns;
      } else {
        hold_since_ns_ = -1;
      }
    }
    // The preset rides in RPDO1 through the hold (the drive ignores it in a velocity mode), so
    // that every torque in flight at the switch is the preset.
    if (spin && hold_since_ns_ >= 0) preset();
    if (!spin && hold_since_ns_ >= 0 && now_ns - hold_since_ns_ >= c.hold_ns) {
      // At rest for the hold (the speed loop's overshoot past 0 settled): the walk down.
      speed_step_ = SpeedStep::kDone;
      speed_report_.ramp_stopped = true;
      n.state_since_ns = now_ns;  // the walk down's states are timed from here
    } else if (spin && hold_since_ns_ >= 0 && now_ns - hold_since_ns_ >= c.hold_ns) {
      speed_report_.holding_torque_nm = fb.torque_nm;
      speed_step_ = SpeedStep::kSwitch;
      seq_clear();
      seq_add(false, 0x6060, 0, 1, static_cast<std::uint8_t>(kModeCst));
      seq_add(true, 0x6061, 0, 1, static_cast<std::uint8_t>(kModeCst));
      seq_start(now_ns);
    }
  } else if (speed_step_ == SpeedStep::kSwitch) {
    preset();
  }
  send_velocity = csv && speed_step_ != SpeedStep::kDone && speed_step_ != SpeedStep::kIdle;
}

bool Master::request_fault_reset(std::size_t i) noexcept {
  // Nothing leaves a drive's fault but the owner of that drive: not the master's, a monitored one.
  if (i >= nodes_.size() || !nodes_[i].plan.commanded) return false;
  Node& n = nodes_[i];
  n.walker.request_fault_reset();
  if (phase_ == MasterPhase::kReady) n.status.recovering = true;
  return true;
}

}  // namespace wtsim::canopen
