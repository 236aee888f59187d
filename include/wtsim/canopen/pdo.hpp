#pragma once
// PDOs: unconfirmed process data, the mapped objects packed into one CAN frame (CiA 301 §7.2.2,
// §7.5.2.35..38). Each PDO has two records in the object dictionary, created by the PDO here:
//
//   communication  RPDOn 0x1400 + n - 1, TPDOn 0x1800 + n - 1 (RECORD, sub0 = 2)
//     sub1 COB-ID (u32 rw): bits 0..10 the CAN id; bit 31 set = the PDO is not valid; bit 30
//          (1: no RTR allowed; a TPDO's default has it set, as remote frames are never
//          answered) is ignored on writes; bit 29 (29-bit id) is refused (0x06090030). While the
//          PDO is valid, bits 0..29 may not change (0x06090030); a valid COB-ID must not be a
//          restricted one (CiA 301 §7.3.5: 0x000..0x07F, 0x101..0x180, 0x581..0x5FF, 0x601..0x67F,
//          0x6E0..0x6FF, 0x701..0x7FF) (0x06090030).
//     sub2 transmission type (u8 rw): 1..240 synchronous, every n-th SYNC; 254/255 event-driven
//          (the application decides when: it calls pack()). 0 (acyclic synchronous) and 241..253
//          are not supported: 0x06090030.
//   mapping        RPDOn 0x1600 + n - 1, TPDOn 0x1A00 + n - 1 (RECORD, sub0 = 8)
//     sub0 (u8 rw, 0..8, 0x06090031 above) the number of mapped objects; sub1..8 (u32 rw) each
//          (index << 16) | (subindex << 8) | length in bits.
//
// Remapping follows CiA 301 §7.5.2.36, and the hooks here enforce its order:
//   1. make the PDO not valid: set bit 31 of sub1 of the communication record;
//   2. set mapping sub0 to 0;
//   3. write the entries (only now: while sub0 != 0 or the PDO is valid, a write to an entry is
//      refused with 0x06090030, invalid value: CiA 301 names no code for it); an entry naming an
//      object that does not exist is refused with 0x06020000, one that cannot be mapped (not
//      PDO-mappable, not readable for a TPDO / not writable for an RPDO, a length other than the
//      object's, in bits: granularity 8, whole objects only) with 0x06040041; an entry of 0 is
//      accepted (unused);
//   4. set sub0 to the count: every entry 1..count must resolve (0x06040041 otherwise) and the
//      total must be at most 64 bits (0x06040042); while the PDO is valid sub0 cannot change
//      (0x06090030);
//   5. make the PDO valid again (clear bit 31).
// CiA 301 allows remapping only in pre-operational; the PDO does not know the NMT state, so the
// caller says: set_remapping_allowed(false) outside pre-operational makes every write to the
// mapping record fail with 0x08000022. Equally, PDOs flow only in operational: the caller does not
// call pack/on_frame/on_sync in the other states.
//
// A synchronous TPDO (type n) samples and sends at every n-th SYNC; a synchronous RPDO received
// after SYNC k is actuated (written into the dictionary) at SYNC k + 1; an event-driven RPDO is
// actuated on reception. An RPDO frame whose length is not the mapped length is refused and
// counted, never applied (CiA 301 would have the device send EMCY 0x8210 when too short, 0x8220
// when too long: the caller does, from the status). Received values go into the dictionary
// through the device-side access (no write hook, no limits): the application checks its inputs.
//
// Building (the constructors) allocates entries in the dictionary and throws
// std::invalid_argument; the application objects named by the default mapping must exist first.
// Everything else is real-time safe (no allocation, no exception). The hooks point at the PDO
// object, so it can be neither copied nor moved, and must outlive the dictionary's use.

#include <cstdint>
#include <optional>
#include <vector>

#include "wtsim/can/frame.hpp"
#include "wtsim/canopen/object_dictionary.hpp"

