#include "wtsim/canopen/object_dictionary.hpp"
#include "wtsim/canopen/hex.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <utility>

namespace wtsim::canopen {

namespace {

std::string where(std::uint16_t index, std::uint8_t sub) {
  return "0x" + hex_digits(index, 4) + ":" + hex_digits(sub, 2);
}

bool is_number(DataType t) noexcept {
  return fixed_size(t) != 0;
}

bool known(DataType t) noexcept {
  switch (t) {
    case DataType::kBoolean:
    case DataType::kInteger8:
    case DataType::kInteger16:
    case DataType::kInteger32:
    case DataType::kUnsigned8:
    case DataType::kUnsigned16:
    case DataType::kUnsigned32:
    case DataType::kReal32:
    case DataType::kVisibleString:
    case DataType::kDomain:
      return true;
  }
  return false;
}

// The range an integer type can hold.
std::pair<std::int64_t, std::int64_t> type_range(DataType t) noexcept {
  switch (t) {
    case DataType::kBoolean:
      return {0, 1};
    case DataType::kInteger8:
      return {-128, 127};
    case DataType::kInteger16:
      return {-32768, 32767};
    case DataType::kInteger32:
      return {std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max()};
    case DataType::kUnsigned8:
      return {0, 0xFF};
    case DataType::kUnsigned16:
      return {0, 0xFFFF};
    case DataType::kUnsigned32:
      return {0, 0xFFFFFFFF};
    default:
      return {0, 0};
  }
}

std::uint32_t load_le(const std::uint8_t* p, std::size_t n) noexcept {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < n; ++i) v |= std::uint32_t{p[i]} << (8 * i);
  return v;
}

void store_le(std::uint8_t* p, std::size_t n, std::uint32_t v) noexcept {
  for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// The raw value of an integer type as a signed 64-bit number (sign-extended for INTEGERn).
std::int64_t as_integer(DataType t, std::uint32_t raw) noexcept {
  switch (t) {
    case DataType::kInteger8:
      return static_cast<std::int8_t>(static_cast<std::uint8_t>(raw));
    case DataType::kInteger16:
      return static_cast<std::int16_t>(static_cast<std::uint16_t>(raw));
    case DataType::kInteger32:
      return static_cast<std::int32_t>(raw);
    default:
      return raw;
  }
}

std::uint32_t mask_for(std::size_t bytes) noexcept {
  return bytes >= 4 ? 0xFFFFFFFFu : (1u << (8 * bytes)) - 1u;
}

}  // namespace

const char* abort_text(std::uint32_t code) noexcept {
  switch (code) {
    case 0x05030000:
      return "Toggle bit not alternated";
    case 0x05040000:
      return "SDO protocol timed out";
    case 0x05040001:
      return "Client/server command specifier not valid or unknown";
    case 0x05040005:
      return "Out of memory";
    case 0x06010000:
      return "Unsupported access to an object";
    case 0x06010001:
      return "Attempt to read a write only object";
    case 0x06010002:
      return "Attempt to write a read only object";
    case 0x06020000:
      return "Object does not exist in the object dictionary";
    case 0x06040041:
      return "Object cannot be mapped to the PDO";
    case 0x06040042:
      return "The number and length of the objects to be mapped would exceed PDO length";
    case 0x06040043:
      return "General parameter incompatibility reason";
    case 0x06070010:
      return "Data type does not match, length of service parameter does not match";
    case 0x06070012:
      return "Data type does not match, length of service parameter too high";
    case 0x06070013:
      return "Data type does not match, length of service parameter too low";
    case 0x06090011:
      return "Sub-index does not exist";
    case 0x06090030:
      return "Invalid value for parameter (download only)";
    case 0x06090031:
      return "Value of parameter written too high (download only)";
    case 0x06090032:
      return "Value of parameter written too low (download only)";
    case 0x08000000:
      return "General error";
    case 0x08000020:
      return "Data cannot be transferred or stored to the application";
    case 0x08000021:
      return "Data cannot be transferred or stored to the application because of local control";
    case 0x08000022:
      return "Data cannot be transferred or stored to the application because of the present "
             "device state";
    default:
      return "unknown abort code";
  }
}

std::size_t fixed_size(DataType t) noexcept {
  switch (t) {
    case DataType::kBoolean:
    case DataType::kInteger8:
    case DataType::kUnsigned8:
      return 1;
    case DataType::kInteger16:
    case DataType::kUnsigned16:
      return 2;
    case DataType::kInteger32:
    case DataType::kUnsigned32:
    case DataType::kReal32:
      return 4;
    case DataType::kVisibleString:
    case DataType::kDomain:
      return 0;
  }
  return 0;
}

bool is_signed(DataType t) noexcept {
  return t == DataType::kInteger8 || t == DataType::kInteger16 || t == DataType::kInteger32;
}

const char* to_string(Access a) noexcept {
  switch (a) {
    case Access::kRo:
      return "ro";
    case Access::kWo:
      return "wo";
    case Access::kRw:
      return "rw";
    case Access::kRww:
      return "rww";
    case Access::kRwr:
      return "rwr";
    case Access::kConst:
      return "const";
  }
  return "ro";
}

ObjectDictionary::ObjectDictionary(std::uint8_t node_id) : node_id_(node_id) {
  if (node_id < 1 || node_id > 127)
    throw std::invalid_argument("CANopen node id " + std::to_string(node_id) + " outside 1..127");
}

std::ptrdiff_t ObjectDictionary::locate(std::uint16_t index, std::uint8_t sub) const noexcept {
  const auto it = std::lower_bound(
      entries_.begin(), entries_.end(), std::pair{index, sub},
      [](const EntryInfo& e, const std::pair<std::uint16_t, std::uint8_t>& k) {
        return e.index < k.first || (e.index == k.first && e.spec.subindex < k.second);
      });
  if (it == entries_.end() || it->index != index || it->spec.subindex != sub) return -1;
  return it - entries_.begin();
}

const EntryInfo* ObjectDictionary::find(std::uint16_t index, std::uint8_t sub) const noexcept {
  const std::ptrdiff_t p = locate(index, sub);
  return p < 0 ? nullptr : &entries_[static_cast<std::size_t>(p)];
}

const ObjectInfo* ObjectDictionary::find_object(std::uint16_t index) const noexcept {
  const auto it =
      std::lower_bound(objects_.begin(), objects_.end(), index,
                       [](const ObjectInfo& o, std::uint16_t i) { return o.index < i; });
  return it == objects_.end() || it->index != index ? nullptr : &*it;
}

std::uint32_t ObjectDictionary::check_exists(std::uint16_t index, std::uint8_t sub) const noexcept {
  if (locate(index, sub) >= 0) return abort_code::kNone;
  return find_object(index) ? abort_code::kNoSubindex : abort_code::kNoObject;
}

std::size_t ObjectDictionary::capacity(std::uint16_t index, std::uint8_t sub) const noexcept {
  const std::ptrdiff_t p = locate(index, sub);
  return p < 0 ? 0 : storage_[static_cast<std::size_t>(p)].capacity;
}

void ObjectDictionary::add_var(std::uint16_t index, EntrySpec spec) {
  if (spec.subindex != 0)
    throw std::invalid_argument("VAR " + where(index, spec.subindex) + ": subindex must be 0");
  if (find_object(index))
    throw std::invalid_argument("object 0x" + hex_digits(index, 4) + " exists");
  if (index == 0) throw std::invalid_argument("object index 0x0000 is not used");
  ObjectInfo o{index, ObjectType::kVar, spec.name};
  insert_entry(index, std::move(spec));
  const auto it =
      std::lower_bound(objects_.begin(), objects_.end(), index,
                       [](const ObjectInfo& a, std::uint16_t i) { return a.index < i; });
  sub0_automatic_.insert(sub0_automatic_.begin() + (it - objects_.begin()), false);
  objects_.insert(it, std::move(o));
}

void ObjectDictionary::add_object(std::uint16_t index, ObjectType type, std::string name) {
  if (type == ObjectType::kVar)
    throw std::invalid_argument("object 0x" + hex_digits(index, 4) + ": use add_var for a VAR");
  if (find_object(index))
    throw std::invalid_argument("object 0x" + hex_digits(index, 4) + " exists");
  if (index == 0) throw std::invalid_argument("object index 0x0000 is not used");
  const auto it =
      std::lower_bound(objects_.begin(), objects_.end(), index,
                       [](const ObjectInfo& a, std::uint16_t i) { return a.index < i; });
  sub0_automatic_.insert(sub0_automatic_.begin() + (it - objects_.begin()), true);
  objects_.insert(it, ObjectInfo{index, type, std::move(name)});
  EntrySpec sub0;
  sub0.subindex = 0;
  sub0.name = "Highest sub-index supported";
  sub0.type = DataType::kUnsigned8;
  sub0.access = Access::kRo;
  insert_entry(index, std::move(sub0));
}

void ObjectDictionary::add_entry(std::uint16_t index, EntrySpec spec) {
  const auto it =
      std::lower_bound(objects_.begin(), objects_.end(), index,
                       [](const ObjectInfo& a, std::uint16_t i) { return a.index < i; });
  if (it == objects_.end() || it->index != index || it->type == ObjectType::kVar)
    throw std::invalid_argument(where(index, spec.subindex) +
                                ": add_object (ARRAY or RECORD) first");
  const std::size_t obj = static_cast<std::size_t>(it - objects_.begin());
  const std::uint8_t sub = spec.subindex;
  if (sub == 0) {
    if (spec.type != DataType::kUnsigned8)
      throw std::invalid_argument(where(index, 0) + ": sub0 of an ARRAY/RECORD is UNSIGNED8");
    if (!sub0_automatic_[obj]) throw std::invalid_argument(where(index, 0) + " exists");
    const std::ptrdiff_t p = locate(index, 0);
    entries_.erase(entries_.begin() + p);
    storage_.erase(storage_.begin() + p);  // its bytes stay unused in values_: building only
    sub0_automatic_[obj] = false;
    insert_entry(index, std::move(spec));
    return;
  }
  if (it->type == ObjectType::kArray) {
    for (const EntryInfo& e : entries_)
      if (e.index == index && e.spec.subindex != 0 && e.spec.type != spec.type)
        throw std::invalid_argument(where(index, sub) + ": every entry of an ARRAY has one type");
  }
  insert_entry(index, std::move(spec));
  if (sub0_automatic_[obj]) {
    const std::size_t p = static_cast<std::size_t>(locate(index, 0));
    const Storage& st = storage_[p];
    if (sub > values_[st.offset]) {
      values_[st.offset] = sub;
      defaults_[st.offset] = sub;
      entries_[p].spec.default_value = sub;
    }
  }
}

void ObjectDictionary::insert_entry(std::uint16_t index, EntrySpec spec) {
  const std::string at = where(index, spec.subindex);
  if (!known(spec.type)) throw std::invalid_argument(at + ": unknown data type");
  if (locate(index, spec.subindex) >= 0) throw std::invalid_argument(at + " exists");
  Storage st;
  std::vector<std::uint8_t> bytes;
  if (is_number(spec.type)) {
    const std::size_t n = fixed_size(spec.type);
    std::uint32_t raw = 0;
    if (spec.type == DataType::kReal32) {
      if (spec.node_id_relative) throw std::invalid_argument(at + ": REAL32 not node-relative");
      std::memcpy(&raw, &spec.default_real, sizeof raw);
    } else {
      const auto [lo, hi] = type_range(spec.type);
      const std::int64_t v = spec.default_value + (spec.node_id_relative ? node_id_ : 0);
      if (v < lo || v > hi) throw std::invalid_argument(at + ": default outside the type's range");
      if (spec.low_limit && (*spec.low_limit < lo || *spec.low_limit > hi))
        throw std::invalid_argument(at + ": low limit outside the type's range");
      if (spec.high_limit && (*spec.high_limit < lo || *spec.high_limit > hi))
        throw std::invalid_argument(at + ": high limit outside the type's range");
      if (spec.low_limit && spec.high_limit && *spec.low_limit > *spec.high_limit)
        throw std::invalid_argument(at + ": low limit above the high limit");
      if ((spec.low_limit && v < *spec.low_limit) || (spec.high_limit && v > *spec.high_limit))
        throw std::invalid_argument(at + ": default outside its limits");
      raw = static_cast<std::uint32_t>(v) & mask_for(n);
    }
    if (spec.type == DataType::kReal32 && (spec.low_limit || spec.high_limit))
      throw std::invalid_argument(at + ": limits are for integer types");
    bytes.resize(n);
    store_le(bytes.data(), n, raw);
    st.capacity = st.size = st.default_size = static_cast<std::uint32_t>(n);
  } else {
    if (spec.pdo_mappable) throw std::invalid_argument(at + ": a string/domain is not mappable");
    if (spec.node_id_relative || spec.low_limit || spec.high_limit)
      throw std::invalid_argument(at + ": a string/domain has no node-relative default or limits");
    const std::size_t cap = std::max(spec.capacity, spec.default_string.size());
    bytes.assign(cap, 0);
    std::copy(spec.default_string.begin(), spec.default_string.end(), bytes.begin());
    st.capacity = static_cast<std::uint32_t>(cap);
    st.size = st.default_size = static_cast<std::uint32_t>(spec.default_string.size());
  }
  st.offset = static_cast<std::uint32_t>(values_.size());
  values_.insert(values_.end(), bytes.begin(), bytes.end());
  defaults_.insert(defaults_.end(), bytes.begin(), bytes.end());
  max_entry_size_ = std::max<std::size_t>(max_entry_size_, st.capacity);
  const auto it = std::lower_bound(
      entries_.begin(), entries_.end(), std::pair{index, spec.subindex},
      [](const EntryInfo& e, const std::pair<std::uint16_t, std::uint8_t>& k) {
        return e.index < k.first || (e.index == k.first && e.spec.subindex < k.second);
      });
  const std::ptrdiff_t pos = it - entries_.begin();
  entries_.insert(it, EntryInfo{index, std::move(spec)});
  storage_.insert(storage_.begin() + pos, st);
}

void ObjectDictionary::set_write_hook(std::uint16_t index, std::uint8_t sub, WriteHook hook) {
  const std::ptrdiff_t p = locate(index, sub);
  if (p < 0) throw std::invalid_argument(where(index, sub) + ": no such entry for a hook");
  storage_[static_cast<std::size_t>(p)].hook = hook;
}

void ObjectDictionary::set_write_hook(std::uint16_t index, WriteHook hook) {
  bool any = false;
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    if (entries_[i].index != index) continue;
    storage_[i].hook = hook;
    any = true;
  }
  if (!any) throw std::invalid_argument("object 0x" + hex_digits(index, 4) + ": no such object");
}

