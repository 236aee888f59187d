#include "wtsim/canopen/pdo.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace wtsim::canopen {

namespace {

constexpr std::uint32_t kCobIdFrame = 0x20000000u;  // bit 29: 29-bit CAN id
constexpr std::uint32_t kCobIdBits = 0x3FFFFFFFu;   // bits 0..29: fixed while valid

// CiA 301 §7.3.5, Table 43: COB-IDs no PDO may use.
bool restricted(std::uint32_t id) noexcept {
  return id <= 0x07F || (id >= 0x101 && id <= 0x180) || (id >= 0x581 && id <= 0x5FF) ||
         (id >= 0x601 && id <= 0x67F) || (id >= 0x6E0 && id <= 0x6FF) || id >= 0x701;
}

std::uint32_t u32_of(const WriteRequest& w) noexcept {
  return w.as_u32();
}

}  // namespace

const char* to_string(PdoStatus s) noexcept {
  switch (s) {
    case PdoStatus::kOk:
      return "ok";
    case PdoStatus::kNotValid:
      return "PDO not valid";
    case PdoStatus::kWrongId:
      return "another COB-ID";
    case PdoStatus::kTooShort:
      return "frame shorter than the mapping";
    case PdoStatus::kTooLong:
      return "frame longer than the mapping";
    case PdoStatus::kBadMapping:
      return "mapping does not resolve";
  }
  return "?";
}

bool transmission_type_supported(std::uint8_t t) noexcept {
  return (t >= 1 && t <= 240) || t == 254 || t == 255;
}

Pdo::Pdo(ObjectDictionary& od, PdoDirection dir, const PdoConfig& c)
    : od_(od),
      dir_(dir),
      number_(c.number),
      comm_(static_cast<std::uint16_t>((dir == PdoDirection::kTransmit ? 0x1800 : 0x1400) +
                                       c.number - 1)),
      map_(static_cast<std::uint16_t>((dir == PdoDirection::kTransmit ? 0x1A00 : 0x1600) +
                                      c.number - 1)) {
  const std::string name =
      std::string(dir == PdoDirection::kTransmit ? "TPDO" : "RPDO") + std::to_string(c.number);
  if (c.number < 1 || c.number > 512)
    throw std::invalid_argument(name + ": PDO number outside 1..512");
  if (c.mapping.size() > kPdoMaxEntries)
    throw std::invalid_argument(name + ": more than 8 mapping entries");
  if (!transmission_type_supported(c.transmission_type))
    throw std::invalid_argument(name + ": transmission type " +
                                std::to_string(c.transmission_type) + " not supported");

  EntrySpec cob;
  cob.subindex = 1;
  cob.name = dir == PdoDirection::kTransmit ? "COB-ID used by TPDO" : "COB-ID used by RPDO";
  cob.type = DataType::kUnsigned32;
  cob.access = Access::kRw;
  const std::uint32_t invalid_bit = c.valid ? 0u : kPdoNotValid;
  if (c.cob_id == 0) {
    if (c.number > 4)
      throw std::invalid_argument(name + ": the predefined connection set has PDOs 1..4 only");
    const std::uint32_t base =
        (dir == PdoDirection::kTransmit ? 0x180u : 0x200u) + 0x100u * (c.number - 1u);
    // A TPDO's bit 30 set: no remote request (RTR) on it, as this device answers none.
    const std::uint32_t no_rtr = dir == PdoDirection::kTransmit && !c.rtr_allowed ? kPdoNoRtr : 0u;
    cob.default_value = base | invalid_bit | no_rtr;
    cob.node_id_relative = true;
  } else {
    if (c.cob_id & ~0x7FFu) throw std::invalid_argument(name + ": COB-ID must be an 11-bit id");
    if (c.valid && restricted(c.cob_id))
      throw std::invalid_argument(name + ": COB-ID is a restricted one (CiA 301 §7.3.5)");
    cob.default_value = c.cob_id | invalid_bit |
                        (dir == PdoDirection::kTransmit && !c.rtr_allowed ? kPdoNoRtr : 0u);
  }
  EntrySpec type;
  type.subindex = 2;
  type.name = "Transmission type";
  type.type = DataType::kUnsigned8;
  type.access = Access::kRw;
  type.default_value = c.transmission_type;

  od.add_object(comm_, ObjectType::kRecord,
                dir == PdoDirection::kTransmit ? "TPDO communication parameter"
                                               : "RPDO communication parameter");
  od.add_entry(comm_, std::move(cob));
  od.add_entry(comm_, std::move(type));
  const auto u16_entry = [&](std::uint8_t sub, const char* what, std::uint16_t v) {
    EntrySpec e;
    e.subindex = sub;
    e.name = what;
    e.type = DataType::kUnsigned16;
    e.access = Access::kRw;
    e.default_value = v;
    od.add_entry(comm_, std::move(e));
  };
  if (c.inhibit_time) u16_entry(3, "Inhibit time", *c.inhibit_time);
  if (c.event_timer_ms) u16_entry(5, "Event timer", *c.event_timer_ms);

  od.add_object(
      map_, ObjectType::kRecord,
      dir == PdoDirection::kTransmit ? "TPDO mapping parameter" : "RPDO mapping parameter");
  EntrySpec count;
  count.subindex = 0;
  count.name = "Number of mapped application objects in PDO";
  count.type = DataType::kUnsigned8;
  count.access = Access::kRw;
  count.default_value = static_cast<std::int64_t>(c.mapping.size());
  count.low_limit = 0;
  count.high_limit = kPdoMaxEntries;
  od.add_entry(map_, std::move(count));
  unsigned bits = 0;
  for (std::uint8_t i = 1; i <= kPdoMaxEntries; ++i) {
    EntrySpec e;
    e.subindex = i;
    e.name = "Application object " + std::to_string(i);
    e.type = DataType::kUnsigned32;
    e.access = Access::kRw;
    if (i <= c.mapping.size()) {
      const std::uint32_t v = c.mapping[i - 1u];
      if (check_entry(v, nullptr) != abort_code::kNone)
        throw std::invalid_argument(name + ": mapping entry " + std::to_string(i) +
                                    " names no mappable object");
      bits += v & 0xFFu;
      e.default_value = v;
    }
    od.add_entry(map_, std::move(e));
  }
  if (bits > 64) throw std::invalid_argument(name + ": the mapping exceeds 64 bits");

  od.set_write_hook(comm_, WriteHook{&Pdo::on_communication_write, this});
  od.set_write_hook(map_, WriteHook{&Pdo::on_mapping_write, this});
  cob_ = od.handle(comm_, 1);
  type_ = od.handle(comm_, 2);
  count_ = od.handle(map_, 0);
  for (std::uint8_t i = 0; i < kPdoMaxEntries; ++i)
    entry_[i] = od.handle(map_, static_cast<std::uint8_t>(i + 1));
}

