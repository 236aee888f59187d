// The EDS reader (canopen::read_eds, load_eds, entry_spec) held against facts it did not make:
//   - wtsim's published config/can/wtsim-drive.eds and the canopen::DriveDevice it describes
//     (built as canopen_published_eds_test builds it): every object and entry of the device's
//     dictionary is in the read EDS with the same declaration (entry_spec field by field) and the
//     same default as the fresh dictionary holds it, and the EDS has nothing the device lacks;
//     and a dictionary of every type read back from write_eds();
//   - config/can/acme-ax35.eds, a third-party EDS written by hand from CiA 306 and CiA 402:
//     the values its vendor declares, the PDO mappings decoded by CiA 301's encoding (index,
//     subindex, length in bits) against the mapped objects, a dictionary built from it;
//   - the syntax: case, comments, CRLF, octal, $NODEID placement, CompactSubObj, and each error
//     naming the line a reader of the file would look at (found by searching the text here).

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "common.hpp"
#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/eds.hpp"
#include "wtsim/config/drive_file.hpp"

namespace wtsim {
namespace {

using canopen::Access;
using canopen::DataType;
using canopen::Eds;
using canopen::EdsEntry;
using canopen::EdsError;
using canopen::EntrySpec;
using canopen::ObjectDictionary;
using canopen::ObjectType;

using test::kSource;

std::string hex(std::uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "%04X", v);
  return b;
}

std::string where(std::uint16_t index, std::uint8_t sub) {
  return hex(index) + "sub" + std::to_string(sub);
}

using test::joined;

// The current value of an integer entry, from its little-endian bytes (sign-extended).
std::int64_t stored(const ObjectDictionary& od, std::uint16_t index, std::uint8_t sub,
                    bool is_signed) {
  const auto b = od.bytes(index, sub);
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < b.size() && i < 8; ++i) v |= std::uint64_t{b[i]} << (8 * i);
  if (is_signed && !b.empty() && b.size() < 8 && (b.back() & 0x80) != 0)
    v |= ~std::uint64_t{0} << (8 * b.size());
  return static_cast<std::int64_t>(v);
}

// The bytes a string/domain entry holds as the dictionary builds it from a spec.
std::size_t effective_capacity(const EntrySpec& s) {
  return std::max(s.capacity, s.default_string.size());
}

// Everything `od` declares against `eds`, both ways; empty when they agree.
std::vector<std::string> dictionary_vs_eds(const ObjectDictionary& od, const Eds& eds) {
  std::vector<std::string> p;
  for (const canopen::ObjectInfo& o : od.objects()) {
    const canopen::EdsObject* e = eds.find(o.index);
    if (!e) {
      p.push_back(hex(o.index) + " (" + o.name + "): in the dictionary, not in the EDS");
      continue;
    }
    if (e->type != o.type) p.push_back(hex(o.index) + ": ObjectType differs");
    if (e->name != o.name) p.push_back(hex(o.index) + ": name '" + e->name + "'");
  }
  for (const canopen::EntryInfo& info : od.entries()) {
    const EntrySpec& want = info.spec;
    const std::string w = where(info.index, want.subindex) + " (" + want.name + "): ";
    const EdsEntry* e = eds.find(info.index, want.subindex);
    if (!e) {
      p.push_back(w + "not in the EDS");
      continue;
    }
    const auto got = canopen::entry_spec(*e);
    if (!got) {
      p.push_back(w + "entry_spec gives nothing");
      continue;
    }
    if (got->subindex != want.subindex) p.push_back(w + "subindex");
    if (got->name != want.name) p.push_back(w + "name '" + got->name + "'");
    if (got->type != want.type) p.push_back(w + "type");
    if (got->access != want.access) p.push_back(w + "access");
    if (got->pdo_mappable != want.pdo_mappable) p.push_back(w + "PDO mapping");
    if (got->default_value != want.default_value)
      p.push_back(w + "default " + std::to_string(got->default_value) + ", dictionary " +
                  std::to_string(want.default_value));
    if (got->node_id_relative != want.node_id_relative) p.push_back(w + "node_id_relative");
    if (std::memcmp(&got->default_real, &want.default_real, sizeof(float)) != 0)
      p.push_back(w + "default_real");
    if (got->default_string != want.default_string)
      p.push_back(w + "default_string '" + got->default_string + "'");
    if (got->low_limit != want.low_limit) p.push_back(w + "low limit");
    if (got->high_limit != want.high_limit) p.push_back(w + "high limit");
    if (canopen::fixed_size(want.type) == 0 &&
        effective_capacity(*got) != od.capacity(info.index, want.subindex))
      p.push_back(w + "capacity " + std::to_string(effective_capacity(*got)) + ", dictionary " +
                  std::to_string(od.capacity(info.index, want.subindex)));
    // The default with $NODEID taken as the dictionary's node, against what it holds fresh.
    if (canopen::fixed_size(want.type) != 0 && want.type != DataType::kReal32) {
      const auto d = eds.default_integer(info.index, want.subindex, od.node_id());
      const std::int64_t held =
          stored(od, info.index, want.subindex, canopen::is_signed(want.type));
      if (!d || *d != held)
        p.push_back(w + "default_integer " + (d ? std::to_string(*d) : "none") +
                    ", the dictionary holds " + std::to_string(held));
    }
  }
  for (const canopen::EdsObject& o : eds.objects) {
    if (!od.find_object(o.index)) {
      p.push_back(hex(o.index) + ": in the EDS, not in the dictionary");
      continue;
    }
    for (const EdsEntry& e : o.entries)
      if (!od.find(o.index, e.subindex))
        p.push_back(where(o.index, e.subindex) + ": in the EDS, not in the dictionary");
  }
  return p;
}

// ---- wtsim's own EDS ----

canopen::DriveDeviceConfig device_config(const std::string& drive_file) {
  return config::emulated_device_config(
      config::load_drive_file(kSource + "/config/drives/" + drive_file), 16, 300);
}

