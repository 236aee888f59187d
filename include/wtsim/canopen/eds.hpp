#pragma once
// An electronic data sheet (CiA 306 v1.3), the INI text a CANopen master or tool loads to know a
// device's object dictionary, written from the dictionary itself, so the two cannot disagree.
//
//   [FileInfo]         FileName, FileVersion, FileRevision, EDSVersion=4.0, Description,
//                      CreationTime/Date, CreatedBy, ModificationTime/Date, ModifiedBy
//   [DeviceInfo]       VendorName/Number, ProductName/Number, RevisionNumber, OrderCode,
//                      BaudRate_10 .. BaudRate_1000 (0/1), SimpleBootUpMaster=0,
//                      SimpleBootUpSlave=1, Granularity=8 (whole bytes in PDOs),
//                      DynamicChannelsSupported=0, GroupMessaging=0, NrOfRXPDO, NrOfTXPDO
//                      (objects 0x1400.. / 0x1800.. present), LSS_Supported=0
//   [DummyUsage]       Dummy0001..Dummy0007=0 (no dummy mapping)
//   [MandatoryObjects] 0x1000, 0x1001, 0x1018; [OptionalObjects] the other 0x1000..0x1FFF and
//                      0x6000..0xFFFF; [ManufacturerObjects] 0x2000..0x5FFF: each
//                      SupportedObjects=N, then 1=0x1000, 2=0x1001, ...
//   [1018]             ParameterName, ObjectType (0x7 VAR: also DataType, AccessType,
//                      DefaultValue, PDOMapping, LowLimit/HighLimit when set; 0x8/0x9: SubNumber,
//                      the number of sub-entries), and per entry [1018sub0], [1018sub1], ...
//                      (subindex in hex) with ParameterName, ObjectType=0x7, DataType,
//                      AccessType, DefaultValue, PDOMapping (and limits).
//
// Values: unsigned numbers in hex (0x...), signed in decimal, REAL32 as a decimal float, strings
// as they are; a node-relative default as $NODEID+0x180. Not real-time code: it allocates.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "wtsim/canopen/object_dictionary.hpp"

namespace wtsim::canopen {

struct EdsInfo {
  std::string file_name = "device.eds";
  unsigned file_version = 1;
  unsigned file_revision = 0;
  std::string description;
  std::string created_by;
  // CiA 306 formats; passed in (the writer reads no clock): mm-dd-yyyy and hh:mm(AM|PM).
  std::string creation_date = "01-01-2025";
  std::string creation_time = "12:00PM";
  std::string vendor_name;
  std::uint32_t vendor_number = 0;
  std::string product_name;
  std::uint32_t product_number = 0;
  std::uint32_t revision_number = 0;
  std::string order_code;
  // Supported bit rates in kbit/s, of 10, 20, 50, 125, 250, 500, 800, 1000.
  std::vector<unsigned> baud_rates_kbit = {125, 250, 500, 1000};
};

// The EDS text of `od`. Throws std::invalid_argument when 0x1000, 0x1001 or 0x1018 is missing
// (CiA 306's mandatory objects), a baud rate is not one of the standard's, or a name or string
// default holds a line break.
std::string write_eds(const ObjectDictionary& od, const EdsInfo& info);

}  // namespace wtsim::canopen

