#include "wtsim/bench/bus_config.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace wtsim::bench {

const char* to_string(GeneratorMode m) noexcept {
  switch (m) {
    case GeneratorMode::kCommanded:
      return "commanded";
    case GeneratorMode::kMeasured:
      return "measured";
    case GeneratorMode::kNone:
      return "none";
  }
  return "?";
}

std::optional<GeneratorMode> parse_generator_mode(std::string_view name) {
  for (GeneratorMode m :
       {GeneratorMode::kCommanded, GeneratorMode::kMeasured, GeneratorMode::kNone}) {
    if (name == to_string(m)) return m;
  }
  return std::nullopt;
}

void validate(const BusConfig& b) {
  const bool want = b.generator_mode != GeneratorMode::kNone;
  if (want && !b.generator) {
    throw std::invalid_argument(std::string("can.generator_mode ") + to_string(b.generator_mode) +
                                " needs a generator drive file (can.generator_file)");
  }
  canopen::validate(master_config(b));
}

canopen::MasterConfig master_config(const BusConfig& b) {
  canopen::MasterConfig m;
  m.node_id = b.master_node;
  m.heartbeat_ms = b.master_heartbeat_ms;
  m.nodes.push_back(b.drive.plan);
  if (b.generator_mode != GeneratorMode::kNone && b.generator) {
    canopen::NodePlan g = b.generator->plan;
    g.commanded = b.generator_mode == GeneratorMode::kCommanded;
    m.nodes.push_back(g);
  }
  m.speed = b.speed;
  m.speed.node = kDriveIndex;
  return m;
}

namespace {

// The twin's configuration from its EDS's defaults (see emulated_device_config).
// Returns the velocity unit's exponent when 0x60A9's default is 10^e min^-1.
std::optional<std::int8_t> take_eds_defaults(const canopen::Eds& eds, const canopen::NodePlan& p,
                                             canopen::DriveDeviceConfig& c) {
  const std::uint8_t node = p.node_id;
  const auto def = [&](std::uint16_t index, std::uint8_t sub) {
    return eds.default_integer(index, sub, node);
  };
  const auto u32 = [&](std::uint16_t index, std::uint8_t sub, std::uint32_t fallback) {
    return static_cast<std::uint32_t>(def(index, sub).value_or(fallback));
  };
  c.identity.device_type = u32(0x1000, 0, 0);
  c.identity.vendor_id = u32(0x1018, 1, 0);
  c.identity.product_code = u32(0x1018, 2, 0);
  c.identity.revision = u32(0x1018, 3, 0);
  c.identity.serial = u32(0x1018, 4, 0);
  const canopen::EdsEntry* name = eds.find(0x1008, 0);
  c.identity.device_name = name != nullptr ? name->default_text : eds.info.product_name;
  if (const std::uint32_t rated = u32(0x6076, 0, 0); rated != 0) c.rated_torque_mnm = rated;
  c.max_torque_permille = static_cast<std::uint16_t>(u32(0x6072, 0, 32767));
  c.heartbeat_producer_ms = static_cast<std::uint16_t>(u32(0x1017, 0, 0));
  c.heartbeat_consumer = u32(0x1016, 1, 0);
  c.drive.supported_modes = u32(0x6502, 0, 0);
  c.drive.mode = static_cast<std::int8_t>(def(0x6060, 0).value_or(0));
  c.drive.quick_stop_option = static_cast<std::int16_t>(def(0x605A, 0).value_or(2));
  c.drive.fault_reaction_option = static_cast<std::int16_t>(def(0x605E, 0).value_or(2));
  c.torque_slope_permille_per_s = u32(0x6087, 0, c.torque_slope_permille_per_s);
  return canopen::si_unit_velocity_exponent(u32(0x60A9, 0, 0));
}

}  // namespace