TEST(CanopenEdsReader, PublishedEdsDeclaresTheDrivesDictionary) {
  const Eds eds = canopen::load_eds(kSource + "/config/can/wtsim-drive.eds");
  const canopen::DriveDevice dev(device_config("wtsim-emulated.yaml"));
  const ObjectDictionary& od = dev.dictionary();
  ASSERT_GT(od.entries().size(), 50u);
  const auto p = dictionary_vs_eds(od, eds);
  EXPECT_TRUE(p.empty()) << joined(p);

  EXPECT_EQ(eds.source, kSource + "/config/can/wtsim-drive.eds");
  EXPECT_EQ(eds.info.file_name, "wtsim-drive.eds");
  EXPECT_EQ(eds.info.vendor_name, "wtsim");
  EXPECT_EQ(eds.info.baud_rates_kbit, (std::vector<unsigned>{125, 250, 500, 1000}));
  unsigned rx = 0, tx = 0;
  for (const canopen::ObjectInfo& o : od.objects()) {
    rx += o.index >= 0x1400 && o.index <= 0x15FF;
    tx += o.index >= 0x1800 && o.index <= 0x19FF;
  }
  EXPECT_EQ(eds.nr_rxpdo, rx);
  EXPECT_EQ(eds.nr_txpdo, tx);
  // CiA 301: TPDO1's COB-ID is 0x180 + node (bit 30: no RTR), the EMCY's 0x80 + node.
  EXPECT_EQ(eds.default_integer(0x1800, 1, 1), 0x40000181);
  EXPECT_EQ(eds.default_integer(0x1014, 0, 2), 0x82);
  EXPECT_TRUE(eds.find(0x1800, 1)->node_id_relative);
}

TEST(CanopenEdsReader, PublishedEdsDeclaresTheGeneratorAtNode2) {
  const Eds eds = canopen::load_eds(kSource + "/config/can/wtsim-drive.eds");
  const canopen::DriveDevice dev(device_config("wtsim-emulated-generator.yaml"));
  ASSERT_EQ(dev.dictionary().node_id(), 2);
  // The same EDS: only 0x1008 differs, the drive file's name.
  std::vector<std::string> p;
  for (const std::string& s : dictionary_vs_eds(dev.dictionary(), eds))
    if (s.rfind("1008sub0", 0) != 0) p.push_back(s);
  EXPECT_TRUE(p.empty()) << joined(p);
}

// A dictionary of every type the dictionary holds, written and read back.
TEST(CanopenEdsReader, ReadsBackWhatTheWriterWrites) {
  ObjectDictionary od(5);
  canopen::DeviceIdentity id;
  id.device_type = 0x00020192;
  id.vendor_id = 0x12345678;
  id.product_code = 0xCAFE;
  id.revision = 0x00010000;
  id.serial = 0xFFFFFFFF;
  id.device_name = "round trip";
  canopen::add_identity_objects(od, id);
  const auto var = [&](std::uint16_t index, EntrySpec s) { od.add_var(index, std::move(s)); };
  EntrySpec b;
  b.name = "A boolean";
  b.type = DataType::kBoolean;
  b.access = Access::kRw;
  b.default_value = 1;
  var(0x2000, b);
  EntrySpec i8;
  i8.name = "An INTEGER8";
  i8.type = DataType::kInteger8;
  i8.access = Access::kRww;
  i8.pdo_mappable = true;
  i8.default_value = -128;
  var(0x2001, i8);
  EntrySpec i32;
  i32.name = "An INTEGER32 with limits";
  i32.type = DataType::kInteger32;
  i32.access = Access::kRw;
  i32.default_value = -70000;
  i32.low_limit = -100000;
  i32.high_limit = 2147483647;
  var(0x2002, i32);
  EntrySpec u16;
  u16.name = "An UNSIGNED16 with limits";
  u16.type = DataType::kUnsigned16;
  u16.access = Access::kRwr;
  u16.pdo_mappable = true;
  u16.default_value = 0xFFFF;
  u16.low_limit = 1;
  u16.high_limit = 0xFFFF;
  var(0x2003, u16);
  EntrySpec r;
  r.name = "A REAL32";
  r.type = DataType::kReal32;
  r.access = Access::kRw;
  r.default_real = 0.1f;
  var(0x2004, r);
  EntrySpec str;
  str.name = "A writable string";
  str.type = DataType::kVisibleString;
  str.access = Access::kRw;
  str.default_string = "abc";
  str.capacity = canopen::kEdsStringCapacity;
  var(0x2005, str);
  EntrySpec dom;
  dom.name = "A domain";
  dom.type = DataType::kDomain;
  dom.access = Access::kWo;
  dom.capacity = canopen::kEdsStringCapacity;
  var(0x2006, dom);
  EntrySpec cob;
  cob.name = "A COB-ID";
  cob.type = DataType::kUnsigned32;
  cob.access = Access::kRw;
  cob.default_value = 0x80000300;
  cob.node_id_relative = true;
  var(0x2007, cob);
  od.add_object(0x2100, ObjectType::kArray, "An array");
  for (std::uint8_t s = 1; s <= 3; ++s) {
    EntrySpec e;
    e.subindex = s;
    e.name = "Element " + std::to_string(s);
    e.type = DataType::kInteger16;
    e.access = Access::kRw;
    e.default_value = -s;
    od.add_entry(0x2100, e);
  }
  od.add_object(0x6100, ObjectType::kRecord, "A record with its own sub0");
  EntrySpec sub0;
  sub0.name = "Number of entries";
  sub0.type = DataType::kUnsigned8;
  sub0.access = Access::kRw;
  sub0.default_value = 1;
  od.add_entry(0x6100, sub0);
  EntrySpec one;
  one.subindex = 1;
  one.name = "Const";
  one.type = DataType::kUnsigned32;
  one.access = Access::kConst;
  one.default_value = 0x12;
  od.add_entry(0x6100, one);

  canopen::EdsInfo info;
  info.file_name = "round-trip.eds";
  info.file_version = 7;
  info.file_revision = 3;
  info.description = "round trip; with = and ; inside";
  info.created_by = "the test";
  info.vendor_name = "Vendor";
  info.vendor_number = 0x12345678;
  info.product_name = "Product";
  info.product_number = 0xCAFE;
  info.revision_number = 0x00010000;
  info.order_code = "RT-1";
  info.baud_rates_kbit = {10, 500};
  const Eds eds = canopen::read_eds(canopen::write_eds(od, info), "written");
  const auto p = dictionary_vs_eds(od, eds);
  EXPECT_TRUE(p.empty()) << joined(p);
  EXPECT_EQ(eds.info.file_name, info.file_name);
  EXPECT_EQ(eds.info.file_version, 7u);
  EXPECT_EQ(eds.info.file_revision, 3u);
  EXPECT_EQ(eds.info.description, info.description);
  EXPECT_EQ(eds.info.created_by, info.created_by);
  EXPECT_EQ(eds.info.creation_date, info.creation_date);
  EXPECT_EQ(eds.info.creation_time, info.creation_time);
  EXPECT_EQ(eds.info.vendor_name, info.vendor_name);
  EXPECT_EQ(eds.info.vendor_number, info.vendor_number);
  EXPECT_EQ(eds.info.product_name, info.product_name);
  EXPECT_EQ(eds.info.product_number, info.product_number);
  EXPECT_EQ(eds.info.revision_number, info.revision_number);
  EXPECT_EQ(eds.info.order_code, info.order_code);
  EXPECT_EQ(eds.info.baud_rates_kbit, info.baud_rates_kbit);
  EXPECT_EQ(eds.nr_rxpdo, 0u);
  EXPECT_EQ(eds.nr_txpdo, 0u);
  EXPECT_FLOAT_EQ(canopen::entry_spec(*eds.find(0x2004, 0))->default_real, 0.1f);
}

