#include "wtsim/canopen/drive_device.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>

#include "wtsim/canopen/emcy.hpp"

namespace wtsim::canopen {

namespace {

// The objects the device itself reads or writes.
namespace obj {
constexpr std::uint16_t kErrorRegister = 0x1001;
constexpr std::uint16_t kSyncCobId = 0x1005;
constexpr std::uint16_t kEmcyCobId = 0x1014;
constexpr std::uint16_t kConsumerHeartbeat = 0x1016;
constexpr std::uint16_t kProducerHeartbeat = 0x1017;
constexpr std::uint16_t kErrorCode = 0x603F;
constexpr std::uint16_t kControlword = 0x6040;
constexpr std::uint16_t kStatusword = 0x6041;
constexpr std::uint16_t kQuickStopOption = 0x605A;
constexpr std::uint16_t kFaultReactionOption = 0x605E;
constexpr std::uint16_t kModes = 0x6060;
constexpr std::uint16_t kModesDisplay = 0x6061;
constexpr std::uint16_t kVelocityActual = 0x606C;
constexpr std::uint16_t kTargetTorque = 0x6071;
constexpr std::uint16_t kMaxTorque = 0x6072;
constexpr std::uint16_t kRatedTorque = 0x6076;
constexpr std::uint16_t kTorqueActual = 0x6077;
constexpr std::uint16_t kTorqueSlope = 0x6087;
constexpr std::uint16_t kSiUnitVelocity = 0x60A9;
constexpr std::uint16_t kTorqueOffset = 0x60B2;
constexpr std::uint16_t kSupportedModes = 0x6502;
constexpr std::uint16_t kVelocityWindow = 0x606D;
constexpr std::uint16_t kVelocityWindowTime = 0x606E;
constexpr std::uint16_t kVelocityThreshold = 0x606F;
constexpr std::uint16_t kVelocityThresholdTime = 0x6070;
constexpr std::uint16_t kProfileAcceleration = 0x6083;
constexpr std::uint16_t kProfileDeceleration = 0x6084;
constexpr std::uint16_t kTargetVelocity = 0x60FF;
}  // namespace obj

// CiA 301 emergency codes for a PDO of the wrong length.
constexpr std::uint16_t kEmcyPdoTooShort = 0x8210;  // PDO not processed due to length error
constexpr std::uint16_t kEmcyPdoTooLong = 0x8220;   // PDO length exceeded

constexpr std::uint32_t kSyncCobIdValue = 0x00000080u;

std::string hex4(std::uint32_t v) {
  char b[12];
  std::snprintf(b, sizeof b, "%04X", v);
  return b;
}

EntrySpec var(std::string name, DataType t, Access a, bool mappable, std::int64_t def = 0) {
  return entry_spec(std::move(name), t, a, def, mappable);
}

EntrySpec limited(EntrySpec s, std::int64_t low, std::int64_t high) {
  s.low_limit = low;
  s.high_limit = high;
  return s;
}

PdoConfig pdo_config(std::uint16_t n, std::vector<std::uint32_t> mapping) {
  PdoConfig c;
  c.number = n;
  c.valid = !mapping.empty();
  c.transmission_type = 1;
  c.mapping = std::move(mapping);
  return c;
}

// A PDO as the EDS declares its defaults: the communication record's COB-ID (valid or not) and
// transmission type, the mapping record's entries 1..sub0. A PDO the EDS lacks: not valid, empty.
PdoConfig eds_pdo_config(const Eds& eds, PdoDirection dir, std::uint16_t n, std::uint8_t node) {
  const bool tx = dir == PdoDirection::kTransmit;
  const auto comm = static_cast<std::uint16_t>((tx ? 0x1800 : 0x1400) + n - 1);
  const auto map = static_cast<std::uint16_t>((tx ? 0x1A00 : 0x1600) + n - 1);
  const std::string name = std::string(tx ? "TPDO" : "RPDO") + std::to_string(n);
  PdoConfig c = pdo_config(n, {});
  const std::optional<std::int64_t> cob = eds.default_integer(comm, 1, node);
  if (!cob) return c;  // the EDS has no such PDO
  const auto v = static_cast<std::uint32_t>(*cob);
  c.valid = (v & kPdoNotValid) == 0;
  c.rtr_allowed = (v & kPdoNoRtr) == 0;
  const std::uint32_t id = v & 0x7FFu;
  const std::uint32_t predefined = (tx ? 0x180u : 0x200u) + 0x100u * (n - 1u) + node;
  c.cob_id = id == predefined ? 0 : id;
  c.transmission_type = static_cast<std::uint8_t>(eds.default_integer(comm, 2, node).value_or(1));
  if (eds.find(comm, 3) != nullptr)
    c.inhibit_time = static_cast<std::uint16_t>(eds.default_integer(comm, 3, node).value_or(0));
  if (eds.find(comm, 5) != nullptr)
    c.event_timer_ms = static_cast<std::uint16_t>(eds.default_integer(comm, 5, node).value_or(0));
  const std::int64_t count = eds.default_integer(map, 0, node).value_or(0);
  for (std::int64_t k = 1; k <= count; ++k) {
    const std::optional<std::int64_t> e =
        eds.default_integer(map, static_cast<std::uint8_t>(k), node);
    if (!e)
      throw std::invalid_argument(eds.source + ": " + name + "'s mapping 0x" + hex4(map) +
                                  " declares " + std::to_string(count) +
                                  " entries but has no default for entry " + std::to_string(k));
    c.mapping.push_back(static_cast<std::uint32_t>(*e));
  }
  if (!transmission_type_supported(c.transmission_type))
    throw std::invalid_argument(eds.source + ": " + name + "'s default transmission type " +
                                std::to_string(c.transmission_type) +
                                " is one the emulated drive does not support (1..240, 254, 255)");
  return c;
}

PdoConfig rpdo_config(const DriveDeviceConfig& c, std::uint16_t n) {
  if (c.eds) return eds_pdo_config(*c.eds, PdoDirection::kReceive, n, c.node_id);
  if (n != 1) return pdo_config(n, {});
  return pdo_config(
      n, {pdo_map_entry(obj::kControlword, 0, 16), pdo_map_entry(obj::kTargetTorque, 0, 16)});
}

PdoConfig tpdo_config(const DriveDeviceConfig& c, std::uint16_t n) {
  if (c.eds) return eds_pdo_config(*c.eds, PdoDirection::kTransmit, n, c.node_id);
  if (n != 1) return pdo_config(n, {});
  return pdo_config(
      n, {pdo_map_entry(obj::kStatusword, 0, 16), pdo_map_entry(obj::kVelocityActual, 0, 32),
          pdo_map_entry(obj::kTorqueActual, 0, 16)});
}

const DriveDeviceConfig& checked(const DriveDeviceConfig& c) {
  validate(c);
  return c;
}

// The objects the device's own code reads or writes, with the type it uses. An EDS must have the
// first ones (required) and may have the others; either way of this type.
struct ObjectUse {
  std::uint16_t index;
  std::uint8_t subindex;
  DataType type;
  bool required;
  const char* name;
};
constexpr std::array<ObjectUse, 25> kObjectUses{{
    {0x1000, 0, DataType::kUnsigned32, true, "device type"},
    {obj::kErrorRegister, 0, DataType::kUnsigned8, true, "error register"},
    {0x1018, 1, DataType::kUnsigned32, true, "vendor id"},
    {obj::kControlword, 0, DataType::kUnsigned16, true, "controlword"},
    {obj::kStatusword, 0, DataType::kUnsigned16, true, "statusword"},
    {obj::kModes, 0, DataType::kInteger8, true, "modes of operation"},
    {obj::kModesDisplay, 0, DataType::kInteger8, true, "modes of operation display"},
    {obj::kVelocityActual, 0, DataType::kInteger32, true, "velocity actual value"},
    {obj::kTargetTorque, 0, DataType::kInteger16, true, "target torque"},
    {obj::kRatedTorque, 0, DataType::kUnsigned32, true, "motor rated torque"},
    {obj::kSupportedModes, 0, DataType::kUnsigned32, true, "supported drive modes"},
    {obj::kSyncCobId, 0, DataType::kUnsigned32, false, "COB-ID SYNC"},
    {obj::kConsumerHeartbeat, 1, DataType::kUnsigned32, false, "consumer heartbeat time"},
    {obj::kConsumerHeartbeat, 2, DataType::kUnsigned32, false, "consumer heartbeat time"},
    {obj::kConsumerHeartbeat, 3, DataType::kUnsigned32, false, "consumer heartbeat time"},
    {obj::kConsumerHeartbeat, 4, DataType::kUnsigned32, false, "consumer heartbeat time"},
    {obj::kProducerHeartbeat, 0, DataType::kUnsigned16, false, "producer heartbeat time"},
    {obj::kErrorCode, 0, DataType::kUnsigned16, false, "error code"},
    {obj::kQuickStopOption, 0, DataType::kInteger16, false, "quick stop option code"},
    {obj::kFaultReactionOption, 0, DataType::kInteger16, false, "fault reaction option code"},
    {obj::kMaxTorque, 0, DataType::kUnsigned16, false, "max torque"},
    {obj::kTorqueActual, 0, DataType::kInteger16, false, "torque actual value"},
    {obj::kTorqueSlope, 0, DataType::kUnsigned32, false, "torque slope"},
    {obj::kSiUnitVelocity, 0, DataType::kUnsigned32, false, "SI unit velocity"},
    {obj::kTorqueOffset, 0, DataType::kInteger16, false, "torque offset"},
}};

bool is_pdo_record(std::uint16_t index) {
  return index >= 0x1400 && index <= 0x1BFF;  // RPDO/TPDO communication and mapping
}

std::string entry_name(std::uint16_t index, std::uint8_t sub) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%04X:%02X", index, sub);
  return b;
}

// The twin's dictionary: the EDS's objects but the PDO records (the PDOs add theirs).
ObjectDictionary eds_dictionary(const DriveDeviceConfig& c, std::vector<std::string>& omitted) {
  const Eds& eds = *c.eds;
  ObjectDictionary od(c.node_id);
  for (const EdsObject& o : eds.objects) {
    if (is_pdo_record(o.index)) continue;
    auto left_out = [&](const EdsEntry& e) {
      char b[16];
      std::snprintf(b, sizeof b, "0x%04X", e.data_type);
      omitted.push_back(entry_name(o.index, e.subindex) + " (" + e.name + "): data type " + b);
    };
    if (o.type == ObjectType::kVar) {
      if (o.entries.empty()) continue;
      std::optional<EntrySpec> spec = entry_spec(o.entries.front());
      if (!spec) {
        left_out(o.entries.front());
        continue;
      }
      spec->subindex = 0;
      // The drive as commissioned: a rated torque the EDS leaves 0 is the config's, and the
      // max torque is the config's (the EDS's unless the emulation limits it).
      if (o.index == obj::kRatedTorque && spec->default_value == 0)
        spec->default_value = c.rated_torque_mnm;
      if (o.index == obj::kMaxTorque) spec->default_value = c.max_torque_permille;
      od.add_var(o.index, std::move(*spec));
      continue;
    }
    od.add_object(o.index, o.type, o.name);
    for (const EdsEntry& e : o.entries) {
      std::optional<EntrySpec> spec = entry_spec(e);
      if (!spec) {
        left_out(e);
        continue;
      }
      od.add_entry(o.index, std::move(*spec));
    }
  }
  return od;
}

// The EDS has what the device's own code uses, of the type it uses (see kObjectUses).
void check_twin_eds(const Eds& eds) {
  for (const ObjectUse& u : kObjectUses) {
    const EdsEntry* e = eds.find(u.index, u.subindex);
    const std::string what = entry_name(u.index, u.subindex) + " (" + u.name + ")";
    if (e == nullptr) {
      if (u.required)
        throw std::invalid_argument(eds.source + ": the EDS has no " + what +
                                    ", which a CiA 402 drive in CST needs");
      continue;
    }
    if (e->data_type != static_cast<std::uint16_t>(u.type)) {
      char b[64];
      std::snprintf(b, sizeof b, ": data type 0x%04X, expected 0x%04X", e->data_type,
                    static_cast<unsigned>(u.type));
      throw std::invalid_argument(eds.source + ": " + what + b);
    }
  }
}

// The dictionary without the PDO records (the PDOs add theirs).
ObjectDictionary build_dictionary(const DriveDeviceConfig& c, std::vector<std::string>& omitted) {
  if (c.eds) return eds_dictionary(c, omitted);
  ObjectDictionary od(c.node_id);
  add_identity_objects(od, c.identity);

  od.add_var(obj::kSyncCobId,
             var("COB-ID SYNC", DataType::kUnsigned32, Access::kRw, false, kSyncCobIdValue));
  EntrySpec emcy = var("COB-ID EMCY", DataType::kUnsigned32, Access::kRo, false, kEmcyCobIdBase);
  emcy.node_id_relative = true;
  od.add_var(obj::kEmcyCobId, std::move(emcy));
  od.add_object(obj::kConsumerHeartbeat, ObjectType::kArray, "Consumer heartbeat time");
  for (std::uint8_t s = 1; s <= DriveDevice::kConsumerEntries; ++s) {
    EntrySpec e = var("Consumer heartbeat time " + std::to_string(s), DataType::kUnsigned32,
                      Access::kRw, false, s == 1 ? c.heartbeat_consumer : 0);
    e.subindex = s;
    od.add_entry(obj::kConsumerHeartbeat, std::move(e));
  }
  od.add_var(obj::kProducerHeartbeat, var("Producer heartbeat time", DataType::kUnsigned16,
                                          Access::kRw, false, c.heartbeat_producer_ms));

  od.add_var(obj::kErrorCode, var("Error code", DataType::kUnsigned16, Access::kRo, true));
  od.add_var(obj::kControlword, var("Controlword", DataType::kUnsigned16, Access::kRww, true));
  od.add_var(obj::kStatusword, var("Statusword", DataType::kUnsigned16, Access::kRo, true));
  od.add_var(obj::kQuickStopOption, limited(var("Quick stop option code", DataType::kInteger16,
                                                Access::kRw, false, c.drive.quick_stop_option),
                                            0, 8));
  od.add_var(obj::kFaultReactionOption,
             limited(var("Fault reaction option code", DataType::kInteger16, Access::kRw, false,
                         c.drive.fault_reaction_option),
                     0, 4));
  od.add_var(obj::kModes,
             var("Modes of operation", DataType::kInteger8, Access::kRww, true, c.drive.mode));
  od.add_var(obj::kModesDisplay, var("Modes of operation display", DataType::kInteger8, Access::kRo,
                                     true, c.drive.mode));
  od.add_var(obj::kVelocityActual,
             var("Velocity actual value", DataType::kInteger32, Access::kRo, true));
  od.add_var(obj::kTargetTorque, var("Target torque", DataType::kInteger16, Access::kRww, true));
  od.add_var(obj::kMaxTorque,
             var("Max torque", DataType::kUnsigned16, Access::kRww, true, c.max_torque_permille));
  od.add_var(obj::kRatedTorque, var("Motor rated torque", DataType::kUnsigned32, Access::kRo, false,
                                    c.rated_torque_mnm));
  od.add_var(obj::kTorqueActual,
             var("Torque actual value", DataType::kInteger16, Access::kRo, true));
  od.add_var(obj::kTorqueSlope, var("Torque slope", DataType::kUnsigned32, Access::kRw, false,
                                    c.torque_slope_permille_per_s));
  od.add_var(obj::kSiUnitVelocity, var("SI unit velocity", DataType::kUnsigned32, Access::kRo,
                                       false, si_unit_velocity_rpm(c.velocity_exponent)));
  od.add_var(obj::kTorqueOffset, var("Torque offset", DataType::kInteger16, Access::kRww, true));
  od.add_var(obj::kSupportedModes, var("Supported drive modes", DataType::kUnsigned32, Access::kRo,
                                       false, c.drive.supported_modes));
  // The velocity modes, in 0x606C's unit: 1 min^-1 windows, 100 rad/s^2 profile ramps.
  const double per_rpm = std::pow(10.0, -static_cast<double>(c.velocity_exponent));
  const auto rpm_units = static_cast<std::int64_t>(std::min(65535.0, std::round(per_rpm)));
  const auto ramp_units =
      static_cast<std::int64_t>(std::round(100.0 * 60.0 / (2.0 * std::numbers::pi) * per_rpm));
  od.add_var(obj::kVelocityWindow,
             var("Velocity window", DataType::kUnsigned16, Access::kRw, false, rpm_units));
  od.add_var(obj::kVelocityWindowTime,
             var("Velocity window time", DataType::kUnsigned16, Access::kRw, false, 100));
  od.add_var(obj::kVelocityThreshold,
             var("Velocity threshold", DataType::kUnsigned16, Access::kRw, false, rpm_units));
  od.add_var(obj::kVelocityThresholdTime,
             var("Velocity threshold time", DataType::kUnsigned16, Access::kRw, false, 100));
  od.add_var(obj::kProfileAcceleration,
             var("Profile acceleration", DataType::kUnsigned32, Access::kRw, false, ramp_units));
  od.add_var(obj::kProfileDeceleration,
             var("Profile deceleration", DataType::kUnsigned32, Access::kRw, false, ramp_units));
  od.add_var(obj::kTargetVelocity,
             var("Target velocity", DataType::kInteger32, Access::kRww, true));
  return od;
}

// round(x) saturated to T; true when it saturated (NaN: 0).
template <class T>
bool round_saturate(double x, T& out) noexcept {
  if (std::isnan(x)) {
    out = 0;
    return true;
  }
  constexpr double lo = static_cast<double>(std::numeric_limits<T>::min());
  constexpr double hi = static_cast<double>(std::numeric_limits<T>::max());
  const double r = std::round(x);
  if (r < lo) {
    out = std::numeric_limits<T>::min();
    return true;
  }
  if (r > hi) {
    out = std::numeric_limits<T>::max();
    return true;
  }
  out = static_cast<T>(r);
  return false;
}

std::uint32_t consumer_abort(HeartbeatConsumer::EntryStatus s) noexcept {
  switch (s) {
    case HeartbeatConsumer::EntryStatus::kOk:
      return abort_code::kNone;
    case HeartbeatConsumer::EntryStatus::kBadSubIndex:
      return abort_code::kNoSubindex;
    case HeartbeatConsumer::EntryStatus::kDuplicateNode:
      return abort_code::kParamIncompatible;
    case HeartbeatConsumer::EntryStatus::kReservedBitsSet:
      return abort_code::kValueRange;
  }
  return abort_code::kGeneral;
}

}  // namespace

