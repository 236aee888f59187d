#pragma once
// Commissioning a drive: what is known about one CiA 402 drive (DriveFacts, from its EDS or from
// the drive itself over SDO), and the draft drive file written from it (config/drives/*.yaml,
// read by load_drive_file). One writer for both sources: `wtsim drive from-eds` and `wtsim drive
// probe` give the same draft for the same facts.
//
// The draft's choices (each explained in a comment of the draft, and in DriveDraft::summary):
//   - pdo_mapping: `default` when the drive's own RPDO1 and TPDO1 are exactly the master's
//     default layout (canopen::kDefaultRpdo1Mapping / kDefaultTpdo1Mapping, in that order, valid,
//     on 0x200/0x180 + node id, transmission type 1), else the explicit remap to that layout
//     (0x6077 left out of TPDO1 when the drive has no 0x6077), with the reason;
//   - every other RPDO/TPDO (2..4) valid by default made not valid by an sdo_writes entry
//     (COB-ID | 0x80000000), so it neither loads the bus nor writes the drive's objects;
//   - velocity_unit_rpm 10^e with verify_velocity_unit when 0x60A9 is 10^e min^-1 (e in -6..3,
//     canopen::si_unit_velocity_rpm), else 1 with a comment: the unit could not be told;
//   - rated_torque_nm = 0x6076 / 1000 (verify_rated_torque when 0x6076 exists); when 0x6076 is not
//     known, 1 N m and max_torque_permille 1, so an unfilled draft cannot command real torque;
//   - max_torque_permille = 0x6072 (1..32767);
//   - heartbeat_ms = 0x1017 when the drive ships one, else fallback_heartbeat_ms; the master's
//     consumer time 3 heartbeat_ms;
//   - identity = 0x1018:01/02;
//   - sdo_writes: 0x1016:01 = (master_node << 16) | master_consumer_ms when 0x1016 exists; 0x60C2
//     = period_ms x 10^-3 s when it exists; 0x6007 = 3 (quick stop) when it exists;
//   - the spin-up mode, a comment only (the schema has no spin-up keys yet): CSV (9) when 0x6502
//     has bit 8, else PV (3) when it has bit 2, else none (a start from rest would be refused).
// What could not be found becomes a commented line saying so. Not real-time code.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "wtsim/canopen/eds.hpp"
#include "wtsim/canopen/probe.hpp"

namespace wtsim::config {

// What is known of one object entry.
struct Fact {
  enum class State : std::uint8_t {
    kUnknown,  // not known whether it exists (an SDO timeout or another abort, not asked)
    kAbsent,   // it does not exist (EDS: not declared; SDO: 0x06020000 or 0x06090011)
    kPresent,  // it exists, its value is not known (EDS: no DefaultValue)
    kKnown,    // it exists with this value
  };
  State state = State::kUnknown;
  std::uint32_t value = 0;  // kKnown: a number (up to 32 bits)
  std::uint8_t size = 0;    // kKnown/kPresent: its bytes when known (0: not known)
  std::string text;         // kKnown: a VISIBLE_STRING's text
  std::string note;         // why it is unknown or absent, e.g. "SDO abort 0x08000000 (...)"

  bool known() const noexcept { return state == State::kKnown; }
  bool exists() const noexcept { return state == State::kKnown || state == State::kPresent; }
  bool absent() const noexcept { return state == State::kAbsent; }
};

// One PDO's communication (0x1400/0x1800 + n) and mapping (0x1600/0x1A00 + n) parameters.
struct PdoFacts {
  Fact cob_id;                // sub1 (bit 31: not valid)
  Fact transmission_type;     // sub2
  Fact count;                 // mapping sub0
  std::vector<Fact> entries;  // mapping sub1..count, when count is known
};

struct DriveFacts {
  std::string source;   // where the facts come from, for the draft's header ("the EDS x.eds")
  std::string command;  // the command that wrote the draft, for its header
  std::uint8_t node_id = 1;
  std::string vendor_name, product_name;  // the EDS's [DeviceInfo], when there is one

  Fact device_type;                                    // 0x1000
  Fact vendor_id, product_code, revision, serial;      // 0x1018:01..04
  Fact device_name;                                    // 0x1008 (text)
  Fact supported_modes;                                // 0x6502
  Fact rated_torque;                                   // 0x6076, mN m
  Fact si_unit_velocity;                               // 0x60A9
  Fact max_torque;                                     // 0x6072, per thousand of 0x6076
  Fact heartbeat;                                      // 0x1017, ms
  Fact consumer_heartbeat;                             // 0x1016:01
  Fact interpolation_value, interpolation_index;       // 0x60C2:01, :02
  Fact abort_connection;                               // 0x6007
  Fact quick_stop_option;                              // 0x605A
  Fact target_torque, velocity_actual, torque_actual;  // 0x6071, 0x606C, 0x6077
  std::array<PdoFacts, 4> rpdo, tpdo;
};

struct DraftOptions {
  std::uint8_t master_node = 16;              // the controller's node id (its heartbeat)
  std::uint16_t master_consumer_ms = 300;     // the drive's consumer time of it (0x1016:01)
  std::uint8_t period_ms = 40;                // the SYNC period, for 0x60C2 (1..255)
  std::uint16_t fallback_heartbeat_ms = 100;  // when the drive ships without a heartbeat
  // The drive's EDS as the draft names it (`eds:`, relative to the draft; "": not named), so
  // that the draft runs offline on the drive's twin as it is.
  std::string eds_path;
};

// The spin-up mode the facts allow (see above).
enum class SpinUpMode : std::uint8_t { kUnknown, kNone, kPv, kCsv };
SpinUpMode spin_up_mode(const DriveFacts& f) noexcept;

struct DriveDraft {
  std::string text;                  // the drive file (YAML with comments)
  std::vector<std::string> summary;  // one line per choice, "key: value: why"
  std::vector<std::string> missing;  // what could not be found, one line each
};

// Throws std::invalid_argument on options out of range.
DriveDraft draft_drive_file(const DriveFacts& f, const DraftOptions& o = {});
std::string write_drive_draft(const DriveFacts& f, const DraftOptions& o = {});

// The facts an EDS states for the drive at `node`: each entry's DefaultValue ($NODEID taken as
// node), absent when the EDS does not declare it. Vendor and product fall back to [DeviceInfo]
// when 0x1018 has no default.
DriveFacts facts_from_eds(const canopen::Eds& eds, std::uint8_t node);
// The facts a probe of the drive found (canopen::Probe's result).
DriveFacts facts_from_probe(const canopen::ProbeResult& r);

}  // namespace wtsim::config