// ---- the third-party EDS ----

using test::kAcme;

TEST(CanopenEdsReader, AcmeDeviceInfo) {
  const Eds eds = canopen::load_eds(kAcme);
  EXPECT_EQ(eds.info.vendor_name, "Acme Drives");
  EXPECT_EQ(eds.info.vendor_number, 0x000004A3u);
  EXPECT_EQ(eds.info.product_name, "AX35 servo drive");
  EXPECT_EQ(eds.info.product_number, 0x00350120u);
  EXPECT_EQ(eds.info.revision_number, 0x00010002u);
  EXPECT_EQ(eds.info.file_name, "acme-ax35.eds");
  EXPECT_EQ(eds.info.baud_rates_kbit, (std::vector<unsigned>{125, 250, 500, 1000}));
  EXPECT_EQ(eds.nr_rxpdo, 4u);
  EXPECT_EQ(eds.nr_txpdo, 4u);
  // 3 mandatory, 44 optional, 2 manufacturer objects; sorted by index.
  EXPECT_EQ(eds.objects.size(), 49u);
  for (std::size_t i = 1; i < eds.objects.size(); ++i)
    EXPECT_LT(eds.objects[i - 1].index, eds.objects[i].index);
  // The identity agrees with [DeviceInfo].
  EXPECT_EQ(eds.default_integer(0x1018, 1, 1), 0x000004A3);
  EXPECT_EQ(eds.default_integer(0x1018, 2, 1), 0x00350120);
  EXPECT_EQ(eds.default_integer(0x1018, 3, 1), 0x00010002);
  EXPECT_EQ(eds.default_integer(0x1018, 4, 1), 0);
  EXPECT_EQ(eds.find(0x1018)->type, ObjectType::kRecord);
}

TEST(CanopenEdsReader, AcmeObjects) {
  const Eds eds = canopen::load_eds(kAcme);
  // 0x1000: CiA 402 in the low word, a servo drive (2) in bits 16..23.
  EXPECT_EQ(eds.default_integer(0x1000, 0, 1), 0x00020192);
  EXPECT_EQ(*eds.default_integer(0x1000, 0, 1) & 0xFFFF, 402);
  EXPECT_TRUE(eds.find(0x1001, 0)->pdo_mapping);
  EXPECT_EQ(eds.find(0x1008, 0)->default_text, "AX35");
  EXPECT_EQ(eds.find(0x1008, 0)->access, Access::kConst);
  EXPECT_EQ(eds.default_integer(0x1005, 0, 35), 0x80);
  EXPECT_EQ(eds.default_integer(0x1014, 0, 35), 0x80 + 35);
  EXPECT_EQ(eds.find(0x1014, 0)->default_number, 0x80);

  const EdsEntry* rated = eds.find(0x6076, 0);
  ASSERT_NE(rated, nullptr);
  EXPECT_EQ(rated->data_type, 0x0007);
  EXPECT_EQ(rated->access, Access::kRw);
  EXPECT_EQ(rated->default_number, 120000);  // mN m: 120 N m
  EXPECT_EQ(eds.default_integer(0x60A9, 0, 1), 0xFEB44700);
  // CiA 402 0x6502: bit 2 pv, bit 8 csv, bit 9 cst; none of pp (0), vl (1), tq (3), hm (5),
  // ip (6), csp (7).
  const auto modes = static_cast<std::uint32_t>(*eds.default_integer(0x6502, 0, 1));
  for (int bit : {2, 8, 9}) EXPECT_TRUE((modes >> bit) & 1u) << bit;
  for (int bit : {0, 1, 3, 5, 6, 7}) EXPECT_FALSE((modes >> bit) & 1u) << bit;

  // The process data: types, access and mapping as CiA 402 has them.
  struct Fact {
    std::uint16_t index;
    std::uint16_t type;
    Access access;
    bool map;
  };
  for (const Fact& f :
       {Fact{0x603F, 0x6, Access::kRo, true}, Fact{0x6040, 0x6, Access::kRww, true},
        Fact{0x6041, 0x6, Access::kRo, true}, Fact{0x6060, 0x2, Access::kRww, true},
        Fact{0x6061, 0x2, Access::kRo, true}, Fact{0x6064, 0x4, Access::kRo, true},
        Fact{0x606C, 0x4, Access::kRo, true}, Fact{0x6071, 0x3, Access::kRww, true},
        Fact{0x6072, 0x6, Access::kRw, true}, Fact{0x6077, 0x3, Access::kRo, true},
        Fact{0x60B2, 0x3, Access::kRww, true}, Fact{0x60FF, 0x4, Access::kRww, true},
        Fact{0x6007, 0x3, Access::kRw, false}, Fact{0x6087, 0x7, Access::kRw, false}}) {
    const EdsEntry* e = eds.find(f.index, 0);
    ASSERT_NE(e, nullptr) << hex(f.index);
    EXPECT_EQ(e->data_type, f.type) << hex(f.index);
    EXPECT_EQ(e->access, f.access) << hex(f.index);
    EXPECT_EQ(e->pdo_mapping, f.map) << hex(f.index);
  }
  EXPECT_EQ(eds.default_integer(0x6072, 0, 1), 2500);
  EXPECT_EQ(eds.default_integer(0x605A, 0, 1), 2);
  EXPECT_EQ(eds.default_integer(0x6083, 0, 1), 50000);
  EXPECT_EQ(eds.default_integer(0x6085, 0, 1), 100000);
  // 0x60C2: 1 x 10^-3 s.
  EXPECT_EQ(eds.default_integer(0x60C2, 1, 1), 1);
  EXPECT_EQ(eds.default_integer(0x60C2, 2, 1), -3);
  EXPECT_EQ(eds.find(0x2000, 0)->low_limit, 1);
  EXPECT_EQ(eds.find(0x2000, 0)->high_limit, 32);
  EXPECT_EQ(eds.default_integer(0x2000, 0, 1), 7);
}