namespace wtsim::canopen {

enum class PdoDirection : std::uint8_t { kReceive, kTransmit };

inline constexpr std::uint32_t kPdoNotValid = 0x80000000u;  // COB-ID bit 31
inline constexpr std::uint32_t kPdoNoRtr = 0x40000000u;     // COB-ID bit 30: no RTR allowed
inline constexpr std::uint8_t kPdoMaxEntries = 8;
// TPDO1's COB-ID in the predefined connection set: 0x180 + node id (CiA 301 7.3.5).
inline constexpr std::uint32_t kTpdo1CobIdBase = 0x180;

// A mapping entry: (index << 16) | (subindex << 8) | length in bits.
constexpr std::uint32_t pdo_map_entry(std::uint16_t index, std::uint8_t subindex,
                                      std::uint8_t bits) {
  return std::uint32_t{index} << 16 | std::uint32_t{subindex} << 8 | bits;
}

// The transmission types a PDO here supports: 1..240 (synchronous), 254 and 255 (event-driven).
bool transmission_type_supported(std::uint8_t t) noexcept;

struct PdoConfig {
  std::uint16_t number = 1;  // n, 1..512
  // The COB-ID without bit 31; 0: the predefined connection set (n <= 4): TPDOn 0x180 +
  // 0x100 (n - 1) + node id, RPDOn 0x200 + 0x100 (n - 1) + node id, $NODEID-relative in the EDS.
  std::uint32_t cob_id = 0;
  bool valid = true;
  // A TPDO's default COB-ID has bit 30 (no RTR) set unless this is true (an EDS's default
  // without it); the bit is ignored on writes either way.
  bool rtr_allowed = false;
  std::uint8_t transmission_type = 1;
  // The communication record's sub3 inhibit time (u16 rw, 100 µs) and sub5 event timer (u16 rw,
  // ms), when given (an EDS that declares them): kept and answered, without effect (the PDO
  // here has neither an inhibit time nor an event timer).
  std::optional<std::uint16_t> inhibit_time, event_timer_ms;
  std::vector<std::uint32_t> mapping;  // at most 8 entries
};

enum class PdoStatus : std::uint8_t {
  kOk,
  kNotValid,    // the PDO is not valid (COB-ID bit 31)
  kWrongId,     // a frame of another COB-ID
  kTooShort,    // fewer bytes than mapped (refused, counted)
  kTooLong,     // more bytes than mapped (refused, counted)
  kBadMapping,  // the mapping no longer resolves (changed by the device's own code)
};
const char* to_string(PdoStatus s) noexcept;

class Pdo {
 public:
  Pdo(const Pdo&) = delete;
  Pdo& operator=(const Pdo&) = delete;

  PdoDirection direction() const noexcept { return dir_; }
  std::uint16_t number() const noexcept { return number_; }
  std::uint16_t communication_index() const noexcept { return comm_; }
  std::uint16_t mapping_index() const noexcept { return map_; }

  // From the dictionary, as it stands. Real-time safe.
  bool valid() const noexcept { return (od_.value<std::uint32_t>(cob_) & kPdoNotValid) == 0; }
  std::uint32_t cob_id() const noexcept {  // the 11-bit CAN id
    return od_.value<std::uint32_t>(cob_) & 0x7FFu;
  }
  std::uint8_t transmission_type() const noexcept { return od_.value<std::uint8_t>(type_); }
  bool synchronous() const noexcept {  // type 1..240
    const std::uint8_t t = transmission_type();
    return t >= 1 && t <= 240;
  }
  // The mapped length in bytes (0 when the mapping does not resolve). Real-time safe.
  std::uint8_t mapped_bytes() const noexcept;
  // The mapping record as it stands: sub0, and entry k (1..8; 0 outside). Real-time safe.
  std::uint8_t mapping_count() const noexcept;
  std::uint32_t mapping_entry(std::uint8_t k) const noexcept;

  // The NMT state's say on remapping: false outside pre-operational (writes to the mapping
  // record then fail with 0x08000022). Default true. Real-time safe.
  void set_remapping_allowed(bool allowed) noexcept { remapping_allowed_ = allowed; }