void validate(const DriveDeviceConfig& c) {
  if (c.eds) check_twin_eds(*c.eds);  // first: what the EDS lacks explains the rest
  const std::string where = "drive device: ";
  if (c.node_id < 1 || c.node_id > 127)
    throw std::invalid_argument(where + "node_id " + std::to_string(c.node_id) +
                                " is outside 1..127");
  if ((c.identity.device_type & 0xFFFFu) != 402)
    throw std::invalid_argument(where +
                                "identity.device_type (0x1000) must carry 402 (0x0192) "
                                "in its low 16 bits");
  if (c.rated_torque_mnm == 0)
    throw std::invalid_argument(where + "rated_torque_mnm (0x6076) must be above 0");
  if (c.velocity_exponent < -6 || c.velocity_exponent > 3)
    throw std::invalid_argument(where + "velocity_exponent " + std::to_string(c.velocity_exponent) +
                                " is outside -6..3");
  if ((c.heartbeat_consumer & 0xFF000000u) != 0)
    throw std::invalid_argument(where + "heartbeat_consumer (0x1016): bits 24..31 must be 0");
  if (((c.heartbeat_consumer >> 16) & 0xFFu) == c.node_id && (c.heartbeat_consumer & 0xFFFFu))
    throw std::invalid_argument(where + "heartbeat_consumer (0x1016) monitors the node itself");
  if (c.sdo_timeout_ns <= 0) throw std::invalid_argument(where + "sdo_timeout_ns must be above 0");
  validate(c.drive);
  validate(c.speed_loop);
  if ((c.drive.supported_modes & supported_mode_bit(kModeCst)) == 0)
    throw std::invalid_argument(where + "the supported modes (0x6502) must include CST (10)");
}