TEST(CanopenEdsReader, AcmePdos) {
  const Eds eds = canopen::load_eds(kAcme);
  constexpr std::uint8_t kNode = 35;
  // CiA 301: COB-ID bit 31 set = PDO not valid; the predefined set is 0x180/0x200 + node ...
  struct Comm {
    std::uint16_t index;
    std::uint32_t cob_id;  // at node 35
    bool valid;
    std::int64_t type;
  };
  for (const Comm& c : {Comm{0x1400, 0x223, true, 255}, Comm{0x1401, 0x323, true, 255},
                        Comm{0x1402, 0x80000423, false, 255}, Comm{0x1403, 0x80000523, false, 255},
                        Comm{0x1800, 0x1A3, true, 255}, Comm{0x1801, 0x2A3, true, 1},
                        Comm{0x1802, 0x3A3, true, 1}, Comm{0x1803, 0x4A3, true, 1}}) {
    const auto cob = eds.default_integer(c.index, 1, kNode);
    ASSERT_TRUE(cob) << hex(c.index);
    EXPECT_EQ(*cob, c.cob_id) << hex(c.index);
    EXPECT_EQ(((*cob >> 31) & 1) == 0, c.valid) << hex(c.index);
    EXPECT_TRUE(eds.find(c.index, 1)->node_id_relative) << hex(c.index);
    EXPECT_EQ(eds.default_integer(c.index, 2, kNode), c.type) << hex(c.index);
  }
  EXPECT_EQ(eds.default_integer(0x1800, 0, kNode), 5);
  EXPECT_EQ(eds.find(0x1800, 4), nullptr);  // reserved
  EXPECT_EQ(eds.find(0x1800, 5)->data_type, 0x0006);

  // Mapping entries: index << 16 | subindex << 8 | length in bits, of mappable objects whose
  // type has that length; RPDOs map writable objects, TPDOs readable ones.
  const auto bits = [](std::uint16_t type) -> int {
    switch (type) {
      case 0x2:
      case 0x5:
        return 8;
      case 0x3:
      case 0x6:
        return 16;
      case 0x4:
      case 0x7:
        return 32;
      default:
        return -1;
    }
  };
  struct Map {
    std::uint16_t index;
    std::vector<std::uint32_t> entries;
  };
  for (const Map& m : {Map{0x1600, {0x60400010, 0x60600008}}, Map{0x1601, {0x60400010, 0x60FF0020}},
                       Map{0x1602, {}}, Map{0x1603, {}}, Map{0x1A00, {0x60410010, 0x60610008}},
                       Map{0x1A01, {0x60410010, 0x60640020}}, Map{0x1A02, {0x60410010, 0x606C0020}},
                       Map{0x1A03, {0x60410010, 0x60770010}}}) {
    const bool rpdo = m.index < 0x1800;
    EXPECT_EQ(eds.default_integer(m.index, 0, kNode), static_cast<std::int64_t>(m.entries.size()))
        << hex(m.index);
    EXPECT_EQ(eds.find(m.index)->entries.size(), 9u) << hex(m.index);
    for (std::uint8_t s = 1; s <= 8; ++s) {
      const std::uint32_t want = s <= m.entries.size() ? m.entries[s - 1] : 0;
      EXPECT_EQ(eds.default_integer(m.index, s, kNode), want) << where(m.index, s);
    }
    int total = 0;
    for (const std::uint32_t v : m.entries) {
      const auto index = static_cast<std::uint16_t>(v >> 16);
      const auto sub = static_cast<std::uint8_t>((v >> 8) & 0xFF);
      const EdsEntry* target = eds.find(index, sub);
      ASSERT_NE(target, nullptr) << hex(index);
      EXPECT_TRUE(target->pdo_mapping) << hex(index);
      EXPECT_EQ(bits(target->data_type), static_cast<int>(v & 0xFF)) << hex(index);
      if (rpdo)
        EXPECT_TRUE(canopen::writable(target->access)) << hex(index);
      else
        EXPECT_TRUE(canopen::readable(target->access)) << hex(index);
      total += static_cast<int>(v & 0xFF);
    }
    EXPECT_LE(total, 64) << hex(m.index);  // one classical CAN frame
  }
}

TEST(CanopenEdsReader, AcmeCompactArrayAndUnsigned64) {
  const Eds eds = canopen::load_eds(kAcme);
  const canopen::EdsObject* hb = eds.find(0x1016);
  ASSERT_NE(hb, nullptr);
  EXPECT_EQ(hb->type, ObjectType::kArray);
  ASSERT_EQ(hb->entries.size(), 3u);
  EXPECT_EQ(hb->entries[0].subindex, 0);
  EXPECT_EQ(hb->entries[0].data_type, 0x0005);
  EXPECT_EQ(hb->entries[0].access, Access::kRo);
  EXPECT_EQ(hb->entries[0].default_number, 2);
  for (std::uint8_t s = 1; s <= 2; ++s) {
    const EdsEntry& e = hb->entries[s];
    EXPECT_EQ(e.subindex, s);
    EXPECT_EQ(e.data_type, 0x0007);
    EXPECT_EQ(e.access, Access::kRw);
    EXPECT_EQ(e.default_number, 0);
    EXPECT_FALSE(e.pdo_mapping);
    EXPECT_EQ(e.name, "Consumer heartbeat time" + std::to_string(s));
  }
  EXPECT_EQ(eds.find(0x1016, 3), nullptr);

  const EdsEntry* u64 = eds.find(0x2001, 0);
  ASSERT_NE(u64, nullptr);
  EXPECT_EQ(u64->data_type, 0x001B);
  EXPECT_EQ(u64->default_number, 0);
  EXPECT_FALSE(canopen::entry_spec(*u64).has_value());
}

