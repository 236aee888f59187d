// canopen::Master: the PDO mapping checks, the drive's units, the configuration's validation.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "master_internal.hpp"
#include "wtsim/canopen/master.hpp"

namespace wtsim::canopen {

using master_detail::entry_bits;
using master_detail::entry_index;
using master_detail::velocity_unit_object;

namespace {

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

}  // namespace wtsim::canopen