DriveDevice::DriveDevice(const DriveDeviceConfig& c)
    : config_(checked(c)),
      counts_per_radps_(60.0 / (2.0 * std::numbers::pi) *
                        std::pow(10.0, -static_cast<double>(c.velocity_exponent))),
      nm_per_permille_(static_cast<double>(c.rated_torque_mnm) * 1e-6),
      od_(build_dictionary(c, omitted_)),
      rpdo_{Rpdo(od_, rpdo_config(c, 1)), Rpdo(od_, rpdo_config(c, 2)),
            Rpdo(od_, rpdo_config(c, 3)), Rpdo(od_, rpdo_config(c, 4))},
      tpdo_{Tpdo(od_, tpdo_config(c, 1)), Tpdo(od_, tpdo_config(c, 2)),
            Tpdo(od_, tpdo_config(c, 3)), Tpdo(od_, tpdo_config(c, 4))},
      sdo_(od_, c.sdo_timeout_ns),
      nmt_(c.node_id),
      producer_(c.node_id),
      drive_(c.drive),
      speed_loop_(c.speed_loop) {
  // (A twin's EDS may lack the optional objects: a hook only where the entry is.)
  const auto hook = [this](std::uint16_t index, std::uint8_t sub, WriteHook::Fn fn) {
    if (od_.find(index, sub) != nullptr) od_.set_write_hook(index, sub, WriteHook{fn, this});
  };
  hook(obj::kControlword, 0, &DriveDevice::on_controlword_write);
  hook(obj::kModes, 0, &DriveDevice::on_mode_write);
  hook(obj::kTargetTorque, 0, &DriveDevice::on_target_write);
  hook(obj::kQuickStopOption, 0, &DriveDevice::on_option_write);
  hook(obj::kFaultReactionOption, 0, &DriveDevice::on_option_write);
  hook(obj::kProducerHeartbeat, 0, &DriveDevice::on_producer_write);
  for (std::uint8_t s = 1; s <= kConsumerEntries; ++s)
    hook(obj::kConsumerHeartbeat, s, &DriveDevice::on_consumer_write);
  hook(obj::kSyncCobId, 0, &DriveDevice::on_sync_cob_write);
  has_max_torque_ = od_.find(obj::kMaxTorque, 0) != nullptr;
  const auto at = [this](std::uint16_t index) { return od_.handle(index, 0); };
  e_ = Entries{
      at(obj::kControlword),    at(obj::kStatusword),          at(obj::kModes),
      at(obj::kModesDisplay),   at(obj::kErrorCode),           at(obj::kErrorRegister),
      at(obj::kVelocityActual), at(obj::kTargetTorque),        at(obj::kTorqueOffset),
      at(obj::kMaxTorque),      at(obj::kTorqueActual),        at(obj::kTorqueSlope),
      at(obj::kTargetVelocity), at(obj::kProfileAcceleration), at(obj::kProfileDeceleration)};
}

