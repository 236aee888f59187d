#include "wtsim/config/drive_file.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>

#include "wtsim/bench/bus_config.hpp"
#include "wtsim/canopen/hex.hpp"
#include "wtsim/config/yaml_reader.hpp"

namespace wtsim::config {
namespace {

std::string range_text(std::int64_t min, std::int64_t max, bool in_hex) {
  return "an integer in [" +
         (in_hex ? canopen::hex(static_cast<std::uint64_t>(min)) : std::to_string(min)) + ", " +
         (in_hex ? canopen::hex(static_cast<std::uint64_t>(max)) : std::to_string(max)) + "]";
}

// An integer, decimal or 0x hexadecimal, in [min, max]; a leading 0 (octal to YAML) is refused.
std::int64_t integer_in(const MapReader& r, const std::string& key, std::int64_t min,
                        std::int64_t max, std::optional<std::int64_t> fallback = std::nullopt,
                        bool in_hex = false) {
  const std::string expected = range_text(min, max, in_hex);
  if (!r.has(key)) {
    if (fallback) {
      r.raw(key);
      return *fallback;
    }
    r.fail(key, expected + " (the key is required)");
  }
  const YAML::Node n = r.raw(key);
  if (!n.IsScalar()) r.fail(key, expected);
  const std::string& t = n.Scalar();
  const std::size_t i = !t.empty() && (t[0] == '-' || t[0] == '+') ? 1 : 0;
  if (t.size() > i + 1 && t[i] == '0' && std::isdigit(static_cast<unsigned char>(t[i + 1]))) {
    r.fail(key, expected + " (a leading 0 would be octal: write 0x... for hexadecimal)");
  }
  long long v = 0;
  try {
    v = n.as<long long>();
  } catch (const YAML::Exception&) {
    r.fail(key, expected);
  }
  if (v < min || v > max) r.fail(key, expected);
  return v;
}

std::vector<std::uint32_t> read_mapping(const MapReader& m, const std::string& key, bool rpdo) {
  const YAML::Node list = m.raw(key);
  const std::string what = "a list of {index, subindex, bits} entries";
  if (!list.IsDefined() || list.IsNull()) m.fail(key, what + " (the key is required)");
  if (!list.IsSequence() || list.size() == 0) m.fail(key, what);
  std::vector<std::uint32_t> out;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const MapReader e = m.map_at(list[i], m.key_path(key) + "[" + std::to_string(i) + "]");
    const auto index = static_cast<std::uint16_t>(integer_in(e, "index", 0x1000, 0xFFFF, {}, true));
    const auto sub = static_cast<std::uint8_t>(integer_in(e, "subindex", 0, 255, 0));
    const std::int64_t bits = integer_in(e, "bits", 8, 64);
    if (bits % 8 != 0) e.fail("bits", "8, 16, 24, 32, ... (whole bytes)");
    e.finish();
    out.push_back(canopen::pdo_map_entry(index, sub, static_cast<std::uint8_t>(bits)));
  }
  const char* why =
      rpdo ? canopen::rpdo1_mapping_problem(out) : canopen::tpdo1_mapping_problem(out);
  if (why) m.fail(key, std::string("a mapping with ") + why);
  return out;
}

DriveFile read(const MapReader& doc) {
  DriveFile d;
  canopen::NodePlan& p = d.plan;
  d.name = doc.string("name", "");
  p.node_id = static_cast<std::uint8_t>(integer_in(doc, "node_id", 1, 127));
  canopen::DriveUnits& u = p.units;
  u.rated_torque_nm = doc.number("rated_torque_nm", Range{0.0, 4.0e6, true, true});
  u.max_torque_permille =
      static_cast<std::int16_t>(integer_in(doc, "max_torque_permille", 1, 32767, 1000));
  u.velocity_unit_rpm = doc.number("velocity_unit_rpm", positive(), u.velocity_unit_rpm);
  p.heartbeat_producer_ms =
      static_cast<std::uint16_t>(integer_in(doc, "heartbeat_ms", 0, 65535, 100));
  const std::int64_t hb = p.heartbeat_producer_ms;
  const std::int64_t consumer =
      integer_in(doc, "consumer_heartbeat_ms", 0, 65535, std::min<std::int64_t>(3 * hb, 65535));
  if (consumer != 0 && (hb == 0 || consumer <= hb)) {
    doc.fail("consumer_heartbeat_ms",
             hb == 0 ? std::string("0 (heartbeat_ms is 0: there is no heartbeat to watch)")
                     : "0 (not watched), or above heartbeat_ms (" + std::to_string(hb) +
                           ") and at most 65535; usually 2 to 3 times it");
  }
  p.heartbeat_consumer_ms = static_cast<std::uint16_t>(consumer);
  p.verify_rated_torque = doc.boolean("verify_rated_torque", false);
  p.verify_velocity_unit = doc.boolean("verify_velocity_unit", false);

  if (auto id = doc.optional_map("identity")) {
    p.identity = canopen::DriveIdentity{
        static_cast<std::uint32_t>(integer_in(*id, "vendor_id", 0, 0xFFFFFFFFLL, {}, true)),
        static_cast<std::uint32_t>(integer_in(*id, "product_code", 0, 0xFFFFFFFFLL, {}, true))};
    id->finish();
  }

  const YAML::Node writes = doc.raw("sdo_writes");
  if (writes.IsDefined() && !writes.IsNull()) {
    if (!writes.IsSequence()) doc.fail("sdo_writes", "a list of {index, subindex, size, value}");
    if (writes.size() > canopen::kMaxSdoWrites) {
      doc.fail("sdo_writes", "at most " + std::to_string(canopen::kMaxSdoWrites) + " writes (" +
                                 std::to_string(writes.size()) + " given)");
    }
    for (std::size_t i = 0; i < writes.size(); ++i) {
      const MapReader w = doc.map_at(writes[i], "sdo_writes[" + std::to_string(i) + "]");
      canopen::SdoWrite sw;
      sw.index = static_cast<std::uint16_t>(integer_in(w, "index", 0x1000, 0xFFFF, {}, true));
      if (sw.index == 0x6060 || sw.index == 0x1017) {
        w.fail("index", sw.index == 0x6060
                            ? "another object (the master writes 0x6060 = 10, CST, itself)"
                            : "another object (the master writes 0x1017 from heartbeat_ms)");
      }
      sw.subindex = static_cast<std::uint8_t>(integer_in(w, "subindex", 0, 255, 0));
      sw.size = static_cast<std::uint8_t>(integer_in(w, "size", 1, 4));
      const int bits = 8 * sw.size;
      const std::int64_t lo = -(std::int64_t{1} << (bits - 1));
      const std::int64_t hi = (std::int64_t{1} << bits) - 1;
      const std::int64_t v = integer_in(w, "value", lo, hi);
      // A negative value: its two's complement in `size` bytes.
      sw.value = static_cast<std::uint32_t>(static_cast<std::uint64_t>(v) &
                                            ((std::uint64_t{1} << bits) - 1));
      w.finish();
      p.sdo_writes.push_back(sw);
    }
  }

  const YAML::Node mapping = doc.raw("pdo_mapping");
  const std::string mapping_what = "default, or a mapping {rpdo1: [...], tpdo1: [...]}";
  if (mapping.IsDefined() && !mapping.IsNull()) {
    if (mapping.IsScalar()) {
      if (mapping.Scalar() != "default") doc.fail("pdo_mapping", mapping_what);
    } else if (mapping.IsMap()) {
      const MapReader m = doc.map("pdo_mapping");
      p.pdo_mapping.configure = true;
      p.pdo_mapping.rpdo1 = read_mapping(m, "rpdo1", true);
      p.pdo_mapping.tpdo1 = read_mapping(m, "tpdo1", false);
      m.finish();
    } else {
      doc.fail("pdo_mapping", mapping_what);
    }
  }

  if (auto t = doc.optional_map("timeouts")) {
    constexpr std::int64_t kMs = 1'000'000;
    canopen::NodeTimeouts& to = p.timeouts;
    to.boot_up_ns = kMs * integer_in(*t, "boot_up_ms", 1, 600000, to.boot_up_ns / kMs);
    to.sdo_ns = kMs * integer_in(*t, "sdo_ms", 1, 600000, to.sdo_ns / kMs);
    to.state_step_ns = kMs * integer_in(*t, "state_step_ms", 1, 600000, to.state_step_ns / kMs);
    t->finish();
  }
  if (doc.has("eds")) {
    d.eds_path = doc.path_value("eds");
    try {
      d.eds = std::make_shared<const canopen::Eds>(canopen::load_eds(d.eds_path));
    } catch (const canopen::EdsError& e) {
      doc.fail("eds", std::string("a readable CiA 306 EDS (") + e.what() + ")");
    }
  }
  doc.finish();
  try {
    canopen::validate(p);  // every rule is checked above; this is the master's own word
  } catch (const std::invalid_argument& e) {
    throw ConfigError(doc.file() + ": " + e.what());
  }
  return d;
}

}  // namespace

DriveFile read_drive_file(const YAML::Node& root, const std::string& path) {
  DriveFile d = read(MapReader::document(root, path));
  d.source = path;
  return d;
}

DriveFile load_drive_file(const std::string& path, const std::vector<std::string>& sets) {
  YAML::Node root = load_yaml_file(path);
  const Overrides overridden = apply_overrides(root, sets);
  DriveFile d = read(MapReader::document(root, path, overridden));
  d.source = path;
  return d;
}

canopen::DriveDeviceConfig emulated_device_config(const DriveFile& f, std::uint8_t master_node,
                                                  std::uint16_t master_consumer_ms) {
  try {
    return bench::emulated_device_config(f.bus_node(), master_node, master_consumer_ms);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(f.source + ": the emulated drive cannot be this drive: " + e.what());
  }
}

}  // namespace wtsim::config