// A dictionary built from the third-party EDS (all but the UNSIGNED64) holds its defaults.
TEST(CanopenEdsReader, AcmeBuildsADictionary) {
  const Eds eds = canopen::load_eds(kAcme);
  ObjectDictionary od(35);
  for (const canopen::EdsObject& o : eds.objects) {
    if (o.index == 0x2001) continue;
    if (o.type == ObjectType::kVar) {
      od.add_var(o.index, *canopen::entry_spec(o.entries.at(0)));
      continue;
    }
    od.add_object(o.index, o.type, o.name);
    for (const EdsEntry& e : o.entries) od.add_entry(o.index, *canopen::entry_spec(e));
  }
  EXPECT_EQ(od.value<std::uint32_t>(0x1801, 1), 0x2A3u);
  EXPECT_EQ(od.value<std::uint32_t>(0x1402, 1), 0x80000423u);
  EXPECT_EQ(od.value<std::uint32_t>(0x6076, 0), 120000u);
  EXPECT_EQ(od.value<std::int8_t>(0x60C2, 2), -3);
  EXPECT_EQ(od.value<std::uint8_t>(0x1016, 0), 2);
  EXPECT_EQ(od.get_string(0x1008, 0), "AX35");
  const auto p = dictionary_vs_eds(od, eds);
  ASSERT_EQ(p.size(), 1u) << joined(p);  // only the UNSIGNED64 left out
  EXPECT_EQ(p[0], "2001: in the EDS, not in the dictionary");
  // An SDO write within and outside 0x2000's limits (1..32).
  const std::uint8_t ok[2] = {32, 0}, high[2] = {33, 0};
  EXPECT_EQ(od.sdo_write(0x2000, 0, ok), 0u);
  EXPECT_EQ(od.sdo_write(0x2000, 0, high), canopen::abort_code::kValueHigh);
}

// ---- syntax ----

// [OptionalObjects] naming `indexes`, then `body`.
std::string listed(const std::vector<std::string>& indexes, const std::string& body) {
  std::string s = "[OptionalObjects]\nSupportedObjects=" + std::to_string(indexes.size()) + "\n";
  for (std::size_t i = 0; i < indexes.size(); ++i)
    s += std::to_string(i + 1) + "=" + indexes[i] + "\n";
  return s + body;
}

// A VAR section.
std::string var(const std::string& index, const std::string& type, const std::string& access,
                const std::string& def) {
  return "[" + index + "]\nParameterName=Object " + index + "\nDataType=" + type +
         "\nAccessType=" + access + "\nDefaultValue=" + def + "\n";
}

Eds read(const std::string& text) {
  return canopen::read_eds(text, "t.eds");
}

// The 1-based line of the `nth` occurrence of `needle`.
int line_of(const std::string& text, const std::string& needle, int nth = 1) {
  std::size_t at = std::string::npos;
  for (int i = 0; i < nth; ++i) {
    at = text.find(needle, at == std::string::npos ? 0 : at + 1);
    if (at == std::string::npos) return -1;
  }
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

// Reading `text` fails naming the line of `needle` (its nth occurrence), and the message says
// what was found (`found` in it).
void expect_error(const std::string& text, const std::string& needle, const std::string& found,
                  int nth = 1) {
  const int line = line_of(text, needle, nth);
  ASSERT_GT(line, 0) << needle;
  try {
    (void)read(text);
    ADD_FAILURE() << "read, expected an error at line " << line << " (" << needle << ")";
  } catch (const EdsError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("t.eds:" + std::to_string(line) + ": found ", 0), 0u) << m;
    EXPECT_NE(m.find(found), std::string::npos) << m;
    EXPECT_NE(m.find(", expected "), std::string::npos) << m;
  }
}

TEST(CanopenEdsReader, SectionsAndKeysAreCaseInsensitive) {
  const std::string text =
      "[fileinfo]\nfilename=lower.eds\n[DEVICEINFO]\nVENDORNAME=Upper\nvendornumber=0x12\n"
      "nrofrxpdo=3\nNrOfTxPdo=1\nbaudrate_250=1\n"
      "[mandatoryobjects]\nsupportedobjects=2\n1=0x1000\n2=0x1a00\n"
      "[1000]\nparametername=Device type\nobjecttype=0X7\ndatatype=0X0007\naccesstype=RO\n"
      "defaultvalue=0X192\npdomapping=0\n"
      "[1A00]\nPARAMETERNAME=Map\nOBJECTTYPE=0x9\nSUBNUMBER=2\n"
      "[1a00SUB0]\nPARAMETERNAME=n\nDATATYPE=0x5\nACCESSTYPE=Rw\nDEFAULTVALUE=1\n"
      "[1A00sub1]\nParameterName=e\nDataType=0x7\nAccessType=rWw\nDefaultValue=0x6041_0010\n";
  // (an underscore is not a digit: the last line must fail, then read without it)
  expect_error(text, "DefaultValue=0x6041_0010", "'0x6041_0010'");
  std::string fixed = text;
  fixed.replace(fixed.find("0x6041_0010"), 11, "0x60410010");
  const Eds eds = read(fixed);
  EXPECT_EQ(eds.info.file_name, "lower.eds");
  EXPECT_EQ(eds.info.vendor_name, "Upper");
  EXPECT_EQ(eds.info.vendor_number, 0x12u);
  EXPECT_EQ(eds.info.baud_rates_kbit, std::vector<unsigned>{250});
  EXPECT_EQ(eds.nr_rxpdo, 3u);
  EXPECT_EQ(eds.nr_txpdo, 1u);
  ASSERT_EQ(eds.objects.size(), 2u);
  EXPECT_EQ(eds.default_integer(0x1000, 0, 1), 0x192);
  EXPECT_EQ(eds.find(0x1000, 0)->access, Access::kRo);
  EXPECT_EQ(eds.find(0x1A00, 0)->access, Access::kRw);
  EXPECT_EQ(eds.find(0x1A00, 1)->access, Access::kRww);
  EXPECT_EQ(eds.default_integer(0x1A00, 1, 1), 0x60410010);
  EXPECT_EQ(eds.find(0x1A00)->name, "Map");
}