// ---- write hooks (SDO writes; RPDO writes bypass them: apply_rpdo()) ----

std::uint32_t DriveDevice::on_controlword_write(void* self, const ObjectDictionary& /*od*/,
                                                const WriteRequest& w) noexcept {
  auto& d = *static_cast<DriveDevice*>(self);
  if (d.local_) return abort_code::kLocalControl;
  (void)d.drive_.on_controlword(static_cast<std::uint16_t>(w.as_u32()));
  return abort_code::kNone;
}

std::uint32_t DriveDevice::on_target_write(void* self, const ObjectDictionary& /*od*/,
                                           const WriteRequest& /*w*/) noexcept {
  const auto& d = *static_cast<const DriveDevice*>(self);
  return d.local_ ? abort_code::kLocalControl : abort_code::kNone;
}

std::uint32_t DriveDevice::on_mode_write(void* self, const ObjectDictionary& /*od*/,
                                         const WriteRequest& w) noexcept {
  auto& d = *static_cast<DriveDevice*>(self);
  const auto mode = static_cast<std::int8_t>(static_cast<std::uint8_t>(w.as_u32()));
  return d.drive_.set_mode(mode) ? abort_code::kNone : abort_code::kValueRange;
}

std::uint32_t DriveDevice::on_option_write(void* self, const ObjectDictionary& /*od*/,
                                           const WriteRequest& w) noexcept {
  auto& d = *static_cast<DriveDevice*>(self);
  const auto code = static_cast<std::int16_t>(static_cast<std::uint16_t>(w.as_u32()));
  const bool ok = w.index == obj::kQuickStopOption ? d.drive_.set_quick_stop_option(code)
                                                   : d.drive_.set_fault_reaction_option(code);
  return ok ? abort_code::kNone : abort_code::kValueRange;
}

