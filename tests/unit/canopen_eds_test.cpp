// The EDS read back with a minimal INI reader of the test's own: every object and entry of the
// dictionary is there with CiA 306's keys, and every DefaultValue is what the device answers.
#include "wtsim/canopen/eds.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "common.hpp"
#include "wtsim/canopen/pdo.hpp"

namespace wtsim::canopen {
namespace {

// [section] then key=value lines; ';' starts a comment line. Records duplicate sections/keys.
struct Ini {
  std::map<std::string, std::map<std::string, std::string>> sections;
  std::vector<std::string> duplicates;
  bool has(const std::string& s, const std::string& k) const {
    const auto it = sections.find(s);
    return it != sections.end() && it->second.count(k) != 0;
  }
  std::string at(const std::string& s, const std::string& k) const {
    const auto it = sections.find(s);
    if (it == sections.end()) return "<no section " + s + ">";
    const auto kv = it->second.find(k);
    return kv == it->second.end() ? "<no key " + s + "." + k + ">" : kv->second;
  }
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  const auto e = s.find_last_not_of(" \t\r");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

Ini parse_ini(const std::string& text) {
  Ini ini;
  std::istringstream in(text);
  std::string line, section;
  while (std::getline(in, line)) {
    line = trim(line);
    if (line.empty() || line[0] == ';') continue;
    if (line.front() == '[' && line.back() == ']') {
      section = line.substr(1, line.size() - 2);
      if (ini.sections.count(section)) ini.duplicates.push_back(section);
      ini.sections[section];
      continue;
    }
    const auto eq = line.find('=');
    if (eq == std::string::npos) {
      ini.duplicates.push_back("malformed: " + line);
      continue;
    }
    const std::string key = trim(line.substr(0, eq));
    if (ini.sections[section].count(key)) ini.duplicates.push_back(section + "." + key);
    ini.sections[section][key] = trim(line.substr(eq + 1));
  }
  return ini;
}

std::uint64_t parse_uint(const std::string& s) {
  return std::strtoull(s.c_str(), nullptr, 0);  // 0x... hex, else decimal
}

std::string hex4(unsigned v) {
  char b[8];
  std::snprintf(b, sizeof b, "%04X", v);
  return b;
}

using test::spec;

struct Drive {
  static constexpr std::uint8_t kNode = 3;
  ObjectDictionary od{kNode};
  std::vector<std::unique_ptr<Tpdo>> tpdos;
  std::vector<std::unique_ptr<Rpdo>> rpdos;
  Drive() {
    add_identity_objects(
        od, {0x00020192, 0x000004D2, 0x57540001, 0x00010000, 42, "wtsim drive emulator"});
    od.add_var(0x1017, spec("Producer heartbeat time", DataType::kUnsigned16, Access::kRw, 100));
    od.add_var(0x2000, spec("Zero gain", DataType::kReal32, Access::kRw, 0));
    od.add_var(0x2001, spec("Enable", DataType::kBoolean, Access::kRw, 1));
    od.add_object(0x2010, ObjectType::kArray, "Offsets");
    for (std::uint8_t i = 1; i <= 2; ++i) {
      EntrySpec e = spec("Offset", DataType::kInteger16, Access::kRw, -i * 10);
      e.subindex = i;
      od.add_entry(0x2010, e);
    }
    EntrySpec blob = spec("Blob", DataType::kDomain, Access::kRw, 0);
    blob.capacity = 16;
    od.add_var(0x2020, blob);
    od.add_var(0x2030, spec("Command only", DataType::kUnsigned32, Access::kWo, 7));
    od.add_var(0x6040, spec("Controlword", DataType::kUnsigned16, Access::kRww, 0, true));
    od.add_var(0x6041, spec("Statusword", DataType::kUnsigned16, Access::kRo, 0, true));
    od.add_var(0x6060, spec("Modes of operation", DataType::kInteger8, Access::kRw, 10, true));
    od.add_var(0x6061,
               spec("Modes of operation display", DataType::kInteger8, Access::kRo, 0, true));
    od.add_var(0x606C, spec("Velocity actual value", DataType::kInteger32, Access::kRo, 0, true));
    od.add_var(0x6071, spec("Target torque", DataType::kInteger16, Access::kRww, 0, true));
    EntrySpec max = spec("Max torque", DataType::kUnsigned16, Access::kRw, 3000);
    max.low_limit = 0;
    max.high_limit = 5000;
    od.add_var(0x6072, max);
    od.add_var(0x6077, spec("Torque actual value", DataType::kInteger16, Access::kRo, 0, true));
    od.add_var(0x6502, spec("Supported drive modes", DataType::kUnsigned32, Access::kConst, 0x200));
    EntrySpec f = spec("Gain", DataType::kReal32, Access::kRw, 0);
    f.default_real = 0.25f;
    od.add_var(0x2002, f);

    PdoConfig r1;
    r1.number = 1;
    r1.mapping = {pdo_map_entry(0x6040, 0, 16), pdo_map_entry(0x6071, 0, 16)};
    rpdos.push_back(std::make_unique<Rpdo>(od, r1));
    PdoConfig t1;
    t1.number = 1;
    t1.mapping = {pdo_map_entry(0x6041, 0, 16), pdo_map_entry(0x606C, 0, 32),
                  pdo_map_entry(0x6077, 0, 16)};
    tpdos.push_back(std::make_unique<Tpdo>(od, t1));
    PdoConfig t2;
    t2.number = 2;
    t2.valid = false;
    t2.transmission_type = 255;
    tpdos.push_back(std::make_unique<Tpdo>(od, t2));
  }
};

EdsInfo info() {
  EdsInfo i;
  i.file_name = "wtsim-drive.eds";
  i.description = "wtsim CiA 402 drive emulator";
  i.created_by = "wtsim";
  i.vendor_name = "wtsim";
  i.vendor_number = 0x4D2;
  i.product_name = "wtsim drive emulator";
  i.product_number = 0x57540001;
  i.revision_number = 0x00010000;
  i.baud_rates_kbit = {250, 500, 1000};
  return i;
}

const char* access_text(Access a) {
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
  return "?";
}

// The bytes a DefaultValue stands for, read independently of the writer.
std::vector<std::uint8_t> default_bytes(const std::string& v, DataType t, std::uint8_t node) {
  if (t == DataType::kVisibleString) return {v.begin(), v.end()};
  std::uint32_t raw = 0;
  if (t == DataType::kReal32) {
    const float f = std::strtof(v.c_str(), nullptr);
    std::memcpy(&raw, &f, 4);
  } else if (v.rfind("$NODEID+", 0) == 0) {
    raw = static_cast<std::uint32_t>(parse_uint(v.substr(8)) + node);
  } else if (t == DataType::kInteger8 || t == DataType::kInteger16 || t == DataType::kInteger32) {
    raw = static_cast<std::uint32_t>(std::strtoll(v.c_str(), nullptr, 0));
  } else {
    raw = static_cast<std::uint32_t>(parse_uint(v));
  }
  std::vector<std::uint8_t> b(fixed_size(t));
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = static_cast<std::uint8_t>(raw >> (8 * i));
  return b;
}

TEST(canopen_eds, FileAndDeviceInfo) {
  Drive d;
  const Ini ini = parse_ini(write_eds(d.od, info()));
  EXPECT_TRUE(ini.duplicates.empty()) << ini.duplicates.front();
  EXPECT_EQ(ini.at("FileInfo", "FileName"), "wtsim-drive.eds");
  EXPECT_EQ(ini.at("FileInfo", "EDSVersion"), "4.0");
  EXPECT_TRUE(ini.has("FileInfo", "CreationDate"));
  EXPECT_EQ(ini.at("DeviceInfo", "VendorName"), "wtsim");
  EXPECT_EQ(parse_uint(ini.at("DeviceInfo", "VendorNumber")), 0x4D2u);
  EXPECT_EQ(ini.at("DeviceInfo", "ProductName"), "wtsim drive emulator");
  EXPECT_EQ(parse_uint(ini.at("DeviceInfo", "ProductNumber")), 0x57540001u);
  EXPECT_EQ(parse_uint(ini.at("DeviceInfo", "RevisionNumber")), 0x00010000u);
  EXPECT_EQ(ini.at("DeviceInfo", "SimpleBootUpSlave"), "1");
  EXPECT_EQ(ini.at("DeviceInfo", "SimpleBootUpMaster"), "0");
  EXPECT_EQ(ini.at("DeviceInfo", "Granularity"), "8");
  EXPECT_EQ(ini.at("DeviceInfo", "NrOfRXPDO"), "1");
  EXPECT_EQ(ini.at("DeviceInfo", "NrOfTXPDO"), "2");
  for (const int r : {10, 20, 50, 125, 800})
    EXPECT_EQ(ini.at("DeviceInfo", "BaudRate_" + std::to_string(r)), "0") << r;
  for (const int r : {250, 500, 1000})
    EXPECT_EQ(ini.at("DeviceInfo", "BaudRate_" + std::to_string(r)), "1") << r;
}

TEST(canopen_eds, ObjectListsHoldEveryObjectOnceInItsPlace) {
  Drive d;
  const Ini ini = parse_ini(write_eds(d.od, info()));
  std::map<unsigned, std::string> where;
  for (const char* list : {"MandatoryObjects", "OptionalObjects", "ManufacturerObjects"}) {
    const std::size_t n = parse_uint(ini.at(list, "SupportedObjects"));
    ASSERT_EQ(ini.sections.at(list).size(), n + 1) << list;
    for (std::size_t i = 1; i <= n; ++i) {
      const auto idx = static_cast<unsigned>(parse_uint(ini.at(list, std::to_string(i))));
      EXPECT_TRUE(where.emplace(idx, list).second) << "listed twice: " << hex4(idx);
    }
  }
  EXPECT_EQ(parse_uint(ini.at("MandatoryObjects", "SupportedObjects")), 3u);
  EXPECT_EQ(ini.at("MandatoryObjects", "1"), "0x1000");
  EXPECT_EQ(ini.at("MandatoryObjects", "2"), "0x1001");
  EXPECT_EQ(ini.at("MandatoryObjects", "3"), "0x1018");
  ASSERT_EQ(where.size(), d.od.objects().size());
  for (const ObjectInfo& o : d.od.objects()) {
    const char* expected = (o.index == 0x1000 || o.index == 0x1001 || o.index == 0x1018)
                               ? "MandatoryObjects"
                           : (o.index >= 0x2000 && o.index <= 0x5FFF) ? "ManufacturerObjects"
                                                                      : "OptionalObjects";
    EXPECT_EQ(where[o.index], expected) << hex4(o.index);
  }
}

TEST(canopen_eds, EveryEntryWithItsTypeAccessMappingAndTheDevicesDefault) {
  Drive d;
  const Ini ini = parse_ini(write_eds(d.od, info()));
  for (const ObjectInfo& o : d.od.objects()) {
    const std::string sec = hex4(o.index);
    ASSERT_TRUE(ini.sections.count(sec)) << sec;
    EXPECT_EQ(ini.at(sec, "ParameterName"), o.name);
    EXPECT_EQ(parse_uint(ini.at(sec, "ObjectType")), static_cast<unsigned>(o.type)) << sec;
    if (o.type != ObjectType::kVar) {
      std::size_t n = 0;
      for (const EntryInfo& e : d.od.entries()) n += e.index == o.index ? 1 : 0;
      EXPECT_EQ(parse_uint(ini.at(sec, "SubNumber")), n) << sec;
    }
  }
  std::size_t checked = 0;
  for (const EntryInfo& e : d.od.entries()) {
    const ObjectInfo* o = d.od.find_object(e.index);
    char sub[8];
    std::snprintf(sub, sizeof sub, "sub%X", e.spec.subindex);
    const std::string sec = hex4(e.index) + (o->type == ObjectType::kVar ? "" : sub);
    ASSERT_TRUE(ini.sections.count(sec)) << sec;
    if (o->type != ObjectType::kVar) {
      EXPECT_EQ(ini.at(sec, "ParameterName"), e.spec.name) << sec;
      EXPECT_EQ(parse_uint(ini.at(sec, "ObjectType")), 0x7u) << sec;
    }
    EXPECT_EQ(parse_uint(ini.at(sec, "DataType")), static_cast<unsigned>(e.spec.type)) << sec;
    EXPECT_EQ(ini.at(sec, "DataType").size(), 6u) << sec;  // 0x0007
    EXPECT_EQ(ini.at(sec, "AccessType"), access_text(e.spec.access)) << sec;
    EXPECT_EQ(ini.at(sec, "PDOMapping"), e.spec.pdo_mappable ? "1" : "0") << sec;
    if (e.spec.type == DataType::kDomain) {
      EXPECT_FALSE(ini.has(sec, "DefaultValue")) << sec;
      continue;
    }
    ASSERT_TRUE(ini.has(sec, "DefaultValue")) << sec;
    // What the device holds after start-up, as the bus would read it (SDO upload where allowed).
    std::vector<std::uint8_t> device(64);
    std::size_t n = 0;
    if (readable(e.spec.access)) {
      ASSERT_EQ(d.od.sdo_read(e.index, e.spec.subindex, device, n), 0u) << sec;
      device.resize(n);
    } else {
      const auto b = d.od.bytes(e.index, e.spec.subindex);
      device.assign(b.begin(), b.end());
    }
    EXPECT_EQ(default_bytes(ini.at(sec, "DefaultValue"), e.spec.type, Drive::kNode), device)
        << sec << " DefaultValue=" << ini.at(sec, "DefaultValue");
    ++checked;
  }
  EXPECT_GT(checked, 40u);
}

TEST(canopen_eds, NodeRelativeDefaultsAndLimits) {
  Drive d;
  const Ini ini = parse_ini(write_eds(d.od, info()));
  EXPECT_EQ(ini.at("1800sub1", "DefaultValue"), "$NODEID+0x40000180");
  EXPECT_EQ(ini.at("1801sub1", "DefaultValue"), "$NODEID+0xC0000280");  // TPDO2 not valid
  EXPECT_EQ(ini.at("1400sub1", "DefaultValue"), "$NODEID+0x200");
  EXPECT_EQ(ini.at("1A00sub0", "AccessType"), "rw");
  EXPECT_EQ(ini.at("1A00sub0", "DefaultValue"), "0x3");
  EXPECT_EQ(ini.at("1A00sub2", "DefaultValue"), "0x606C0020");
  EXPECT_EQ(ini.at("1008", "DefaultValue"), "wtsim drive emulator");
  EXPECT_EQ(ini.at("1008", "AccessType"), "const");
  EXPECT_EQ(ini.at("1000", "DefaultValue"), "0x20192");
  EXPECT_EQ(ini.at("6060", "DefaultValue"), "10");
  EXPECT_EQ(ini.at("2010sub2", "DefaultValue"), "-20");
  EXPECT_EQ(parse_uint(ini.at("6072", "HighLimit")), 5000u);
  EXPECT_EQ(parse_uint(ini.at("6072", "LowLimit")), 0u);
  EXPECT_FALSE(ini.has("6071", "HighLimit"));
  EXPECT_EQ(ini.at("1018", "SubNumber"), "5");
}

TEST(canopen_eds, RefusesADictionaryWithoutTheMandatoryObjects) {
  ObjectDictionary od(1);
  od.add_var(0x1000, spec("Device type", DataType::kUnsigned32, Access::kRo, 0));
  od.add_var(0x1001, spec("Error register", DataType::kUnsigned8, Access::kRo, 0));
  EXPECT_THROW(write_eds(od, info()), std::invalid_argument);  // no 0x1018
  Drive d;
  EdsInfo bad = info();
  bad.baud_rates_kbit = {100};
  EXPECT_THROW(write_eds(d.od, bad), std::invalid_argument);
}

}  // namespace
}  // namespace wtsim::canopen