TEST(CanopenEdsReader, CommentsBlankLinesWhitespaceAndCrlf) {
  const std::string lf =
      "; a comment\n\n   ; an indented comment\n[DeviceInfo]   \n  VendorName = Spaced Vendor  \t\n"
      "\n[OptionalObjects]\nSupportedObjects=1\n1=0x2000 \n\n"
      "[2000]\n; ParameterName=not this\nParameterName=Value ; not a comment\nDataType=0x0006\n"
      "AccessType=rw\nDefaultValue=  0x10  \n";
  std::string crlf;
  for (const char c : lf) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  for (const std::string& text : {lf, crlf}) {
    const Eds eds = read(text);
    EXPECT_EQ(eds.info.vendor_name, "Spaced Vendor");
    ASSERT_NE(eds.find(0x2000, 0), nullptr);
    EXPECT_EQ(eds.find(0x2000, 0)->name, "Value ; not a comment");
    EXPECT_EQ(eds.find(0x2000, 0)->default_text, "0x10");
    EXPECT_EQ(eds.default_integer(0x2000, 0, 1), 16);
  }
  // An error in the CRLF text names the same line as in the LF one.
  std::string bad = crlf;
  bad.replace(bad.find("0x10"), 4, "0x1Q");
  expect_error(bad, "0x1Q", "DefaultValue");
}

TEST(CanopenEdsReader, Numbers) {
  // CiA 306 §4.6.3: decimal, 0x hexadecimal, a leading 0 octal; a signed type may be written as
  // its two's complement.
  const std::string text = listed(
      {"0x2000", "0x2001", "0x2002", "0x2003", "0x2004", "0x2005", "0x2006", "0x2007", "0x2008",
       "0x2009", "0x200A", "0x200B", "0x200C", "0x200D", "0x200E"},
      var("2000", "0x0007", "ro", "0755") + var("2001", "0x0007", "ro", "010") +
          var("2002", "0x0007", "ro", "10") + var("2003", "0x0003", "ro", "-0x10") +
          var("2004", "0x0003", "ro", "0x8000") + var("2005", "0x0007", "ro", "0x180+$NODEID") +
          var("2006", "0x0007", "ro", "$NODEID") + var("2007", "0x0007", "ro", "$nodeid + 0x200") +
          var("2008", "0x0007", "ro", "") + var("2009", "0x001B", "ro", "0xFFFFFFFFFFFFFFFF") +
          var("200A", "0x0001", "rw", "1") + var("200B", "0x0002", "ro", "+5") +
          var("200C", "0x0008", "rw", "1.5") + var("200D", "0x0008", "rw", "0x3F800000") +
          var("200E", "0x0007", "ro", "0"));
  const Eds eds = read(text);
  EXPECT_EQ(eds.default_integer(0x2000, 0, 1), 0755);
  EXPECT_EQ(eds.default_integer(0x2000, 0, 1), 493);
  EXPECT_EQ(eds.default_integer(0x2001, 0, 1), 8);
  EXPECT_EQ(eds.default_integer(0x2002, 0, 1), 10);
  EXPECT_EQ(eds.default_integer(0x2003, 0, 1), -16);
  EXPECT_EQ(eds.default_integer(0x2004, 0, 1), -32768);
  EXPECT_TRUE(eds.find(0x2005, 0)->node_id_relative);
  EXPECT_EQ(eds.find(0x2005, 0)->default_number, 0x180);
  EXPECT_EQ(eds.default_integer(0x2005, 0, 127), 0x1FF);
  EXPECT_TRUE(eds.find(0x2006, 0)->node_id_relative);
  EXPECT_EQ(eds.find(0x2006, 0)->default_number, 0);
  EXPECT_EQ(eds.default_integer(0x2006, 0, 9), 9);
  EXPECT_EQ(eds.default_integer(0x2007, 0, 1), 0x201);
  // Empty: no default, not 0; entry_spec gives 0.
  EXPECT_FALSE(eds.find(0x2008, 0)->default_number.has_value());
  EXPECT_FALSE(eds.default_integer(0x2008, 0, 1).has_value());
  EXPECT_EQ(canopen::entry_spec(*eds.find(0x2008, 0))->default_value, 0);
  EXPECT_EQ(eds.default_integer(0x200E, 0, 1), 0);
  EXPECT_EQ(eds.default_integer(0x2009, 0, 1), -1);  // UNSIGNED64 all ones, as its bits
  EXPECT_EQ(eds.default_integer(0x200A, 0, 1), 1);
  EXPECT_EQ(eds.default_integer(0x200B, 0, 1), 5);
  EXPECT_FALSE(eds.find(0x200C, 0)->default_number.has_value());
  EXPECT_EQ(canopen::entry_spec(*eds.find(0x200C, 0))->default_real, 1.5f);
  EXPECT_EQ(canopen::entry_spec(*eds.find(0x200D, 0))->default_real, 1.0f);
  EXPECT_FALSE(eds.default_integer(0x2100, 0, 1).has_value());  // no such object
  EXPECT_FALSE(eds.default_integer(0x2000, 1, 1).has_value());  // no such entry

  const auto bad = [](const std::string& type, const std::string& value) {
    return listed({"0x2000"}, var("2000", type, "rw", value));
  };
  expect_error(bad("0x0007", "08"), "DefaultValue=08", "'08'");  // 8 is no octal digit
  expect_error(bad("0x0007", "0x"), "DefaultValue=0x", "'0x'");
  expect_error(bad("0x0007", "12abc"), "DefaultValue", "'12abc'");
  expect_error(bad("0x0007", "$NODEID+$NODEID"), "DefaultValue", "$NODEID+$NODEID");
  expect_error(bad("0x0007", "-$NODEID"), "DefaultValue", "-$NODEID");
  expect_error(bad("0x0005", "256"), "DefaultValue", "'256'");      // UNSIGNED8
  expect_error(bad("0x0007", "-1"), "DefaultValue", "'-1'");        // UNSIGNED32
  expect_error(bad("0x0002", "0x100"), "DefaultValue", "'0x100'");  // INTEGER8
  expect_error(bad("0x0001", "2"), "DefaultValue", "'2'");          // BOOLEAN
  expect_error(bad("0x0008", "fast"), "DefaultValue", "'fast'");    // REAL32
  expect_error(bad("0x0007", "0x1FFFFFFFFFFFFFFFF"), "DefaultValue", "0x1FFFFFFFFFFFFFFFF");
  expect_error(bad("0x00G7", "0"), "DataType=0x00G7", "DataType");
  // Limits: numbers of the type, not node-relative.
  expect_error(listed({"0x2000"}, var("2000", "0x0006", "rw", "1") + "LowLimit=-1\n"), "LowLimit",
               "LowLimit");
  expect_error(listed({"0x2000"}, var("2000", "0x0007", "rw", "1") + "HighLimit=$NODEID+1\n"),
               "HighLimit", "HighLimit");
  expect_error(listed({"0x2000"}, var("2000", "0x0007", "rw", "1") + "PDOMapping=2\n"),
               "PDOMapping", "PDOMapping");
}