std::uint32_t DriveDevice::on_producer_write(void* self, const ObjectDictionary& /*od*/,
                                             const WriteRequest& w) noexcept {
  auto& d = *static_cast<DriveDevice*>(self);
  d.producer_.set_period_ms(static_cast<std::uint16_t>(w.as_u32()), d.now_ns_);
  return abort_code::kNone;
}

std::uint32_t DriveDevice::on_consumer_write(void* self, const ObjectDictionary& /*od*/,
                                             const WriteRequest& w) noexcept {
  auto& d = *static_cast<DriveDevice*>(self);
  const std::uint32_t v = w.as_u32();
  if (((v >> 16) & 0xFFu) == d.config_.node_id && (v & 0xFFFFu) != 0)
    return abort_code::kParamIncompatible;  // its own heartbeat
  return consumer_abort(d.consumer_.set_entry(w.subindex, v));
}

std::uint32_t DriveDevice::on_sync_cob_write(void* /*self*/, const ObjectDictionary& /*od*/,
                                             const WriteRequest& w) noexcept {
  return w.as_u32() == kSyncCobIdValue ? abort_code::kNone : abort_code::kValueRange;
}

// ---- writes the dictionary cannot hold ----

bool DriveDevice::foreign_request(const can::Frame& f, can::Frame& response) noexcept {
  if (!config_.accept_foreign_writes || f.len != 8) return false;
  const std::uint8_t cmd = f.data[0];
  const auto index = static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8));
  const std::uint8_t sub = f.data[3];
  const bool download = (cmd & 0xE0u) == 0x20u && (cmd & 0x02u) != 0;  // initiate, expedited
  const bool upload = cmd == 0x40u;
  if ((!download && !upload) || od_.check_exists(index, sub) == abort_code::kNone) return false;
  ForeignWrite* w = nullptr;
  for (std::size_t i = 0; i < foreign_count_; ++i)
    if (foreign_[i].index == index && foreign_[i].subindex == sub) w = &foreign_[i];
  if (upload && w == nullptr) return false;  // never written: the server's abort
  if (download && w == nullptr) {
    if (foreign_count_ == kMaxForeignWrites) return false;
    w = &foreign_[foreign_count_++];
    w->index = index;
    w->subindex = sub;
  }
  response = can::Frame{};
  response.id = sdo_response_id(config_.node_id);
  response.len = 8;
  response.data[1] = f.data[1];
  response.data[2] = f.data[2];
  response.data[3] = sub;
  if (download) {
    // 001 0 nn e s: with s, 4 - n bytes; without, unspecified (4).
    w->size = static_cast<std::uint8_t>((cmd & 0x01u) != 0 ? 4 - ((cmd >> 2) & 0x03u) : 4);
    w->value = 0;
    for (std::uint8_t i = 0; i < w->size; ++i) w->value |= std::uint32_t{f.data[4 + i]} << (8 * i);
    ++w->count;
    response.data[0] = 0x60;
    return true;
  }
  response.data[0] = static_cast<std::uint8_t>(0x43u | ((4u - w->size) << 2));
  for (std::uint8_t i = 0; i < w->size; ++i)
    response.data[4 + i] = static_cast<std::uint8_t>(w->value >> (8 * i));
  return true;
}

// ---- output ----

void DriveDevice::push(const can::Frame& f) noexcept {
  if (queue_size_ == kQueueCapacity) {
    ++counters_.output_overflows;
    return;
  }
  queue_[(queue_head_ + queue_size_) % kQueueCapacity] = f;
  ++queue_size_;
}

bool DriveDevice::pop(can::Frame& out) noexcept {
  if (queue_size_ == 0) return false;
  out = queue_[queue_head_];
  queue_head_ = (queue_head_ + 1) % kQueueCapacity;
  --queue_size_;
  return true;
}

void DriveDevice::send_emcy(std::uint16_t code, std::uint8_t reg,
                            const std::array<std::uint8_t, 5>& manufacturer) noexcept {
  if (!nmt_.allows(NmtService::kEmcy)) {
    ++counters_.emcy_suppressed;
    return;
  }
  if (const auto f = encode_emcy(config_.node_id, Emcy{code, reg, manufacturer})) push(*f);
}

// ---- lifecycle ----

bool DriveDevice::power_on(std::int64_t now_ns) noexcept {
  if (nmt_.state() != NmtState::kInitialisation) return false;
  now_ns_ = now_ns;
  initialise(now_ns, true);
  return true;
}

void DriveDevice::initialise(std::int64_t now_ns, bool application) noexcept {
  dirty_ = true;
  if (application) {
    // Reset application: the whole dictionary and the drive back to power on.
    od_.restore_defaults();
    (void)drive_.reset();
    (void)drive_.finish_initialisation();
    faulted_ = false;
    error_register_ = 0;
    command_nm_ = 0.0;
    ramping_ = false;
    limited_ = false;
  } else {
    od_.restore_defaults(0x1000, 0x1FFF);
  }
  // Reset communication: reload the communication objects into their users.
  sdo_.reset();
  for (auto& r : rpdo_) r.reset();
  for (auto& t : tpdo_) t.reset();
  rpdo_length_bad_.fill(false);
  event_sent_.fill(false);
  consumer_ = HeartbeatConsumer{};
  for (std::uint8_t s = 1; s <= kConsumerEntries; ++s)
    (void)consumer_.set_entry(s, od_.value<std::uint32_t>(obj::kConsumerHeartbeat, s));
  producer_.set_period_ms(od_.value<std::uint16_t>(obj::kProducerHeartbeat, 0), now_ns);
  can::Frame boot;
  if (nmt_.finish_initialisation(boot)) {
    push(boot);
    producer_.on_boot_up_sent(now_ns);
  }
  set_remapping_allowed(true);  // pre-operational
  update(now_ns);
}