std::uint8_t Pdo::mapping_count() const noexcept {
  return od_.value<std::uint8_t>(count_);
}

std::uint32_t Pdo::mapping_entry(std::uint8_t k) const noexcept {
  if (k < 1 || k > kPdoMaxEntries) return 0;
  return od_.value<std::uint32_t>(entry_[k - 1]);
}

std::uint8_t Pdo::mapped_bytes() const noexcept {
  const Resolved* r = resolve();
  return r != nullptr ? r->bytes : 0;
}

std::uint32_t Pdo::check_entry(std::uint32_t v, Mapped* out) const noexcept {
  const auto index = static_cast<std::uint16_t>(v >> 16);
  const auto sub = static_cast<std::uint8_t>(v >> 8);
  const auto bits = static_cast<std::uint8_t>(v);
  const EntryInfo* e = od_.find(index, sub);
  if (!e) return abort_code::kNoObject;
  const EntrySpec& s = e->spec;
  const bool direction_ok =
      dir_ == PdoDirection::kTransmit ? readable(s.access) : writable(s.access);
  // Granularity 8, whole objects: the length must be the object's, in bits.
  if (!s.pdo_mappable || !direction_ok || bits != fixed_size(s.type) * 8)
    return abort_code::kNotMappable;
  if (out) *out = Mapped{index, sub, static_cast<std::uint8_t>(bits / 8), od_.handle(index, sub)};
  return abort_code::kNone;
}

const Pdo::Resolved* Pdo::resolve() const noexcept {
  ResolveCache& c = cache_;
  const std::uint8_t n = od_.value<std::uint8_t>(count_);
  if (n > kPdoMaxEntries) return nullptr;
  // The same record (and no entry added since): the same answer.
  bool same = c.filled && c.count == n && c.entries == od_.entries().size();
  for (std::uint8_t i = 0; i < n && same; ++i)
    same = c.raw[i] == od_.value<std::uint32_t>(entry_[i]);
  if (same) return c.ok ? &c.resolved : nullptr;
  c.filled = true;
  c.ok = false;
  c.entries = od_.entries().size();
  c.count = n;
  for (std::uint8_t i = 0; i < n; ++i) c.raw[i] = od_.value<std::uint32_t>(entry_[i]);
  Resolved& r = c.resolved;
  r = Resolved{};
  r.count = n;
  unsigned bytes = 0;
  for (std::uint8_t i = 0; i < n; ++i) {
    if (check_entry(c.raw[i], &r.entry[i]) != abort_code::kNone) return nullptr;
    bytes += r.entry[i].bytes;
  }
  if (bytes > 8) return nullptr;
  r.bytes = static_cast<std::uint8_t>(bytes);
  c.ok = true;
  return &c.resolved;
}

