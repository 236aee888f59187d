// facts_from_eds (config/drive_draft.hpp): the facts an EDS states, read by canopen::read_eds.
// Apart from drive_draft.cpp so that the probe's path links without the EDS reader.

#include <algorithm>
#include <cstdio>
#include <string>

#include "wtsim/canopen/object_dictionary.hpp"
#include "wtsim/config/drive_draft.hpp"

namespace wtsim::config {
namespace {

using State = Fact::State;

std::string object_name(std::uint16_t index) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%04X", index);
  return b;
}

}  // namespace

namespace {

Fact eds_fact(const canopen::Eds& e, std::uint16_t index, std::uint8_t sub, std::uint8_t node) {
  Fact f;
  const canopen::EdsEntry* en = e.find(index, sub);
  if (en == nullptr) {
    f.state = State::kAbsent;
    f.note = e.find(index) != nullptr ? "the EDS declares " + object_name(index) +
                                            " without subindex " + std::to_string(sub)
                                      : "not in the EDS";
    return f;
  }
  const auto type = static_cast<canopen::DataType>(en->data_type);
  f.size = static_cast<std::uint8_t>(canopen::fixed_size(type));
  if (type == canopen::DataType::kVisibleString) {
    if (en->default_text.empty()) {
      f.state = State::kPresent;
      f.note = "the EDS gives no DefaultValue";
    } else {
      f.state = State::kKnown;
      f.text = en->default_text;
    }
    return f;
  }
  const std::optional<std::int64_t> v = e.default_integer(index, sub, node);
  if (!v) {
    f.state = State::kPresent;
    f.note = "the EDS gives no DefaultValue";
    return f;
  }
  f.state = State::kKnown;
  auto raw = static_cast<std::uint32_t>(static_cast<std::uint64_t>(*v));
  if (f.size >= 1 && f.size < 4) raw &= (1u << (8 * f.size)) - 1u;
  f.value = raw;
  return f;
}

void eds_pdo(const canopen::Eds& e, std::uint16_t comm, std::uint8_t node, PdoFacts& p) {
  p.cob_id = eds_fact(e, comm, 1, node);
  p.transmission_type = eds_fact(e, comm, 2, node);
  const auto map = static_cast<std::uint16_t>(comm + 0x200);
  p.count = eds_fact(e, map, 0, node);
  if (p.count.known()) {
    const std::uint32_t n = std::min<std::uint32_t>(p.count.value, 64);
    for (std::uint32_t s = 1; s <= n; ++s)
      p.entries.push_back(eds_fact(e, map, static_cast<std::uint8_t>(s), node));
  }
}

}  // namespace

DriveFacts facts_from_eds(const canopen::Eds& eds, std::uint8_t node) {
  DriveFacts f;
  f.source = "the EDS " + eds.source + " (each object's DefaultValue: the drive as it ships)";
  f.node_id = node;
  f.vendor_name = eds.info.vendor_name;
  f.product_name = eds.info.product_name;
  f.device_type = eds_fact(eds, 0x1000, 0, node);
  f.vendor_id = eds_fact(eds, 0x1018, 1, node);
  f.product_code = eds_fact(eds, 0x1018, 2, node);
  f.revision = eds_fact(eds, 0x1018, 3, node);
  f.serial = eds_fact(eds, 0x1018, 4, node);
  // [DeviceInfo] states vendor and product too (CiA 306: the same as 0x1018's).
  auto fallback = [](Fact& fact, std::uint32_t info, const char* key) {
    if (!fact.known() && info != 0) {
      fact.state = State::kKnown;
      fact.value = info;
      fact.size = 4;
      fact.note = std::string("[DeviceInfo] ") + key;
    }
  };
  fallback(f.vendor_id, eds.info.vendor_number, "VendorNumber");
  fallback(f.product_code, eds.info.product_number, "ProductNumber");
  fallback(f.revision, eds.info.revision_number, "RevisionNumber");
  f.device_name = eds_fact(eds, 0x1008, 0, node);
  f.supported_modes = eds_fact(eds, 0x6502, 0, node);
  f.rated_torque = eds_fact(eds, 0x6076, 0, node);
  f.si_unit_velocity = eds_fact(eds, 0x60A9, 0, node);
  f.max_torque = eds_fact(eds, 0x6072, 0, node);
  f.heartbeat = eds_fact(eds, 0x1017, 0, node);
  f.consumer_heartbeat = eds_fact(eds, 0x1016, 1, node);
  f.interpolation_value = eds_fact(eds, 0x60C2, 1, node);
  f.interpolation_index = eds_fact(eds, 0x60C2, 2, node);
  f.abort_connection = eds_fact(eds, 0x6007, 0, node);
  f.quick_stop_option = eds_fact(eds, 0x605A, 0, node);
  f.target_torque = eds_fact(eds, 0x6071, 0, node);
  f.velocity_actual = eds_fact(eds, 0x606C, 0, node);
  f.torque_actual = eds_fact(eds, 0x6077, 0, node);
  for (std::uint16_t n = 0; n < 4; ++n) {
    eds_pdo(eds, static_cast<std::uint16_t>(0x1400 + n), node, f.rpdo[n]);
    eds_pdo(eds, static_cast<std::uint16_t>(0x1800 + n), node, f.tpdo[n]);
  }
  return f;
}

}  // namespace wtsim::config