std::uint32_t ObjectDictionary::get_number(std::uint16_t index, std::uint8_t sub, DataType t,
                                           std::uint32_t& raw) const noexcept {
  const std::ptrdiff_t p = locate(index, sub);
  if (p < 0) return check_exists(index, sub);
  const std::size_t i = static_cast<std::size_t>(p);
  if (entries_[i].spec.type != t) return abort_code::kTypeLength;
  raw = load_le(&values_[storage_[i].offset], storage_[i].capacity);
  return abort_code::kNone;
}

std::uint32_t ObjectDictionary::set_number(std::uint16_t index, std::uint8_t sub, DataType t,
                                           std::uint32_t raw) noexcept {
  const std::ptrdiff_t p = locate(index, sub);
  if (p < 0) return check_exists(index, sub);
  const std::size_t i = static_cast<std::size_t>(p);
  if (entries_[i].spec.type != t) return abort_code::kTypeLength;
  store_le(&values_[storage_[i].offset], storage_[i].capacity, raw);
  return abort_code::kNone;
}

ObjectDictionary::Handle ObjectDictionary::handle(std::uint16_t index,
                                                  std::uint8_t sub) const noexcept {
  const std::ptrdiff_t p = locate(index, sub);
  if (p < 0) return {};
  const std::size_t i = static_cast<std::size_t>(p);
  const DataType t = entries_[i].spec.type;
  return Handle{storage_[i].offset, t, static_cast<std::uint8_t>(fixed_size(t)), true};
}