TEST(CanopenEdsReader, ObjectTypesAndSubEntries) {
  const std::string text =
      listed({"0x6000", "0x1F50", "0x0007", "0x3000"},
             // listed out of order, sub-sections out of order
             "[6000]\nParameterName=Record\nObjectType=0x9\nSubNumber=3\n"
             "[6000sub2]\nParameterName=Two\nDataType=0x0004\nAccessType=rw\nDefaultValue=-2\n"
             "[6000sub0]\nParameterName=Highest\nObjectType=0x7\nDataType=0x0005\nAccessType=ro\n"
             "DefaultValue=2\n"
             "[6000sub1]\nParameterName=One\nDataType=0x000A\nAccessType=rw\nDefaultValue=0102\n"
             // a DOMAIN object (ObjectType 0x2), a DEFTYPE (0x5): read as VAR
             "[1F50]\nParameterName=Program data\nObjectType=0x2\nDataType=0x000F\nAccessType=wo\n"
             "[0007]\nParameterName=UNSIGNED32\nObjectType=0x5\nDataType=0x0007\nAccessType=ro\n"
             "DefaultValue=32\n"
             // a writable string with an empty default
             "[3000]\nParameterName=Name\nDataType=0x0009\nAccessType=rw\n");
  const Eds eds = read(text);
  ASSERT_EQ(eds.objects.size(), 4u);
  EXPECT_EQ(eds.objects[0].index, 0x0007);
  EXPECT_EQ(eds.objects[1].index, 0x1F50);
  EXPECT_EQ(eds.objects[2].index, 0x3000);
  EXPECT_EQ(eds.objects[3].index, 0x6000);
  const canopen::EdsObject& rec = eds.objects[3];
  EXPECT_EQ(rec.type, ObjectType::kRecord);
  ASSERT_EQ(rec.entries.size(), 3u);
  for (std::uint8_t s = 0; s < 3; ++s) EXPECT_EQ(rec.entries[s].subindex, s);
  EXPECT_EQ(rec.entries[2].default_number, -2);
  EXPECT_EQ(rec.entries[1].default_text, "0102");
  EXPECT_FALSE(rec.entries[1].default_number.has_value());
  EXPECT_EQ(rec.line, line_of(text, "[6000]"));
  EXPECT_EQ(rec.entries[1].line, line_of(text, "[6000sub1]"));
  EXPECT_EQ(eds.find(0x1F50)->type, ObjectType::kVar);
  EXPECT_EQ(eds.find(0x1F50, 0)->data_type, 0x000F);
  EXPECT_EQ(eds.find(0x1F50, 0)->access, Access::kWo);
  EXPECT_EQ(eds.default_integer(0x0007, 0, 1), 32);

  // entry_spec: OCTET_STRING as DOMAIN, the text kept; strings' capacity.
  const auto octets = canopen::entry_spec(rec.entries[1]);
  ASSERT_TRUE(octets);
  EXPECT_EQ(octets->type, DataType::kDomain);
  EXPECT_EQ(octets->default_string, "0102");
  EXPECT_GE(octets->capacity, canopen::kEdsStringCapacity);
  const auto name = canopen::entry_spec(*eds.find(0x3000, 0));
  ASSERT_TRUE(name);
  EXPECT_EQ(name->type, DataType::kVisibleString);
  EXPECT_EQ(name->capacity, canopen::kEdsStringCapacity);
  ObjectDictionary od(1);
  od.add_var(0x3000, *name);
  const std::string hello = "a name written over SDO";
  EXPECT_EQ(
      od.sdo_write(0x3000, 0,
                   std::span(reinterpret_cast<const std::uint8_t*>(hello.data()), hello.size())),
      0u);
  EXPECT_EQ(od.get_string(0x3000, 0), hello);
}

TEST(CanopenEdsReader, CompactSubObjWithNamesAndValues) {
  const std::string text =
      listed({"0x1016", "0x2000"},
             "[1016]\nParameterName=Consumer heartbeat time\nObjectType=0x8\nCompactSubObj=3\n"
             "DataType=0x0007\nAccessType=rw\nDefaultValue=0\nPDOMapping=0\n"
             "[1016Name]\nNrOfEntries=2\n1=Heartbeat of the master\n3=Heartbeat of node 3\n"
             "[1016Value]\nNrOfEntries=1\n2=0x00100064\n"
             "[2000]\nParameterName=Gains\nObjectType=0x8\nCompactSubObj=2\nDataType=0x0003\n"
             "AccessType=rww\nPDOMapping=1\nDefaultValue=-7\n");
  const Eds eds = read(text);
  const canopen::EdsObject* hb = eds.find(0x1016);
  ASSERT_NE(hb, nullptr);
  ASSERT_EQ(hb->entries.size(), 4u);
  EXPECT_EQ(hb->entries[0].default_number, 3);
  EXPECT_EQ(hb->entries[0].data_type, 0x0005);
  EXPECT_EQ(hb->entries[1].name, "Heartbeat of the master");
  EXPECT_EQ(hb->entries[2].name, "Consumer heartbeat time2");
  EXPECT_EQ(hb->entries[3].name, "Heartbeat of node 3");
  EXPECT_EQ(hb->entries[1].default_number, 0);
  EXPECT_EQ(hb->entries[2].default_number, 0x00100064);
  EXPECT_EQ(hb->entries[3].default_number, 0);
  const canopen::EdsObject* g = eds.find(0x2000);
  ASSERT_EQ(g->entries.size(), 3u);
  EXPECT_EQ(g->entries[2].default_number, -7);
  EXPECT_EQ(g->entries[2].access, Access::kRww);
  EXPECT_TRUE(g->entries[2].pdo_mapping);
  EXPECT_FALSE(g->entries[0].pdo_mapping);
  EXPECT_EQ(g->entries[0].access, Access::kRo);

  expect_error(listed({"0x1016"},
                      "[1016]\nParameterName=R\nObjectType=0x9\nCompactSubObj=2\nDataType=0x7\n"
                      "AccessType=rw\n"),
               "CompactSubObj", "CompactSubObj");
  expect_error(listed({"0x1016"},
                      "[1016]\nParameterName=A\nObjectType=0x8\nCompactSubObj=2\nDataType=0x7\n"
                      "AccessType=rw\n[1016sub1]\nParameterName=x\nDataType=0x7\nAccessType=rw\n"),
               "[1016sub1]", "[1016SUB1]");
  expect_error(listed({"0x1016"},
                      "[1016]\nParameterName=A\nObjectType=0x8\nCompactSubObj=2\nDataType=0x7\n"
                      "AccessType=rw\n[1016Name]\n3=too far\n"),
               "3=too far", "key 3");
}

