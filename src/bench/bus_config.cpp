#include "wtsim/bench/bus_config.hpp"

#include <cmath>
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
  return m;
}

canopen::DriveDeviceConfig emulated_device_config(const BusNode& n, std::uint8_t master_node,
                                                  std::uint16_t consumer_ms,
                                                  std::optional<double> torque_limit_nm) {
  const canopen::NodePlan& p = n.plan;
  canopen::DriveDeviceConfig c;
  c.node_id = p.node_id;
  const std::optional<std::int8_t> e = canopen::velocity_unit_exponent(p.units.velocity_unit_rpm);
  if (!e) {
    throw std::invalid_argument("velocity_unit_rpm " + std::to_string(p.units.velocity_unit_rpm) +
                                ": the emulated drive needs a power of ten from 1e-6 to 1000");
  }
  c.velocity_exponent = *e;
  c.rated_torque_mnm = p.units.rated_torque_mnm();
  c.max_torque_permille = static_cast<std::uint16_t>(p.units.max_torque_permille);
  if (torque_limit_nm) {
    const double permille = std::round(*torque_limit_nm / p.units.rated_torque_nm * 1000.0);
    if (!(permille >= 1.0 && permille <= 32767.0)) {
      throw std::invalid_argument("torque_limit_nm " + std::to_string(*torque_limit_nm) +
                                  ": expected 1 to 32767 per thousand of the rated torque");
    }
    c.max_torque_permille = static_cast<std::uint16_t>(permille);
  }
  c.heartbeat_producer_ms = p.heartbeat_producer_ms;
  c.heartbeat_consumer = consumer_ms == 0 ? 0u : (std::uint32_t{master_node} << 16) | consumer_ms;
  if (p.identity) {
    c.identity.vendor_id = p.identity->vendor_id;
    c.identity.product_code = p.identity->product_code;
  }
  canopen::validate(c);
  return c;
}

canopen::DriveDeviceConfig emulated_generator_config(const BusConfig& b,
                                                     std::optional<double> torque_limit_nm) {
  if (!b.generator) throw std::invalid_argument("no generator drive file");
  const bool measured = b.generator_mode == GeneratorMode::kMeasured;
  canopen::DriveDeviceConfig c = emulated_device_config(
      *b.generator, b.master_node, measured ? 0 : b.drive_consumer_ms, torque_limit_nm);
  if (measured) c.fault_on_leaving_operational = false;
  return c;
}

}  // namespace wtsim::bench
