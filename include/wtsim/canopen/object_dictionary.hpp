#pragma once
// A CANopen object dictionary (CiA 301 §7.4): the device's data, addressed by a 16-bit index and
// an 8-bit subindex, each entry with a data type, an access type, a PDO-mappable flag, optional
// limits, a default value and a name (the EDS's ParameterName, CiA 306).
//
//   - Objects (CiA 301 §7.4.3): VAR (0x7) is one value at subindex 0; ARRAY (0x8, all entries of
//     one type) and RECORD (0x9, entries of any type) hold sub0 = the highest subindex supported
//     (UNSIGNED8, read-only unless given explicitly) and entries 1..sub0.
//   - Data types (CiA 301 §7.1.6, Table 44): BOOLEAN 0x0001, INTEGER8/16/32 0x0002..0x0004,
//     UNSIGNED8/16/32 0x0005..0x0007, REAL32 0x0008, VISIBLE_STRING 0x0009, DOMAIN 0x000F. All
//     numbers are little-endian on the bus and in the storage here.
//   - Access (CiA 306 AccessType): ro and const refuse an SDO write (0x06010002), wo refuses an
//     SDO read (0x06010001); rw, rww (mappable to an RPDO) and rwr (to a TPDO) take both.
//
// Two ways in:
//   - the device's own code: get/set/set_string/bytes/set_bytes bypass the access rights, the
//     limits and the write hook; only the type must match (0x06070010 otherwise);
//   - the bus (SDO server, PDO): sdo_read/sdo_write enforce existence (0x06020000, 0x06090011),
//     access, length (0x06070012 too high, 0x06070013 too low), range (0x06090031 too high,
//     0x06090032 too low, 0x06090030 a BOOLEAN other than 0/1) and then the entry's write hook.
//
// Storage: every entry's bytes live in one buffer sized while the dictionary is built. Building
// (add_*, set_write_hook) allocates and throws std::invalid_argument on a malformed or duplicate
// entry; everything else is real-time safe: no allocation, no exception, a binary search per
// access by index and subindex (none through a handle, found once: see handle()). Views
// (entries(), objects(), bytes()) stay valid once building has finished.

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace wtsim::canopen {

// CiA 301 §7.2.4.3.17 (Table 22): the SDO abort codes this layer uses.
namespace abort_code {
inline constexpr std::uint32_t kNone = 0;
inline constexpr std::uint32_t kToggleBit = 0x05030000;         // toggle bit not alternated
inline constexpr std::uint32_t kTimeout = 0x05040000;           // SDO protocol timed out
inline constexpr std::uint32_t kCommandSpecifier = 0x05040001;  // command specifier not valid
inline constexpr std::uint32_t kOutOfMemory = 0x05040005;
inline constexpr std::uint32_t kReadWriteOnly = 0x06010001;  // read of a write-only object
inline constexpr std::uint32_t kWriteReadOnly = 0x06010002;  // write to a read-only object
inline constexpr std::uint32_t kNoObject = 0x06020000;       // object does not exist
inline constexpr std::uint32_t kNotMappable = 0x06040041;    // object cannot be mapped to a PDO
inline constexpr std::uint32_t kPdoLength = 0x06040042;      // mapped objects exceed PDO length
inline constexpr std::uint32_t kParamIncompatible = 0x06040043;
inline constexpr std::uint32_t kTypeLength = 0x06070010;      // data type / length does not match
inline constexpr std::uint32_t kTypeLengthHigh = 0x06070012;  // length of the parameter too high
inline constexpr std::uint32_t kTypeLengthLow = 0x06070013;   // length of the parameter too low
inline constexpr std::uint32_t kNoSubindex = 0x06090011;      // subindex does not exist
inline constexpr std::uint32_t kValueRange = 0x06090030;      // value range exceeded
inline constexpr std::uint32_t kValueHigh = 0x06090031;       // value written too high
inline constexpr std::uint32_t kValueLow = 0x06090032;        // value written too low
inline constexpr std::uint32_t kGeneral = 0x08000000;         // general error
inline constexpr std::uint32_t kCannotStore = 0x08000020;     // data cannot be stored
inline constexpr std::uint32_t kLocalControl = 0x08000021;    // because of local control
inline constexpr std::uint32_t kDeviceState = 0x08000022;     // not in the present device state
}  // namespace abort_code

// The standard's text for an abort code ("unknown abort code" otherwise). Real-time safe.
const char* abort_text(std::uint32_t code) noexcept;

enum class DataType : std::uint16_t {
  kBoolean = 0x0001,
  kInteger8 = 0x0002,
  kInteger16 = 0x0003,
  kInteger32 = 0x0004,
  kUnsigned8 = 0x0005,
  kUnsigned16 = 0x0006,
  kUnsigned32 = 0x0007,
  kReal32 = 0x0008,
  kVisibleString = 0x0009,
  kDomain = 0x000F,
};

// Bytes of a fixed-size type; 0 for VISIBLE_STRING and DOMAIN (their size is the entry's).
// Real-time safe.
std::size_t fixed_size(DataType t) noexcept;
bool is_signed(DataType t) noexcept;

enum class Access : std::uint8_t { kRo, kWo, kRw, kRww, kRwr, kConst };

// CiA 306 AccessType text: "ro", "wo", "rw", "rww", "rwr", "const". Real-time safe.
const char* to_string(Access a) noexcept;
inline bool readable(Access a) noexcept {
  return a != Access::kWo;
}
inline bool writable(Access a) noexcept {
  return a != Access::kRo && a != Access::kConst;
}

enum class ObjectType : std::uint8_t { kVar = 0x7, kArray = 0x8, kRecord = 0x9 };

// One entry as it is declared: what the EDS says about it.
struct EntrySpec {
  std::uint8_t subindex = 0;
  std::string name;  // ParameterName
  DataType type = DataType::kUnsigned32;
  Access access = Access::kRo;
  bool pdo_mappable = false;
  std::int64_t default_value = 0;  // integer and BOOLEAN types
  float default_real = 0.0f;       // REAL32
  std::string default_string;      // VISIBLE_STRING, DOMAIN
  std::size_t capacity = 0;        // VISIBLE_STRING/DOMAIN bytes; 0: the default's length
  bool node_id_relative = false;   // the default is $NODEID + default_value (e.g. a COB-ID)
  std::optional<std::int64_t> low_limit, high_limit;  // integer types: the SDO-writable range
};

// The spec of an integer entry, the fields a dictionary is usually built from; the rest as above.
inline EntrySpec entry_spec(std::string name, DataType type, Access access,
                            std::int64_t default_value = 0, bool pdo_mappable = false) {
  EntrySpec s;
  s.name = std::move(name);
  s.type = type;
  s.access = access;
  s.default_value = default_value;
  s.pdo_mappable = pdo_mappable;
  return s;
}

struct EntryInfo {
  std::uint16_t index = 0;
  EntrySpec spec;
};

struct ObjectInfo {
  std::uint16_t index = 0;
  ObjectType type = ObjectType::kVar;
  std::string name;
};

class ObjectDictionary;

// What a write hook is shown: the entry and the new value, as its little-endian bytes.
struct WriteRequest {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::span<const std::uint8_t> data;
  // The value as an unsigned number (the first up to 4 bytes, little-endian).
  std::uint32_t as_u32() const noexcept {
    std::uint32_t v = 0;
    for (std::size_t i = 0; i < data.size() && i < 4; ++i) v |= std::uint32_t{data[i]} << (8 * i);
    return v;
  }
};

// A per-entry check on a bus write (sdo_write), run after the access, length and range checks
// have passed and before the value is stored: return 0 to accept, or an abort code to refuse
// (then nothing is stored), e.g. 0x08000022 in the wrong NMT state, 0x08000020 for a store
// signature that is not "save". A plain function pointer and a context, so installing and calling
// it never allocates; it runs on the cyclic path and must not allocate or throw. The dictionary
// passed in is the one being written (still holding the old value).
struct WriteHook {
  using Fn = std::uint32_t (*)(void* context, const ObjectDictionary& od,
                               const WriteRequest& w) noexcept;
  Fn fn = nullptr;
  void* context = nullptr;
};

template <class T>
struct DataTypeOf;
template <>
struct DataTypeOf<bool> {
  static constexpr DataType value = DataType::kBoolean;
};
template <>
struct DataTypeOf<std::int8_t> {
  static constexpr DataType value = DataType::kInteger8;
};
template <>
struct DataTypeOf<std::int16_t> {
  static constexpr DataType value = DataType::kInteger16;
};
template <>
struct DataTypeOf<std::int32_t> {
  static constexpr DataType value = DataType::kInteger32;
};
template <>
struct DataTypeOf<std::uint8_t> {
  static constexpr DataType value = DataType::kUnsigned8;
};
template <>
struct DataTypeOf<std::uint16_t> {
  static constexpr DataType value = DataType::kUnsigned16;
};
template <>
struct DataTypeOf<std::uint32_t> {
  static constexpr DataType value = DataType::kUnsigned32;
};
template <>
struct DataTypeOf<float> {
  static constexpr DataType value = DataType::kReal32;
};

class ObjectDictionary {
 public:
  // node_id 1..127: the value of $NODEID in node-relative defaults. Throws std::invalid_argument.
  explicit ObjectDictionary(std::uint8_t node_id);
  // Not copyable (write hooks and PDOs refer to one dictionary); moving is for building only,
  // before a PDO or SDO server is bound to it.
  ObjectDictionary(const ObjectDictionary&) = delete;
  ObjectDictionary& operator=(const ObjectDictionary&) = delete;
  ObjectDictionary(ObjectDictionary&&) = default;
  ObjectDictionary& operator=(ObjectDictionary&&) = default;

  // ---- building (configuration: allocates, throws std::invalid_argument) ----
  // A VAR object at `index` with its one entry at subindex 0 (spec.subindex must be 0); the
  // object's name is the entry's.
  void add_var(std::uint16_t index, EntrySpec spec);
  // An ARRAY or RECORD object; sub0 (UNSIGNED8 ro "Highest sub-index supported") is created and
  // follows the highest entry added, unless add_entry gives subindex 0 itself.
  void add_object(std::uint16_t index, ObjectType type, std::string name);
  // An entry of an ARRAY/RECORD added with add_object. Every entry of an ARRAY has one type.
  void add_entry(std::uint16_t index, EntrySpec spec);
  // Installs the hook on one entry, or on every entry of an object.
  void set_write_hook(std::uint16_t index, std::uint8_t subindex, WriteHook hook);
  void set_write_hook(std::uint16_t index, WriteHook hook);

  // ---- queries (real-time safe) ----
  std::uint8_t node_id() const noexcept { return node_id_; }
  // Entries sorted by (index, subindex); objects sorted by index.
  std::span<const EntryInfo> entries() const noexcept { return entries_; }
  std::span<const ObjectInfo> objects() const noexcept { return objects_; }
  const EntryInfo* find(std::uint16_t index, std::uint8_t subindex) const noexcept;
  const ObjectInfo* find_object(std::uint16_t index) const noexcept;
  // 0 when the entry exists; else 0x06020000 (no such object) or 0x06090011 (no such subindex).
  std::uint32_t check_exists(std::uint16_t index, std::uint8_t subindex) const noexcept;
  // The largest entry's storage in bytes (what an SDO server must buffer).
  std::size_t max_entry_size() const noexcept { return max_entry_size_; }
  // The bytes an entry can hold: the type's size, or a string's/domain's capacity.
  std::size_t capacity(std::uint16_t index, std::uint8_t subindex) const noexcept;

  // ---- the device's own access: no access rights, limits or hook (real-time safe) ----
  // The type T must be the entry's (bool, std::int8_t .. std::uint32_t, float): 0x06070010 else.
  template <class T>
  std::uint32_t get(std::uint16_t index, std::uint8_t subindex, T& out) const noexcept {
    std::uint32_t raw = 0;
    const std::uint32_t code = get_number(index, subindex, DataTypeOf<T>::value, raw);
    if (code == abort_code::kNone) out = from_raw<T>(raw);
    return code;
  }
  // The value, or T{} when the entry is missing or of another type.
  template <class T>
  T value(std::uint16_t index, std::uint8_t subindex) const noexcept {
    T v{};
    (void)get(index, subindex, v);
    return v;
  }
  template <class T>
  std::uint32_t set(std::uint16_t index, std::uint8_t subindex, T v) noexcept {
    return set_number(index, subindex, DataTypeOf<T>::value, to_raw(v));
  }
  // VISIBLE_STRING (or DOMAIN) entries: empty view when missing or not a string.
  std::string_view get_string(std::uint16_t index, std::uint8_t subindex) const noexcept;
  // 0x06070012 when longer than the entry's capacity.
  std::uint32_t set_string(std::uint16_t index, std::uint8_t subindex, std::string_view s) noexcept;
  // The current bytes of any entry (little-endian numbers); empty when missing.
  std::span<const std::uint8_t> bytes(std::uint16_t index, std::uint8_t subindex) const noexcept;
  // Raw store: the length must be the type's size (at most the capacity for strings/domains).
  std::uint32_t set_bytes(std::uint16_t index, std::uint8_t subindex,
                          std::span<const std::uint8_t> data) noexcept;
  // Every entry with index in [first, last] back to its default (NMT reset node: all; reset
  // communication: 0x1000..0x1FFF).
  void restore_defaults(std::uint16_t first = 0x0000, std::uint16_t last = 0xFFFF) noexcept;

  // ---- the device's own access to an entry found once: no search (real-time safe) ----
  // A numeric entry as handle() found it, for a cyclic path that reads or writes the same entries
  // every time (a drive's statusword, a PDO's mapping). An entry's bytes never move, so a handle
  // stays good for the dictionary's life; take it once the entry's object is complete (an
  // ARRAY/RECORD whose sub0 add_entry() gives replaces the automatic one). The accessors answer
  // as those by index and subindex do: a missing entry reads T{} and is not written.
  struct Handle {
    std::uint32_t offset = 0;           // into the values
    DataType type = DataType::kDomain;  // (missing: kDomain, which no number matches)
    std::uint8_t size = 0;              // bytes of a number; 0 for a string or domain
    bool found = false;                 // the entry exists
  };
  Handle handle(std::uint16_t index, std::uint8_t subindex) const noexcept;
  // As value(index, subindex): T{} when missing or of another type.
  template <class T>
  T value(Handle h) const noexcept {
    if (h.type != DataTypeOf<T>::value) return T{};
    if constexpr (std::endian::native == std::endian::little && !std::is_same_v<T, bool>) {
      T v;  // the storage is little-endian: the host's own bytes
      std::memcpy(&v, values_.data() + h.offset, sizeof v);
      return v;
    } else {
      return from_raw<T>(load_raw(values_.data() + h.offset, raw_size<T>()));
    }
  }
  // As set(index, subindex, v): 0, or 0x06020000 (missing) / 0x06070010 (another type).
  template <class T>
  std::uint32_t set(Handle h, T v) noexcept {
    if (h.type != DataTypeOf<T>::value) {
      return h.found ? abort_code::kTypeLength : abort_code::kNoObject;
    }
    if constexpr (std::endian::native == std::endian::little && !std::is_same_v<T, bool>) {
      std::memcpy(values_.data() + h.offset, &v, sizeof v);
    } else {
      store_raw(values_.data() + h.offset, raw_size<T>(), to_raw(v));
    }
    return abort_code::kNone;
  }
  // A number's bytes (little-endian), as bytes(index, subindex); empty when missing or not a
  // number.
  std::span<const std::uint8_t> bytes(Handle h) const noexcept {
    return {values_.data() + h.offset, h.found ? h.size : std::size_t{0}};
  }
  // A number's value from its h.size bytes (little-endian), as set_bytes(index, subindex, {data,
  // h.size}) does; nothing when missing or not a number.
  void set_bytes(Handle h, const std::uint8_t* data) noexcept {
    if (h.found) std::memcpy(values_.data() + h.offset, data, h.size);
  }

  // ---- the bus's access (SDO server, RPDO): enforce the rules above (real-time safe) ----
  // Copies the value into `out` (at least capacity() bytes) and sets `size` to its length.
  std::uint32_t sdo_read(std::uint16_t index, std::uint8_t subindex, std::span<std::uint8_t> out,
                         std::size_t& size) const noexcept;
  std::uint32_t sdo_write(std::uint16_t index, std::uint8_t subindex,
                          std::span<const std::uint8_t> data) noexcept;

 private:
  struct Storage {
    std::uint32_t offset = 0;  // into values_ and defaults_
    std::uint32_t capacity = 0;
    std::uint32_t size = 0;  // current length (strings); = capacity for numbers
    std::uint32_t default_size = 0;
    WriteHook hook;
  };

  std::ptrdiff_t locate(std::uint16_t index, std::uint8_t subindex) const noexcept;
  void insert_entry(std::uint16_t index, EntrySpec spec);
  std::uint32_t get_number(std::uint16_t index, std::uint8_t subindex, DataType t,
                           std::uint32_t& raw) const noexcept;
  std::uint32_t set_number(std::uint16_t index, std::uint8_t subindex, DataType t,
                           std::uint32_t raw) noexcept;

  template <class T>
  static constexpr std::size_t raw_size() noexcept {
    return std::is_same_v<T, bool> ? 1 : sizeof(T);
  }
  static std::uint32_t load_raw(const std::uint8_t* p, std::size_t n) noexcept {
    std::uint32_t v = 0;
    for (std::size_t i = 0; i < n; ++i) v |= std::uint32_t{p[i]} << (8 * i);
    return v;
  }
  static void store_raw(std::uint8_t* p, std::size_t n, std::uint32_t v) noexcept {
    for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  template <class T>
  static T from_raw(std::uint32_t raw) noexcept {
    if constexpr (std::is_same_v<T, bool>) {
      return raw != 0;
    } else if constexpr (std::is_same_v<T, float>) {
      float f = 0.0f;
      std::memcpy(&f, &raw, sizeof f);
      return f;
    } else {
      return static_cast<T>(static_cast<std::make_unsigned_t<T>>(raw));
    }
  }
  template <class T>
  static std::uint32_t to_raw(T v) noexcept {
    if constexpr (std::is_same_v<T, bool>) {
      return v ? 1u : 0u;
    } else if constexpr (std::is_same_v<T, float>) {
      std::uint32_t r = 0;
      std::memcpy(&r, &v, sizeof r);
      return r;
    } else {
      return static_cast<std::make_unsigned_t<T>>(v);
    }
  }

  std::uint8_t node_id_;
  std::vector<ObjectInfo> objects_;
  std::vector<bool> sub0_automatic_;  // per object: sub0 follows the highest subindex
  std::vector<EntryInfo> entries_;
  std::vector<Storage> storage_;  // parallel to entries_
  std::vector<std::uint8_t> values_;
  std::vector<std::uint8_t> defaults_;
  std::size_t max_entry_size_ = 0;
};

// The objects every CiA 301 device has (CiA 301 §7.5.2), plus its name:
//   0x1000 device type (UNSIGNED32 ro; a CiA 402 drive: low 16 bits 0x0192),
//   0x1001 error register (UNSIGNED8 ro, TPDO-mappable),
//   0x1008 manufacturer device name (VISIBLE_STRING const),
//   0x1018 identity (RECORD of UNSIGNED32 ro: 1 vendor id, 2 product code, 3 revision number,
//          4 serial number).
// Building: allocates, throws std::invalid_argument.
struct DeviceIdentity {
  std::uint32_t device_type = 0;
  std::uint32_t vendor_id = 0;
  std::uint32_t product_code = 0;
  std::uint32_t revision = 0;
  std::uint32_t serial = 0;
  std::string device_name;
};
void add_identity_objects(ObjectDictionary& od, const DeviceIdentity& id);

}  // namespace wtsim::canopen