std::string_view ObjectDictionary::get_string(std::uint16_t index,
                                              std::uint8_t sub) const noexcept {
  const std::ptrdiff_t p = locate(index, sub);
  if (p < 0) return {};
  const std::size_t i = static_cast<std::size_t>(p);
  if (is_number(entries_[i].spec.type)) return {};
  return {reinterpret_cast<const char*>(values_.data() + storage_[i].offset), storage_[i].size};
}

std::uint32_t ObjectDictionary::set_string(std::uint16_t index, std::uint8_t sub,
                                           std::string_view s) noexcept {
  const std::ptrdiff_t p = locate(index, sub);
  if (p < 0) return check_exists(index, sub);
  const std::size_t i = static_cast<std::size_t>(p);
  if (is_number(entries_[i].spec.type)) return abort_code::kTypeLength;
  return set_bytes(index, sub, {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()});
}

std::span<const std::uint8_t> ObjectDictionary::bytes(std::uint16_t index,
                                                      std::uint8_t sub) const noexcept {
  const std::ptrdiff_t p = locate(index, sub);
  if (p < 0) return {};
  const Storage& st = storage_[static_cast<std::size_t>(p)];
  return {values_.data() + st.offset, st.size};
}

std::uint32_t ObjectDictionary::set_bytes(std::uint16_t index, std::uint8_t sub,
                                          std::span<const std::uint8_t> data) noexcept {
  const std::ptrdiff_t p = locate(index, sub);
  if (p < 0) return check_exists(index, sub);
  const std::size_t i = static_cast<std::size_t>(p);
  Storage& st = storage_[i];
  if (is_number(entries_[i].spec.type)) {
    if (data.size() > st.capacity) return abort_code::kTypeLengthHigh;
    if (data.size() < st.capacity) return abort_code::kTypeLengthLow;
  } else if (data.size() > st.capacity) {
    return abort_code::kTypeLengthHigh;
  }
  std::uint8_t* dst = &values_[st.offset];
  std::copy(data.begin(), data.end(), dst);
  std::fill(dst + data.size(), dst + st.capacity, std::uint8_t{0});
  st.size = static_cast<std::uint32_t>(data.size());
  return abort_code::kNone;
}