std::uint32_t Pdo::on_communication_write(void* self, const ObjectDictionary& od,
                                          const WriteRequest& w) noexcept {
  const Pdo& p = *static_cast<const Pdo*>(self);
  if (w.subindex == 1) {
    const std::uint32_t v = u32_of(w);
    const std::uint32_t cur = od.value<std::uint32_t>(p.comm_, 1);
    const bool now_valid = (cur & kPdoNotValid) == 0;
    const bool next_valid = (v & kPdoNotValid) == 0;
    if (v & kCobIdFrame) return abort_code::kValueRange;  // 29-bit ids: not supported
    if (v & 0x1FFFF800u) return abort_code::kValueRange;  // an 11-bit id only
    if (now_valid && next_valid && (v & kCobIdBits) != (cur & kCobIdBits))
      return abort_code::kValueRange;  // CiA 301: bits 0..29 fixed while the PDO exists
    if (next_valid && restricted(v & 0x7FFu)) return abort_code::kValueRange;
    return abort_code::kNone;
  }
  if (w.subindex == 2) {
    const auto t = static_cast<std::uint8_t>(u32_of(w));
    return transmission_type_supported(t) ? abort_code::kNone : abort_code::kValueRange;
  }
  return abort_code::kNone;
}

std::uint32_t Pdo::on_mapping_write(void* self, const ObjectDictionary& od,
                                    const WriteRequest& w) noexcept {
  const Pdo& p = *static_cast<const Pdo*>(self);
  if (!p.remapping_allowed_) return abort_code::kDeviceState;  // not pre-operational
  if (p.valid()) return abort_code::kValueRange;               // step 1 not done
  const std::uint32_t v = u32_of(w);
  if (w.subindex == 0) {
    // Step 4: the count; every entry up to it must resolve, and fit in 64 bits.
    unsigned bits = 0;
    for (std::uint32_t i = 1; i <= v && i <= kPdoMaxEntries; ++i) {
      const std::uint32_t e = od.value<std::uint32_t>(p.map_, static_cast<std::uint8_t>(i));
      if (p.check_entry(e, nullptr) != abort_code::kNone) return abort_code::kNotMappable;
      bits += e & 0xFFu;
    }
    return bits > 64 ? abort_code::kPdoLength : abort_code::kNone;
  }
  // Step 3: an entry, only while the count is 0.
  if (od.value<std::uint8_t>(p.map_, 0) != 0) return abort_code::kValueRange;
  if (v == 0) return abort_code::kNone;
  return p.check_entry(v, nullptr);
}

// ---------------------------------------------------------------------------------------------

PdoStatus Tpdo::pack(can::Frame& out) const noexcept {
  if (!valid()) return PdoStatus::kNotValid;
  const Resolved* r = resolve();
  if (r == nullptr) return PdoStatus::kBadMapping;
  out = can::Frame{};
  out.id = cob_id();
  out.len = r->bytes;
  std::uint8_t* dst = out.data;
  for (std::uint8_t i = 0; i < r->count; ++i) {
    const auto b = od_.bytes(r->entry[i].value);
    std::copy(b.begin(), b.end(), dst);
    dst += b.size();
  }
  return PdoStatus::kOk;
}

bool Tpdo::on_sync(can::Frame& out) noexcept {
  const std::uint8_t t = transmission_type();
  if (t != counted_type_) {  // a new transmission type restarts the count
    counted_type_ = t;
    syncs_ = 0;
  }
  if (!valid() || !synchronous()) {
    syncs_ = 0;
    return false;
  }
  // Type n: send at every n-th SYNC.
  if (++syncs_ < t) return false;
  syncs_ = 0;
  return pack(out) == PdoStatus::kOk;
}

// ---------------------------------------------------------------------------------------------

PdoStatus Rpdo::unpack(const can::Frame& in) noexcept {
  if (!valid()) return PdoStatus::kNotValid;
  const Resolved* r = resolve();
  if (r == nullptr) return PdoStatus::kBadMapping;
  if (in.len != r->bytes) {
    ++length_errors_;
    return in.len < r->bytes ? PdoStatus::kTooShort : PdoStatus::kTooLong;
  }
  const std::uint8_t* src = in.data;
  for (std::uint8_t i = 0; i < r->count; ++i) {
    od_.set_bytes(r->entry[i].value, src);
    src += r->entry[i].bytes;
  }
  return PdoStatus::kOk;
}

PdoStatus Rpdo::on_frame(const can::Frame& in) noexcept {
  if (in.id != cob_id()) return PdoStatus::kWrongId;
  if (!valid()) return PdoStatus::kNotValid;
  if (!synchronous()) return unpack(in);
  // Synchronous: check now, actuate at the next SYNC.
  const Resolved* r = resolve();
  if (r == nullptr) return PdoStatus::kBadMapping;
  if (in.len != r->bytes) {
    ++length_errors_;
    return in.len < r->bytes ? PdoStatus::kTooShort : PdoStatus::kTooLong;
  }
  held_ = in;
  pending_ = true;
  return PdoStatus::kOk;
}

bool Rpdo::on_sync() noexcept {
  if (!pending_) return false;
  pending_ = false;
  return unpack(held_) == PdoStatus::kOk;
}

}  // namespace wtsim::canopen