void DriveDevice::set_remapping_allowed(bool allowed) noexcept {
  for (auto& r : rpdo_) r.set_remapping_allowed(allowed);
  for (auto& t : tpdo_) t.set_remapping_allowed(allowed);
}

void DriveDevice::nmt_changed(NmtState before, NmtState after, std::int64_t now_ns) noexcept {
  set_remapping_allowed(after == NmtState::kPreOperational);
  if (after == NmtState::kOperational && before != NmtState::kOperational) {
    for (auto& r : rpdo_) r.reset();
    for (auto& t : tpdo_) t.reset();
    event_sent_.fill(false);
  }
  if (before == NmtState::kOperational && after != NmtState::kOperational) {
    for (auto& r : rpdo_) r.reset();
    if (config_.fault_on_leaving_operational && drive_.torque_mode() != TorqueMode::kOff)
      raise_fault(emcy_code::kCommunication, now_ns);
  }
}

void DriveDevice::handle_nmt(const can::Frame& f, std::int64_t now_ns) noexcept {
  const NmtState before = nmt_.state();
  const NmtResult r = nmt_.on_frame(f);
  if (r.error != FrameError::kNone) {
    ++counters_.nmt_errors;
    return;
  }
  if (!r.addressed || r.ignored) {
    ++counters_.frames_ignored;
    return;
  }
  switch (r.action) {
    case NmtAction::kResetApplication:
      initialise(now_ns, true);
      return;
    case NmtAction::kResetCommunication: {
      const bool lose_torque = before == NmtState::kOperational &&
                               config_.fault_on_leaving_operational &&
                               drive_.torque_mode() != TorqueMode::kOff;
      initialise(now_ns, false);
      if (lose_torque) raise_fault(emcy_code::kCommunication, now_ns);  // after the boot-up
      return;
    }
    case NmtAction::kNone:
      break;
  }
  if (r.state != before) nmt_changed(before, r.state, now_ns);
}

void DriveDevice::on_frame(const can::Frame& f, std::int64_t now_ns) noexcept {
  now_ns_ = now_ns;
  if (nmt_.state() == NmtState::kInitialisation) {
    ++counters_.frames_ignored;
    return;
  }
  const bool operational = nmt_.state() == NmtState::kOperational;
  if (f.id == kNmtCobId) {
    dirty_ = true;
    handle_nmt(f, now_ns);
  } else if (f.id == kSyncCobId) {
    if (operational)
      handle_sync(f, now_ns);
    else
      ++counters_.frames_ignored;
    return;  // handle_sync() has updated, and sent the TPDOs after it
  } else if (f.id == sdo_.request_id()) {
    can::Frame response;
    if (nmt_.allows(NmtService::kSdo)) {
      dirty_ = true;  // a write may change what update() reads
      if (foreign_request(f, response) || sdo_.on_frame(f, now_ns, response)) {
        // An expedited upload of 0x6061:00 (CiA 301: ccs 2, 0x40) answered with one byte
        // (0x4F) holding 10.
        if (f.len == 8 && f.data[0] == 0x40u && f.data[1] == (obj::kModesDisplay & 0xFFu) &&
            f.data[2] == (obj::kModesDisplay >> 8) && f.data[3] == 0 && response.data[0] == 0x4Fu &&
            response.data[4] == kModeCst) {
          ++counters_.cst_confirmations;
        }
        push(response);
      }
    } else {
      ++counters_.frames_ignored;
    }
  } else if (f.id > kHeartbeatCobIdBase && f.id <= kHeartbeatCobIdBase + 127 &&
             f.id != kHeartbeatCobIdBase + config_.node_id) {
    // Heartbeats of other nodes: the consumer (alive, boot-up and state changes are only
    // tracked; a loss is found by poll()).
    (void)consumer_.on_frame(f, now_ns);
  } else if (operational) {
    handle_rpdo(f);
  } else {
    ++counters_.frames_ignored;
  }
  update(now_ns);
}

void DriveDevice::handle_rpdo(const can::Frame& f) noexcept {
  if (local_) {  // the controlword and the target come from the local side
    for (const Rpdo& r : rpdo_) {
      if (r.valid() && r.cob_id() == f.id) {
        ++counters_.rpdo_refused_local;
        return;
      }
    }
    ++counters_.frames_ignored;
    return;
  }
  for (std::size_t i = 0; i < kPdoCount; ++i) {
    Rpdo& r = rpdo_[i];
    const PdoStatus s = r.on_frame(f);
    if (s == PdoStatus::kWrongId) continue;
    if (s == PdoStatus::kTooShort || s == PdoStatus::kTooLong) {
      ++counters_.rpdo_length_errors;
      if (!rpdo_length_bad_[i]) {
        rpdo_length_bad_[i] = true;
        const std::uint16_t code = s == PdoStatus::kTooShort ? kEmcyPdoTooShort : kEmcyPdoTooLong;
        send_emcy(code, static_cast<std::uint8_t>(error_register_ | error_register_for(code)), {});
      }
      return;
    }
    if (s == PdoStatus::kOk) {
      rpdo_length_bad_[i] = false;
      if (!r.synchronous()) {  // event-driven: acts on reception
        dirty_ = true;
        apply_rpdo(i);
      }
    }
    return;  // one RPDO per COB-ID (not valid ones included)
  }
  ++counters_.frames_ignored;
}

void DriveDevice::apply_rpdo(std::size_t i) noexcept {
  const Rpdo& r = rpdo_[i];
  const std::uint8_t n = r.mapping_count();
  for (std::uint8_t k = 1; k <= n && k <= kPdoMaxEntries; ++k) {
    const auto index = static_cast<std::uint16_t>(r.mapping_entry(k) >> 16);
    if (index == obj::kControlword) {
      (void)drive_.on_controlword(od_.value<std::uint16_t>(e_.controlword));
    } else if (index == obj::kModes) {
      if (!drive_.set_mode(od_.value<std::int8_t>(e_.modes))) {
        ++counters_.rpdo_refused_values;
        (void)od_.set<std::int8_t>(e_.modes, drive_.mode());  // revert
      }
    }
  }
}