void ObjectDictionary::restore_defaults(std::uint16_t first, std::uint16_t last) noexcept {
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    if (entries_[i].index < first || entries_[i].index > last) continue;
    Storage& st = storage_[i];
    std::copy_n(defaults_.begin() + st.offset, st.capacity, values_.begin() + st.offset);
    st.size = st.default_size;
  }
}

std::uint32_t ObjectDictionary::sdo_read(std::uint16_t index, std::uint8_t sub,
                                         std::span<std::uint8_t> out,
                                         std::size_t& size) const noexcept {
  const std::ptrdiff_t p = locate(index, sub);
  if (p < 0) return check_exists(index, sub);
  const std::size_t i = static_cast<std::size_t>(p);
  if (!readable(entries_[i].spec.access)) return abort_code::kReadWriteOnly;
  const Storage& st = storage_[i];
  if (out.size() < st.size) return abort_code::kOutOfMemory;
  std::copy_n(values_.begin() + st.offset, st.size, out.begin());
  size = st.size;
  return abort_code::kNone;
}

std::uint32_t ObjectDictionary::sdo_write(std::uint16_t index, std::uint8_t sub,
                                          std::span<const std::uint8_t> data) noexcept {
  const std::ptrdiff_t p = locate(index, sub);
  if (p < 0) return check_exists(index, sub);
  const std::size_t i = static_cast<std::size_t>(p);
  const EntrySpec& spec = entries_[i].spec;
  Storage& st = storage_[i];
  if (!writable(spec.access)) return abort_code::kWriteReadOnly;
  if (is_number(spec.type)) {
    // CiA 301: the length of a numeric value must be its type's.
    if (data.size() > st.capacity) return abort_code::kTypeLengthHigh;
    if (data.size() < st.capacity) return abort_code::kTypeLengthLow;
    const std::uint32_t raw = load_le(data.data(), data.size());
    if (spec.type == DataType::kBoolean && raw > 1) return abort_code::kValueRange;
    if (spec.type != DataType::kReal32) {
      const std::int64_t v = as_integer(spec.type, raw);
      if (spec.high_limit && v > *spec.high_limit) return abort_code::kValueHigh;
      if (spec.low_limit && v < *spec.low_limit) return abort_code::kValueLow;
    }
  } else if (data.size() > st.capacity) {
    return abort_code::kTypeLengthHigh;
  }
  if (st.hook.fn) {
    const std::uint32_t code = st.hook.fn(st.hook.context, *this, WriteRequest{index, sub, data});
    if (code != abort_code::kNone) return code;
  }
  std::uint8_t* dst = &values_[st.offset];
  std::copy(data.begin(), data.end(), dst);
  std::fill(dst + data.size(), dst + st.capacity, std::uint8_t{0});
  st.size = static_cast<std::uint32_t>(data.size());
  return abort_code::kNone;
}