canopen::DriveDeviceConfig emulated_device_config(const BusNode& n, std::uint8_t master_node,
                                                  std::uint16_t consumer_ms,
                                                  std::optional<double> torque_limit_nm,
                                                  double shaft_inertia_kgm2) {
  const canopen::NodePlan& p = n.plan;
  canopen::DriveDeviceConfig c;
  c.node_id = p.node_id;
  std::optional<std::int8_t> e = canopen::velocity_unit_exponent(p.units.velocity_unit_rpm);
  c.rated_torque_mnm = p.units.rated_torque_mnm();
  c.max_torque_permille = static_cast<std::uint16_t>(p.units.max_torque_permille);
  c.heartbeat_producer_ms = p.heartbeat_producer_ms;
  c.heartbeat_consumer = consumer_ms == 0 ? 0u : (std::uint32_t{master_node} << 16) | consumer_ms;
  if (n.eds) {
    // The twin: what the real drive holds at power on (its heartbeat consumer included: it
    // watches the master only once the drive file's writes say so).
    c.eds = n.eds;
    if (const std::optional<std::int8_t> from_eds = take_eds_defaults(*n.eds, p, c)) e = from_eds;
  } else {
    c.accept_foreign_writes = true;
    // wtsim's drive: CST, and its own speed loop in CSV and PV (to bring the shaft to speed).
    c.drive.supported_modes = canopen::supported_mode_bit(canopen::kModeCst) |
                              canopen::supported_mode_bit(canopen::kModeCsv) |
                              canopen::supported_mode_bit(canopen::kModePv);
    if (p.identity) {
      c.identity.vendor_id = p.identity->vendor_id;
      c.identity.product_code = p.identity->product_code;
    }
  }
  if (!e) {
    throw std::invalid_argument("velocity_unit_rpm " + std::to_string(p.units.velocity_unit_rpm) +
                                ": the emulated drive needs a power of ten from 1e-6 to 1000");
  }
  c.velocity_exponent = *e;
  c.speed_loop.inertia_kgm2 = shaft_inertia_kgm2;
  if (torque_limit_nm) {
    const double rated_nm = static_cast<double>(c.rated_torque_mnm) * 1e-3;
    const double permille = std::round(*torque_limit_nm / rated_nm * 1000.0);
    if (!(permille >= 1.0 && permille <= 32767.0)) {
      throw std::invalid_argument("torque_limit_nm " + std::to_string(*torque_limit_nm) +
                                  ": expected 1 to 32767 per thousand of the rated torque");
    }
    c.max_torque_permille = static_cast<std::uint16_t>(permille);
  }
  canopen::validate(c);
  return c;
}

canopen::DriveDeviceConfig emulated_generator_config(const BusConfig& b,
                                                     std::optional<double> torque_limit_nm,
                                                     double shaft_inertia_kgm2) {
  if (!b.generator) throw std::invalid_argument("no generator drive file");
  const bool measured = b.generator_mode == GeneratorMode::kMeasured;
  canopen::DriveDeviceConfig c =
      emulated_device_config(*b.generator, b.master_node, measured ? 0 : b.drive_consumer_ms,
                             torque_limit_nm, shaft_inertia_kgm2);
  if (measured) c.fault_on_leaving_operational = false;
  return c;
}

std::vector<std::string> emulation_notes(const canopen::DriveDevice& d) {
  std::vector<std::string> out;
  const std::string node = "node " + std::to_string(d.config().node_id) + ": ";
  for (const canopen::ForeignWrite& w : d.foreign_writes()) {
    char b[200];
    std::snprintf(b, sizeof b,
                  "the emulated drive has no object %04X:%02X; the write of 0x%X (%u byte%s) was "
                  "taken without effect",
                  w.index, w.subindex, w.value, static_cast<unsigned>(w.size),
                  w.size == 1 ? "" : "s");
    out.push_back(node + b +
                  " (name the drive's EDS in its drive file, eds:, to check the writes as the "
                  "drive will)");
  }
  for (const std::string& o : d.omitted_objects())
    out.push_back(node + "the twin leaves out " + o + ", a type it cannot hold");
  return out;
}

}  // namespace wtsim::bench