namespace wtsim::canopen {

// ---- Reading an EDS (CiA 306 v1.3) ----
//
// The reader takes any CiA 306 EDS, not only wtsim's own: sections and keys are case-insensitive,
// ';' starts a comment line, [DeviceInfo], [MandatoryObjects]/[OptionalObjects]/
// [ManufacturerObjects] (SupportedObjects=N, 1=0x1000, ...) list the objects, each object is a
// section [1018] with its sub-entries [1018sub0] ... (subindex in hex), and CompactSubObj=N
// (CiA 306 §4.5.2.3) declares entries 1..N of an ARRAY from the object's own keys. Numbers are
// decimal, 0x hexadecimal or 0 octal (CiA 306 §4.6.3); a DefaultValue may be $NODEID-relative
// ("$NODEID+0x180", "0x180+$NODEID"). Not real-time code: it allocates and throws.
//
// In detail:
//   - Lines: blank, ';' comment, [section] or key=value (split at the first '='); leading and
//     trailing white space and CR are trimmed, a UTF-8 byte order mark is skipped. A section or
//     a key within a section given twice is an error.
//   - The objects are exactly those the three lists name (a list absent is empty); a section
//     named like an object that no list names is ignored. Each list's keys are SupportedObjects
//     and 1..N (decimal), no other; an object listed twice is an error.
//   - ObjectType 0x7 (VAR, also when absent), 0x8 (ARRAY), 0x9 (RECORD); 0x2 (DOMAIN) and 0x5
//     (DEFTYPE) are read as a VAR (they need a DataType like one); any other is refused. A VAR
//     and every sub-entry need DataType and AccessType; a sub-entry's ObjectType, if given, must
//     be 0x7. An ARRAY/RECORD's SubNumber, if given, must count its [XXXXsubN] sections; a
//     sub-section of a VAR, or sub-sections beside CompactSubObj, are errors.
//   - CompactSubObj=N (1..254, an ARRAY only): sub0 is UNSIGNED8 ro "Highest sub-index
//     supported" with default N; entries 1..N take the object's DataType, AccessType,
//     DefaultValue, PDOMapping and limits, named "<ParameterName><i>" (i decimal) unless
//     [XXXXName] names them (NrOfEntries=K, then i=name); [XXXXValue] (i=value) overrides a
//     default.
//   - Integer defaults and limits (BOOLEAN, INTEGERn, UNSIGNEDn, n up to 64) must fit their type;
//     a signed type may be written as its two's complement (0xFF85 for an INTEGER16 -123), which
//     is read as the negative value; an UNSIGNED64 above INT64_MAX is kept as its bits. A limit
//     cannot be $NODEID-relative. REAL32/REAL64 defaults are decimal (or 0x and the IEEE bits)
//     and kept as text; strings, domains and other types keep the text unchecked. Limits of
//     non-integer types are not kept. An empty DefaultValue is no default.
//   - Keys the reader does not use (ObjFlags, Denotation, ParameterValue, ...) are ignored.
//   - [FileInfo]/[DeviceInfo] keys absent read as empty or 0 (no baud rate); a [DeviceInfo]
//     number must be a plain number, BaudRate_N 0 or 1.

// One entry as the EDS declares it.
struct EdsEntry {
  std::uint8_t subindex = 0;
  std::string name;               // ParameterName
  std::uint16_t data_type = 0;    // the CiA 301 code as written (0x0007 UNSIGNED32, ...)
  Access access = Access::kRo;    // AccessType
  bool pdo_mapping = false;       // PDOMapping
  std::string default_text;       // DefaultValue as written (trimmed; "" when absent)
  bool node_id_relative = false;  // DefaultValue holds $NODEID
  // The integer default ($NODEID term excluded), for the integer and BOOLEAN types; nullopt when
  // DefaultValue is empty or absent (not 0) and for every other type.
  std::optional<std::int64_t> default_number;
  std::optional<std::int64_t> low_limit, high_limit;  // LowLimit / HighLimit when given
  int line = 0;                                       // the line of its section, for messages
};

struct EdsObject {
  std::uint16_t index = 0;
  ObjectType type = ObjectType::kVar;
  std::string name;
  std::vector<EdsEntry> entries;  // sorted by subindex; a VAR has one, at subindex 0
  int line = 0;
};

struct Eds {
  std::string source;                   // the file name given to the reader, for messages
  EdsInfo info;                         // [FileInfo] and [DeviceInfo] as read
  unsigned nr_rxpdo = 0, nr_txpdo = 0;  // [DeviceInfo] NrOfRXPDO, NrOfTXPDO
  std::vector<EdsObject> objects;       // sorted by index

  const EdsObject* find(std::uint16_t index) const noexcept;
  const EdsEntry* find(std::uint16_t index, std::uint8_t subindex) const noexcept;
  // The integer default of an entry, with $NODEID taken as `node`; nullopt when the entry is
  // missing or has no integer default.
  std::optional<std::int64_t> default_integer(std::uint16_t index, std::uint8_t subindex,
                                              std::uint8_t node) const noexcept;
};

// A malformed EDS: the message is "SOURCE:LINE: what was found, what was expected".
struct EdsError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Throws EdsError. An object listed but without its section, a section without DataType (a VAR
// or sub-entry) or ObjectType it cannot read, a subindex given twice, a number it cannot read:
// each is an error naming the line.
Eds read_eds(std::string_view text, const std::string& source);
// read_eds of a file's contents; throws EdsError naming the path when it cannot be read.
Eds load_eds(const std::string& path);

// The capacity entry_spec gives a VISIBLE_STRING/DOMAIN that is writable or has an empty
// default (at least the default's length): an EDS says nothing about a string's size.
inline constexpr std::size_t kEdsStringCapacity = 32;

// The entry as the object dictionary declares it, for building a dictionary from an EDS:
// nullopt for a data type the dictionary cannot hold (it holds CiA 301's BOOLEAN, INTEGER8..32,
// UNSIGNED8..32, REAL32, VISIBLE_STRING and DOMAIN; OCTET_STRING is held as DOMAIN, its text as
// the bytes). Name, access, PDO mapping and subindex as read; integer types: default_value =
// default_number (0 when none), node_id_relative, limits; REAL32: default_real from the text (0
// when empty); strings/domains: default_string = the text, capacity kEdsStringCapacity or the
// default's length when larger if writable or the default is empty, else 0 (the default's
// length). The ObjectDictionary refuses what it cannot hold (e.g. a PDO-mappable string).
std::optional<EntrySpec> entry_spec(const EdsEntry& e);

}  // namespace wtsim::canopen