void add_identity_objects(ObjectDictionary& od, const DeviceIdentity& id) {
  EntrySpec type;
  type.name = "Device type";
  type.type = DataType::kUnsigned32;
  type.access = Access::kRo;
  type.default_value = id.device_type;
  od.add_var(0x1000, std::move(type));

  EntrySpec error;
  error.name = "Error register";
  error.type = DataType::kUnsigned8;
  error.access = Access::kRo;
  error.pdo_mappable = true;
  od.add_var(0x1001, std::move(error));

  EntrySpec name;
  name.name = "Manufacturer device name";
  name.type = DataType::kVisibleString;
  name.access = Access::kConst;
  name.default_string = id.device_name;
  od.add_var(0x1008, std::move(name));

  od.add_object(0x1018, ObjectType::kRecord, "Identity object");
  const std::pair<const char*, std::uint32_t> subs[] = {{"Vendor-ID", id.vendor_id},
                                                        {"Product code", id.product_code},
                                                        {"Revision number", id.revision},
                                                        {"Serial number", id.serial}};
  std::uint8_t sub = 1;
  for (const auto& [text, v] : subs) {
    EntrySpec e;
    e.subindex = sub++;
    e.name = text;
    e.type = DataType::kUnsigned32;
    e.access = Access::kRo;
    e.default_value = v;
    od.add_entry(0x1018, std::move(e));
  }
}

}  // namespace wtsim::canopen