void DriveDevice::handle_sync(const can::Frame& f, std::int64_t now_ns) noexcept {
  if (decode_sync(f).error != FrameError::kNone) {
    ++counters_.sync_errors;
    return;
  }
  dirty_ = true;
  // 1. The synchronous RPDOs received since the previous SYNC act now.
  for (std::size_t i = 0; i < kPdoCount; ++i)
    if (rpdo_[i].on_sync()) apply_rpdo(i);
  // 2. The drive's state and command follow.
  update(now_ns);
  // 3. The synchronous TPDOs sample it.
  for (auto& t : tpdo_) {
    can::Frame out;
    if (t.on_sync(out)) push(out);
  }
}

void DriveDevice::poll(std::int64_t now_ns) noexcept {
  now_ns_ = now_ns;
  if (nmt_.state() == NmtState::kInitialisation) return;
  can::Frame out;
  if (producer_.poll(now_ns, nmt_.state(), out)) push(out);
  if (nmt_.allows(NmtService::kSdo) && sdo_.poll(now_ns, out)) push(out);
  HeartbeatEvent e;
  while (consumer_.poll(now_ns, e)) {
    if (!e.has(HeartbeatEvent::kLost)) continue;
    ++counters_.heartbeat_losses;
    if (drive_.torque_mode() != TorqueMode::kOff) {
      raise_fault(emcy_code::kHeartbeatError, now_ns);  // the power stage is on: fault reaction
    } else {
      // Nothing to stop: the loss is reported (EMCY, generic + communication error register
      // bits) and the drive stays in its state, ready for the next master.
      send_emcy(emcy_code::kHeartbeatError, static_cast<std::uint8_t>(error_register_ | 0x11u), {});
    }
  }
  update(now_ns);
}

// ---- local control ----

void DriveDevice::set_local_control(bool on, std::int64_t now_ns) noexcept {
  if (on == local_) return;
  local_ = on;
  dirty_ = true;
  if (on) {
    for (auto& r : rpdo_) r.reset();  // a frame held for the next SYNC is the bus's: dropped
  }
  if (nmt_.state() == NmtState::kInitialisation) return;  // power_on() publishes
  now_ns_ = now_ns;
  update(now_ns);  // statusword bit 9
}

bool DriveDevice::local_command(std::uint16_t controlword, std::int16_t target_permille,
                                std::int64_t now_ns) noexcept {
  if (!local_ || nmt_.state() == NmtState::kInitialisation) return false;
  now_ns_ = now_ns;
  dirty_ = true;
  // As apply_rpdo() after an RPDO1 (0x6040, 0x6071) was unpacked at a SYNC.
  (void)od_.set<std::uint16_t>(e_.controlword, controlword);
  (void)od_.set<std::int16_t>(e_.target_torque, target_permille);
  (void)drive_.on_controlword(controlword);
  update(now_ns);
  return true;
}

bool DriveDevice::local_mode(std::int8_t mode, std::int64_t now_ns) noexcept {
  if (!local_ || nmt_.state() == NmtState::kInitialisation) return false;
  if (!drive_.set_mode(mode)) return false;
  now_ns_ = now_ns;
  dirty_ = true;
  (void)od_.set<std::int8_t>(e_.modes, mode);
  update(now_ns);
  return true;
}

bool DriveDevice::local_enable(std::int64_t now_ns) noexcept {
  if (!local_ || nmt_.state() == NmtState::kInitialisation) return false;
  if (drive_.state() == DriveState::kOperationEnabled) return true;
  // Drive402Master's path, one transition per call; it never resets a fault on its own.
  const MasterStep m = Drive402Master{}.next(drive_.statusword(), DriveGoal::kOperationEnabled);
  (void)local_command(m.controlword, 0, now_ns);
  return drive_.state() == DriveState::kOperationEnabled;
}

std::uint16_t DriveDevice::statusword() const noexcept {
  const std::uint16_t sw = drive_.statusword();
  return local_ ? static_cast<std::uint16_t>(sw & ~kStatuswordRemote) : sw;
}

// ---- the shaft ----

void DriveDevice::set_actual(double speed_radps, double torque_nm) noexcept {
  std::int32_t v = 0;
  if (round_saturate(speed_radps * counts_per_radps_, v)) ++counters_.velocity_saturations;
  (void)od_.set<std::int32_t>(e_.velocity_actual, v);
  std::int16_t t = 0;
  if (round_saturate(torque_nm / nm_per_permille_, t)) ++counters_.torque_saturations;
  (void)od_.set<std::int16_t>(e_.torque_actual, t);
}

void DriveDevice::raise_fault(std::uint16_t code, std::int64_t now_ns,
                              const std::array<std::uint8_t, 5>& manufacturer) noexcept {
  if (code == emcy_code::kNoError) return;
  now_ns_ = now_ns;
  dirty_ = true;
  update_command(now_ns);  // the ramp starts from the command in force until now
  (void)drive_.on_fault(code);
  faulted_ = true;
  error_register_ = static_cast<std::uint8_t>(error_register_ | error_register_for(code) |
                                              error_register::kGeneric);
  send_emcy(code, error_register_, manufacturer);
  update(now_ns);
}

void DriveDevice::update(std::int64_t now_ns) noexcept {
  // Nothing that update_command() and publish() read has changed since they last ran (every path
  // that changes it marks the device dirty first), and no ramp runs on the time: running them
  // again would leave everything as it is.
  if (!dirty_ && !ramping_ && drive_.torque_mode() != TorqueMode::kRampToZero) return;
  dirty_ = false;
  update_command(now_ns);
  publish();
}