TEST(CanopenEdsReader, ErrorsNameTheLine) {
  // A line that is neither a section, a key=value nor a comment.
  expect_error("[DeviceInfo]\nVendorName=x\nthis is no key\n", "this is no key",
               "'this is no key'");
  expect_error("[DeviceInfo]\n[OptionalObjects\n", "[OptionalObjects", "'[OptionalObjects'");
  expect_error("[DeviceInfo]\n=5\n", "=5", "'=5'");
  expect_error("VendorName=x\n[DeviceInfo]\n", "VendorName", "VENDORNAME");
  expect_error("[DeviceInfo]\nVendorName=a\nvendorname=b\n", "vendorname", "VENDORNAME again");
  expect_error("[DeviceInfo]\n[deviceinfo]\n", "[deviceinfo]", "[DEVICEINFO] again");
  expect_error("[DeviceInfo]\nBaudRate_250=yes\n", "BaudRate_250", "BAUDRATE_250");
  // An object listed without its section: the line of the listing.
  expect_error(listed({"0x2000", "0x2001"}, var("2000", "0x0007", "rw", "0")), "2=0x2001",
               "0x2001");
  expect_error(listed({"0x2000", "0x2000"}, var("2000", "0x0007", "rw", "0")), "2=0x2000",
               "0x2000 listed again");
  expect_error("[OptionalObjects]\nSupportedObjects=2\n1=0x2000\n", "[OptionalObjects]", "no 2=");
  expect_error("[OptionalObjects]\nSupportedObjects=1\n1=0x2000\n2=0x2001\n", "2=0x2001", "key 2");
  expect_error("[OptionalObjects]\n1=0x2000\n", "[OptionalObjects]", "SupportedObjects");
  expect_error("[OptionalObjects]\nSupportedObjects=1\n1=nothing\n", "1=nothing", "'nothing'");
  // AccessType not in CiA 306's list.
  expect_error(listed({"0x2000"}, var("2000", "0x0007", "readwrite", "0")), "AccessType=readwrite",
               "'readwrite'");
  expect_error(listed({"0x2000"}, var("2000", "0x0007", "r", "0")), "AccessType=r", "'r'");
  // An ObjectType it cannot read.
  expect_error(listed({"0x2000"}, "[2000]\nParameterName=S\nObjectType=0x6\nSubNumber=0\n"),
               "ObjectType=0x6", "'0x6'");
  expect_error(listed({"0x2000"}, "[2000]\nParameterName=S\nObjectType=seven\n"),
               "ObjectType=seven", "'seven'");
  expect_error(listed({"0x2000"},
                      "[2000]\nParameterName=R\nObjectType=0x9\n[2000sub0]\nParameterName=n\n"
                      "ObjectType=0x9\nDataType=0x5\nAccessType=ro\n"),
               "ObjectType=0x9", "'0x9'", 2);
  // A subindex given twice ([2000sub1] and [2000SUB01] name the same one).
  const std::string twice = listed({"0x2000"},
                                   "[2000]\nParameterName=R\nObjectType=0x9\n"
                                   "[2000sub1]\nParameterName=a\nDataType=0x5\nAccessType=ro\n"
                                   "[2000SUB01]\nParameterName=b\nDataType=0x5\nAccessType=ro\n");
  expect_error(twice, "[2000SUB01]", "0x01");
  expect_error(listed({"0x2000"}, "[2000]\nParameterName=R\nObjectType=0x9\n[2000subZ]\n"),
               "[2000subZ]", "[2000SUBZ]");
  expect_error(listed({"0x2000"}, "[2000]\nParameterName=R\nObjectType=0x9\n[2000sub100]\n"),
               "[2000sub100]", "[2000SUB100]");
  // A VAR, or a sub-entry, without DataType: the line of its section.
  expect_error(listed({"0x2000"}, "[2000]\nParameterName=V\nAccessType=rw\nDefaultValue=1\n"),
               "[2000]", "without DataType");
  expect_error(listed({"0x2000"},
                      "[2000]\nParameterName=R\nObjectType=0x9\nSubNumber=2\n"
                      "[2000sub0]\nParameterName=n\nDataType=0x5\nAccessType=ro\n"
                      "[2000sub1]\nParameterName=x\nAccessType=ro\n"),
               "[2000sub1]", "[2000SUB1] without DataType");
  expect_error(listed({"0x2000"}, "[2000]\nParameterName=V\nDataType=0x0007\n"), "[2000]",
               "without AccessType");
  // SubNumber must count the sub-sections; a VAR has none.
  expect_error(listed({"0x2000"},
                      "[2000]\nParameterName=R\nObjectType=0x9\nSubNumber=3\n"
                      "[2000sub0]\nParameterName=n\nDataType=0x5\nAccessType=ro\n"),
               "SubNumber=3", "SubNumber=3");
  expect_error(listed({"0x2000"}, var("2000", "0x0005", "ro", "1") +
                                      "[2000sub1]\nParameterName=x\nDataType=0x5\nAccessType=ro\n"),
               "[2000sub1]", "VAR");
}

TEST(CanopenEdsReader, LoadNamesTheFile) {
  const std::string path = kSource + "/tests/data/eds/no-such-file.eds";
  try {
    (void)canopen::load_eds(path);
    ADD_FAILURE() << "loaded " << path;
  } catch (const EdsError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": ", 0), 0u) << e.what();
  }
  // Errors in a file name it.
  EXPECT_THROW((void)canopen::read_eds("junk\n", "x.eds"), EdsError);
  try {
    (void)canopen::read_eds("\n\njunk\n", "x.eds");
  } catch (const EdsError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("x.eds:3: found 'junk', expected ", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace wtsim