 protected:
  Pdo(ObjectDictionary& od, PdoDirection dir, const PdoConfig& c);
  ~Pdo() = default;

  struct Mapped {
    std::uint16_t index = 0;
    std::uint8_t subindex = 0;
    std::uint8_t bytes = 0;
    ObjectDictionary::Handle value;  // the mapped object's
  };
  struct Resolved {
    std::uint8_t count = 0;
    std::uint8_t bytes = 0;
    Mapped entry[kPdoMaxEntries];
  };
  // The current mapping, checked as a sub0 write would be; null when it does not resolve. The
  // answer is kept for as long as the mapping record and the dictionary's entries stay as they
  // were (a PDO's mapping is read every cycle and changes only by remapping). Real-time safe.
  const Resolved* resolve() const noexcept;

  ObjectDictionary& od_;

 private:
  struct ResolveCache {
    bool filled = false;
    bool ok = false;
    std::size_t entries = 0;  // the dictionary's entry count
    std::uint8_t count = 0;   // mapping sub0
    std::uint32_t raw[kPdoMaxEntries] = {};
    Resolved resolved;
  };

  // 0, or why `entry` cannot be mapped into this PDO (0x06020000, 0x06040041).
  std::uint32_t check_entry(std::uint32_t entry, Mapped* out) const noexcept;
  static std::uint32_t on_communication_write(void* self, const ObjectDictionary& od,
                                              const WriteRequest& w) noexcept;
  static std::uint32_t on_mapping_write(void* self, const ObjectDictionary& od,
                                        const WriteRequest& w) noexcept;

  PdoDirection dir_;
  std::uint16_t number_;
  std::uint16_t comm_;
  std::uint16_t map_;
  bool remapping_allowed_ = true;
  // The records' entries, found once (the constructor creates them).
  ObjectDictionary::Handle cob_, type_, count_;
  ObjectDictionary::Handle entry_[kPdoMaxEntries];
  mutable ResolveCache cache_;
};

// A transmit PDO: the device samples its mapped objects and sends them.
class Tpdo final : public Pdo {
 public:
  Tpdo(ObjectDictionary& od, const PdoConfig& c) : Pdo(od, PdoDirection::kTransmit, c) {}
  // Packs the mapped objects, in mapping order, little-endian, into `out` (id = the COB-ID,
  // len = the mapped bytes). Real-time safe.
  PdoStatus pack(can::Frame& out) const noexcept;
  // A SYNC: for transmission type n (1..240), every n-th call packs `out` and returns true (the
  // first after n SYNCs). False for an event-driven or not valid PDO. Real-time safe.
  bool on_sync(can::Frame& out) noexcept;
  // Restart the SYNC count (NMT start). Real-time safe.
  void reset() noexcept { syncs_ = 0; }

 private:
  std::uint8_t syncs_ = 0;
  std::uint8_t counted_type_ = 0;
};

// A receive PDO: the master's frame is written into the mapped objects.
class Rpdo final : public Pdo {
 public:
  Rpdo(ObjectDictionary& od, const PdoConfig& c) : Pdo(od, PdoDirection::kReceive, c) {}
  // A received frame: kWrongId when not this PDO's COB-ID (nothing counted); the length must be
  // the mapped length (else refused and counted). Event-driven: applied now; synchronous: held
  // and applied by the next on_sync(). Real-time safe.
  PdoStatus on_frame(const can::Frame& in) noexcept;
  // A SYNC: applies the frame held since the previous SYNC; true when one was applied.
  // Real-time safe.
  bool on_sync() noexcept;
  // Checks the length and writes the frame's values into the dictionary now, whatever the
  // transmission type (the id is not checked). Real-time safe.
  PdoStatus unpack(const can::Frame& in) noexcept;
  // Frames refused for their length since construction.
  std::uint32_t length_errors() const noexcept { return length_errors_; }
  // Forget a held frame (NMT stop / reset). Real-time safe.
  void reset() noexcept { pending_ = false; }

 private:
  can::Frame held_;
  bool pending_ = false;
  std::uint32_t length_errors_ = 0;
};

}  // namespace wtsim::canopen