void DriveDevice::update_command(std::int64_t now_ns) noexcept {
  limited_ = false;
  switch (drive_.torque_mode()) {
    case TorqueMode::kFollowTarget: {
      ramping_ = false;
      if (speed_mode()) {  // the speed loop's torque, as of its last step
        command_nm_ = speed_active_ ? speed_loop_.torque() : command_nm_;
        limited_ = speed_active_ && speed_loop_.limited();
        return;
      }
      speed_active_ = false;
      if (drive_.mode_display() != kModeCst) {
        command_nm_ = 0.0;
        return;
      }
      // T = clamp(target + offset, ±max) ‰ of the rated torque.
      const std::int32_t sum = std::int32_t{od_.value<std::int16_t>(e_.target_torque)} +
                               std::int32_t{od_.value<std::int16_t>(e_.torque_offset)};
      const std::int32_t max =
          has_max_torque_ ? std::int32_t{od_.value<std::uint16_t>(e_.max_torque)} : 32767;
      const std::int32_t permille = std::clamp(sum, -max, max);
      limited_ = permille != sum;
      command_nm_ = permille * nm_per_permille_;
      return;
    }
    case TorqueMode::kRampToZero: {
      if (!ramping_) {
        ramping_ = true;
        ramp_from_nm_ = command_nm_;
        ramp_start_ns_ = now_ns;
      }
      // |T(t)| = |T0| - slope · (t - t0), slope = 0x6087 ‰/s of the rated torque.
      const double slope_nm_per_s = od_.value<std::uint32_t>(e_.torque_slope) * nm_per_permille_;
      const double elapsed_s = std::max<std::int64_t>(now_ns - ramp_start_ns_, 0) * 1e-9;
      const double left =
          slope_nm_per_s > 0.0 ? std::abs(ramp_from_nm_) - slope_nm_per_s * elapsed_s : 0.0;
      if (left > 0.0) {
        command_nm_ = std::copysign(left, ramp_from_nm_);
        return;
      }
      command_nm_ = 0.0;
      if (drive_.state() == DriveState::kQuickStopActive)
        (void)drive_.quick_stop_finished();
      else if (drive_.state() == DriveState::kFaultReactionActive)
        (void)drive_.fault_reaction_finished();
      return;
    }
    case TorqueMode::kOff:
      ramping_ = false;
      speed_active_ = false;
      command_nm_ = 0.0;
      return;
  }
}

// ---- the velocity modes ----

double DriveDevice::speed_mode_torque(double speed_radps, std::int64_t now_ns) noexcept {
  if (!speed_mode()) {
    dirty_ = dirty_ || speed_active_;  // publish() reads it
    speed_active_ = false;
    return command_nm_;
  }
  now_ns_ = now_ns;
  dirty_ = true;                              // the speed loop steps
  const double unit = velocity_unit_radps();  // rad/s per 0x606C count
  const auto u16 = [this](std::uint16_t index) { return od_.value<std::uint16_t>(index, 0); };
  const double target = od_.value<std::int32_t>(e_.target_velocity) * unit;
  std::int64_t dt = now_ns - speed_step_ns_;
  const double max_permille =
      has_max_torque_ ? static_cast<double>(od_.value<std::uint16_t>(e_.max_torque)) : 32767.0;
  (void)speed_loop_.set_torque_limit(max_permille * nm_per_permille_);  // before a reset's preset
  if (!speed_active_) {
    // Entering a velocity mode: bumpless from the torque in force, the profile from the speed.
    speed_active_ = true;
    speed_loop_.reset(speed_radps, command_nm_);
    profile_.reset(speed_radps);
    constexpr std::int64_t kMs = 1'000'000;
    speed_status_ = SpeedStatus(SpeedStatusConfig{
        u16(obj::kVelocityWindow) * unit, u16(obj::kVelocityWindowTime) * kMs,
        u16(obj::kVelocityThreshold) * unit, u16(obj::kVelocityThresholdTime) * kMs});
    dt = 0;
  }
  speed_step_ns_ = now_ns;
  double reference = target;  // CSV: 0x60FF as received
  if (drive_.mode_display() == kModePv) {
    // PV: 0x60FF through the profile at 0x6083 / 0x6084 (0x606C units per second).
    const VelocityProfileConfig limits{od_.value<std::uint32_t>(e_.profile_acceleration) * unit,
                                       od_.value<std::uint32_t>(e_.profile_deceleration) * unit};
    if (limits.acceleration_radps2 != profile_.limits().acceleration_radps2 ||
        limits.deceleration_radps2 != profile_.limits().deceleration_radps2)
      (void)profile_.set_limits(limits);  // refused (kept) when 0
    if (target != profile_.target()) (void)profile_.set_target(target);
    reference = profile_.step(dt);
  }
  const double torque = speed_loop_.step(reference, speed_radps, dt);
  speed_status_.update(speed_radps, target, dt);
  signals_.target_reached = drive_.mode_display() == kModePv && speed_status_.target_reached();
  signals_.speed_zero = speed_status_.speed_zero();
  update(now_ns);  // the command, bit 11, and the statusword
  return torque;
}

void DriveDevice::publish() noexcept {
  const DriveState st = drive_.state();
  if (faulted_ && st != DriveState::kFaultReactionActive && st != DriveState::kFault) {
    // The fault reset (transition 15): the error is gone.
    faulted_ = false;
    error_register_ = 0;
    send_emcy(emcy_code::kNoError, 0, {});
  }
  signals_.internal_limit = limited_;
  if (!speed_active_) signals_.target_reached = signals_.speed_zero = false;
  drive_.set_signals(signals_);
  const std::uint16_t sw = statusword();
  (void)od_.set<std::uint16_t>(e_.statusword, sw);
  (void)od_.set<std::int8_t>(e_.modes_display, drive_.mode_display());
  (void)od_.set<std::uint16_t>(e_.error_code, drive_.error_code());
  (void)od_.set<std::uint8_t>(e_.error_register, error_register_);

  if (nmt_.state() != NmtState::kOperational) return;
  // Event-driven TPDOs: on entering operational, and on a change of the statusword.
  for (std::size_t i = 0; i < kPdoCount; ++i) {
    Tpdo& t = tpdo_[i];
    if (!t.valid() || t.synchronous()) continue;
    if (event_sent_[i] && event_statusword_[i] == sw) continue;
    can::Frame out;
    if (t.pack(out) != PdoStatus::kOk) continue;
    push(out);
    event_sent_[i] = true;
    event_statusword_[i] = sw;
  }
}

// ---- publication ----

std::string DriveDevice::write_eds(EdsInfo info) const {
  info.vendor_number = config_.identity.vendor_id;
  info.product_number = config_.identity.product_code;
  info.revision_number = config_.identity.revision;
  if (info.product_name.empty()) info.product_name = config_.identity.device_name;
  return canopen::write_eds(od_, info);
}

}  // namespace wtsim::canopen
