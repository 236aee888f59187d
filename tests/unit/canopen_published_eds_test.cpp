// The published EDS, config/can/wtsim-drive.eds, held against the emulated drive it describes: a
// canopen::DriveDevice built from the shipped drive file (config::emulated_device_config(file,
// master 16, consumer 300 ms)). The EDS is read with this test's own INI reader and CiA 306
// rules (not src/canopen/eds.cpp), and the device is asked over the bus with hand-built CiA 301
// SDO frames, so a drift either way fails:
//   - every object and sub-object the EDS lists exists in the device with that ObjectType,
//     ParameterName, DataType, AccessType, PDOMapping, limits and DefaultValue (as the device
//     declares it and as its fresh dictionary holds it);
//   - every object and sub-object of the device's dictionary is listed in the EDS, and probing
//     every index 0x0000..0xFFFF over SDO finds nothing the EDS lacks;
//   - over SDO every listed entry answers with its type's size, the configuration entries read
//     back their DefaultValue after power on, a read-only entry refuses a write (0x06010002)
//     and a writable one does not refuse it for its access.
// The generator (node 2) is the same device: the same EDS with $NODEID = 2, except 0x1008, which
// is each drive file's name.
// When the device changes on purpose, regenerate the EDS with wtsim_write_drive_eds (see
// tests/support/write_drive_eds.cpp), review the diff, and commit it.

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"
#include "frames.hpp"
#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/config/drive_file.hpp"

namespace wtsim {
namespace {

using Key = std::pair<std::uint16_t, std::uint8_t>;

std::string hex(std::uint32_t v, int digits) {
  std::ostringstream s;
  s << std::uppercase << std::hex;
  s.width(digits);
  s.fill('0');
  s << v;
  return s.str();
}

std::string where(Key k) {
  return hex(k.first, 4) + ":" + hex(k.second, 2);
}

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  const auto e = s.find_last_not_of(" \t\r");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

// ---- the EDS, by CiA 306 ----

// Sections and keys are case-insensitive (kept upper-case); ';' starts a comment line.
using Section = std::map<std::string, std::string>;
std::map<std::string, Section> read_ini(const std::string& text) {
  std::map<std::string, Section> ini;
  std::istringstream in(text);
  std::string line;
  Section* current = nullptr;
  for (int n = 1; std::getline(in, line); ++n) {
    line = trim(line);
    if (line.empty() || line[0] == ';') continue;
    if (line.front() == '[' && line.back() == ']') {
      const std::string name = upper(trim(line.substr(1, line.size() - 2)));
      if (ini.count(name))
        throw std::runtime_error("line " + std::to_string(n) + ": [" + name + "] twice");
      current = &ini[name];
      continue;
    }
    const auto eq = line.find('=');
    if (current == nullptr || eq == std::string::npos)
      throw std::runtime_error("line " + std::to_string(n) + ": not key=value in a section");
    const std::string key = upper(trim(line.substr(0, eq)));
    if (current->count(key))
      throw std::runtime_error("line " + std::to_string(n) + ": " + key + " twice");
    (*current)[key] = trim(line.substr(eq + 1));
  }
  return ini;
}

// A CiA 306 integer: decimal, 0x hexadecimal or 0-prefixed octal, plus $NODEID terms.
std::int64_t eds_number(const std::string& text, int node_id) {
  std::string t;
  for (char c : text)
    if (c != ' ') t += c;
  std::int64_t total = 0;
  std::size_t pos = 0;
  while (pos <= t.size()) {
    std::size_t end = t.find('+', pos + 1);
    if (end == std::string::npos) end = t.size();
    std::string term = t.substr(pos, end - pos);
    if (!term.empty() && term[0] == '+') term.erase(0, 1);
    if (upper(term) == "$NODEID") {
      total += node_id;
    } else {
      bool neg = !term.empty() && term[0] == '-';
      if (neg) term.erase(0, 1);
      int base = 10;
      if (term.size() > 2 && term[0] == '0' && (term[1] == 'x' || term[1] == 'X')) {
        base = 16;
        term.erase(0, 2);
      } else if (term.size() > 1 && term[0] == '0') {
        base = 8;
      }
      if (term.empty()) throw std::runtime_error("not an EDS number: '" + text + "'");
      std::size_t used = 0;
      const std::int64_t v = std::stoll(term, &used, base);
      if (used != term.size()) throw std::runtime_error("not an EDS number: '" + text + "'");
      total += neg ? -v : v;
    }
    pos = end;
    if (pos == t.size()) break;
  }
  return total;
}

struct EdsEntry {
  std::string name;
  std::uint16_t data_type = 0;
  std::string access;
  std::string default_text;
  bool pdo = false;
  std::optional<std::string> low, high;
};
struct EdsObject {
  std::string name;
  int object_type = 0x7;
  int sub_number = 0;
  std::string list;
};
struct Eds {
  std::map<std::string, Section> ini;
  std::map<std::uint16_t, EdsObject> objects;
  std::map<Key, EdsEntry> entries;
  std::vector<std::string> problems;  // what CiA 306 does not allow
};

EdsEntry read_entry(const Section& s, const std::string& name, std::vector<std::string>& problems) {
  EdsEntry e;
  const auto get = [&](const char* k) -> std::optional<std::string> {
    const auto it = s.find(k);
    if (it == s.end()) return std::nullopt;
    return it->second;
  };
  if (!get("PARAMETERNAME")) problems.push_back("[" + name + "] has no ParameterName");
  if (!get("DATATYPE")) problems.push_back("[" + name + "] has no DataType");
  if (!get("ACCESSTYPE")) problems.push_back("[" + name + "] has no AccessType");
  e.name = get("PARAMETERNAME").value_or("");
  e.data_type = static_cast<std::uint16_t>(eds_number(get("DATATYPE").value_or("0"), 0));
  std::string access = get("ACCESSTYPE").value_or("");
  std::transform(access.begin(), access.end(), access.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  static const std::set<std::string> kAccess = {"ro", "wo", "rw", "rww", "rwr", "const"};
  if (!kAccess.count(access)) problems.push_back("[" + name + "] AccessType '" + access + "'");
  e.access = access;
  e.default_text = get("DEFAULTVALUE").value_or("");
  const std::string pdo = get("PDOMAPPING").value_or("0");
  if (pdo != "0" && pdo != "1") problems.push_back("[" + name + "] PDOMapping '" + pdo + "'");
  e.pdo = pdo == "1";
  e.low = get("LOWLIMIT");
  e.high = get("HIGHLIMIT");
  return e;
}

Eds parse_eds(const std::string& text) {
  Eds eds;
  eds.ini = read_ini(text);
  std::set<std::string> listed;
  for (const char* list : {"MANDATORYOBJECTS", "OPTIONALOBJECTS", "MANUFACTUREROBJECTS"}) {
    const auto it = eds.ini.find(list);
    if (it == eds.ini.end()) {
      eds.problems.push_back(std::string("no [") + list + "]");
      continue;
    }
    const Section& s = it->second;
    const auto count = s.count("SUPPORTEDOBJECTS") ? eds_number(s.at("SUPPORTEDOBJECTS"), 0) : -1;
    if (static_cast<std::int64_t>(s.size()) - 1 != count)
      eds.problems.push_back(std::string("[") + list + "] SupportedObjects does not count it");
    for (std::int64_t i = 1; i <= count; ++i) {
      const auto k = s.find(std::to_string(i));
      if (k == s.end()) {
        eds.problems.push_back(std::string("[") + list + "] lacks " + std::to_string(i));
        continue;
      }
      const auto index = static_cast<std::uint16_t>(eds_number(k->second, 0));
      const std::string name = hex(index, 4);
      if (eds.objects.count(index)) eds.problems.push_back(name + " listed twice");
      const auto sec = eds.ini.find(name);
      if (sec == eds.ini.end()) {
        eds.problems.push_back(std::string("[") + list + "] lists " + name + ", no [" + name + "]");
        continue;
      }
      listed.insert(name);
      EdsObject& o = eds.objects[index];
      o.list = list;
      o.name = sec->second.count("PARAMETERNAME") ? sec->second.at("PARAMETERNAME") : "";
      o.object_type = sec->second.count("OBJECTTYPE")
                          ? static_cast<int>(eds_number(sec->second.at("OBJECTTYPE"), 0))
                          : 0x7;
      if (o.object_type == 0x7) {
        eds.entries[{index, 0}] = read_entry(sec->second, name, eds.problems);
        continue;
      }
      if (o.object_type != 0x8 && o.object_type != 0x9) {
        eds.problems.push_back("[" + name + "] ObjectType " + std::to_string(o.object_type));
        continue;
      }
      o.sub_number = sec->second.count("SUBNUMBER")
                         ? static_cast<int>(eds_number(sec->second.at("SUBNUMBER"), 0))
                         : -1;
      int subs = 0;
      for (const auto& [sname, ssec] : eds.ini) {
        const std::string prefix = name + "SUB";
        if (sname.rfind(prefix, 0) != 0) continue;
        const auto sub =
            static_cast<std::uint8_t>(std::stoul(sname.substr(prefix.size()), nullptr, 16));
        eds.entries[{index, sub}] = read_entry(ssec, sname, eds.problems);
        listed.insert(sname);
        ++subs;
      }
      if (subs != o.sub_number)
        eds.problems.push_back("[" + name + "] SubNumber " + std::to_string(o.sub_number) + ", " +
                               std::to_string(subs) + " sub-objects");
    }
  }
  // A section named like an object (or a sub-object) that no list names: a tool would not see it.
  for (const auto& [name, s] : eds.ini) {
    const bool object_like =
        name.size() >= 4 &&
        std::all_of(name.begin(), name.begin() + 4,
                    [](char c) { return std::isxdigit(static_cast<unsigned char>(c)) != 0; }) &&
        (name.size() == 4 || name.substr(4, 3) == "SUB");
    if (object_like && !listed.count(name))
      eds.problems.push_back("[" + name + "] is in no object list");
  }
  return eds;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

using test::kSource;
const std::string kEdsPath = kSource + "/config/can/wtsim-drive.eds";

// ---- CiA 301 facts, the test's own ----

struct TypeInfo {
  std::size_t size;  // 0: a string
  bool is_signed;
};
// CiA 301 Table 44, the types this device may use.
std::optional<TypeInfo> type_info(std::uint16_t code) {
  switch (code) {
    case 0x0001:
      return TypeInfo{1, false};  // BOOLEAN
    case 0x0002:
      return TypeInfo{1, true};  // INTEGER8
    case 0x0003:
      return TypeInfo{2, true};  // INTEGER16
    case 0x0004:
      return TypeInfo{4, true};  // INTEGER32
    case 0x0005:
      return TypeInfo{1, false};  // UNSIGNED8
    case 0x0006:
      return TypeInfo{2, false};  // UNSIGNED16
    case 0x0007:
      return TypeInfo{4, false};  // UNSIGNED32
    case 0x0009:
      return TypeInfo{0, false};  // VISIBLE_STRING
    default:
      return std::nullopt;
  }
}

// CiA 306 AccessType of the dictionary's access.
std::string access_text(canopen::Access a) {
  switch (a) {
    case canopen::Access::kRo:
      return "ro";
    case canopen::Access::kWo:
      return "wo";
    case canopen::Access::kRw:
      return "rw";
    case canopen::Access::kRww:
      return "rww";
    case canopen::Access::kRwr:
      return "rwr";
    case canopen::Access::kConst:
      return "const";
  }
  return "?";
}

std::int64_t le_value(const std::vector<std::uint8_t>& b, bool is_signed) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < b.size() && i < 8; ++i) v |= std::uint64_t{b[i]} << (8 * i);
  if (is_signed && !b.empty() && b.size() < 8 && (b.back() & 0x80))
    v |= ~std::uint64_t{0} << (8 * b.size());
  return static_cast<std::int64_t>(v);
}

// The EDS default of an entry compared with bytes (empty: ""), or a problem.
std::optional<std::string> default_mismatch(const EdsEntry& e, int node_id,
                                            const std::vector<std::uint8_t>& bytes) {
  const auto t = type_info(e.data_type);
  if (!t) return "DataType 0x" + hex(e.data_type, 4) + " is not one this test knows";
  if (t->size == 0) {
    const std::string s(bytes.begin(), bytes.end());
    if (s != e.default_text) return "DefaultValue '" + e.default_text + "', device '" + s + "'";
    return std::nullopt;
  }
  if (bytes.size() != t->size)
    return std::to_string(bytes.size()) + " bytes for a " + std::to_string(t->size) + "-byte type";
  const std::int64_t want = eds_number(e.default_text, node_id);
  const std::int64_t have = le_value(bytes, t->is_signed);
  // Unsigned values may be written as their two's complement and vice versa: compare the bits.
  const std::uint64_t mask = t->size == 8 ? ~0ull : (1ull << (8 * t->size)) - 1;
  if ((static_cast<std::uint64_t>(want) & mask) != (static_cast<std::uint64_t>(have) & mask))
    return "DefaultValue " + e.default_text + " (" + std::to_string(want) + "), device " +
           std::to_string(have);
  return std::nullopt;
}

// ---- the device's dictionary against the EDS ----

canopen::DriveDeviceConfig device_config(const std::string& drive_file) {
  return config::emulated_device_config(
      config::load_drive_file(kSource + "/config/drives/" + drive_file), 16, 300);
}

// Everything the dictionary declares against the EDS, both ways. `exempt`: entries whose
// DefaultValue legitimately differs (only the device name between the two nodes).
std::vector<std::string> dictionary_vs_eds(const Eds& eds, const canopen::DriveDevice& dev,
                                           const std::set<Key>& exempt = {}) {
  std::vector<std::string> p = eds.problems;
  const canopen::ObjectDictionary& od = dev.dictionary();
  const int node = od.node_id();
  for (const auto& [index, o] : eds.objects) {
    const canopen::ObjectInfo* info = od.find_object(index);
    if (!info) {
      p.push_back(hex(index, 4) + ": in the EDS, not in the device");
      continue;
    }
    if (static_cast<int>(info->type) != o.object_type)
      p.push_back(hex(index, 4) + ": ObjectType 0x" +
                  hex(static_cast<std::uint32_t>(o.object_type), 1) + ", device 0x" +
                  hex(static_cast<std::uint32_t>(info->type), 1));
    if (info->name != o.name)
      p.push_back(hex(index, 4) + ": ParameterName '" + o.name + "', device '" + info->name + "'");
  }
  for (const auto& [key, e] : eds.entries) {
    const canopen::EntryInfo* info = od.find(key.first, key.second);
    if (!info) {
      p.push_back(where(key) + ": in the EDS, not in the device");
      continue;
    }
    const canopen::EntrySpec& s = info->spec;
    const std::string w = where(key) + " (" + e.name + "): ";
    const auto obj = eds.objects.find(key.first);
    if (obj != eds.objects.end() && obj->second.object_type != 0x7 && s.name != e.name)
      p.push_back(w + "ParameterName, device '" + s.name + "'");
    if (static_cast<std::uint16_t>(s.type) != e.data_type)
      p.push_back(w + "DataType 0x" + hex(e.data_type, 4) + ", device 0x" +
                  hex(static_cast<std::uint16_t>(s.type), 4));
    if (access_text(s.access) != e.access)
      p.push_back(w + "AccessType " + e.access + ", device " + access_text(s.access));
    if (s.pdo_mappable != e.pdo)
      p.push_back(w + "PDOMapping " + std::to_string(e.pdo) + ", device " +
                  std::to_string(s.pdo_mappable));
    if (e.low.has_value() != s.low_limit.has_value() ||
        (e.low && eds_number(*e.low, node) != *s.low_limit))
      p.push_back(w + "LowLimit " + e.low.value_or("(none)"));
    if (e.high.has_value() != s.high_limit.has_value() ||
        (e.high && eds_number(*e.high, node) != *s.high_limit))
      p.push_back(w + "HighLimit " + e.high.value_or("(none)"));
    if (exempt.count(key)) continue;
    // The default as the device declares it ($NODEID-relative ones included) ...
    const auto t = type_info(e.data_type);
    if (t && t->size == 0) {
      if (s.default_string != e.default_text)
        p.push_back(w + "DefaultValue '" + e.default_text + "', device declares '" +
                    s.default_string + "'");
    } else if (t) {
      const std::int64_t declared = s.default_value + (s.node_id_relative ? node : 0);
      const bool relative = upper(e.default_text).find("$NODEID") != std::string::npos;
      if (relative != s.node_id_relative)
        p.push_back(w + "DefaultValue " + e.default_text +
                    ": $NODEID-relative in one, not the other");
      if (eds_number(e.default_text, node) != declared)
        p.push_back(w + "DefaultValue " + e.default_text + ", device declares " +
                    std::to_string(declared));
    }
    // ... and as its fresh dictionary holds it.
    const auto b = od.bytes(key.first, key.second);
    if (const auto m = default_mismatch(e, node, std::vector<std::uint8_t>(b.begin(), b.end())))
      p.push_back(w + *m + " (fresh dictionary)");
  }
  for (const canopen::ObjectInfo& o : od.objects())
    if (!eds.objects.count(o.index))
      p.push_back(hex(o.index, 4) + " (" + o.name + "): in the device, not in the EDS");
  for (const canopen::EntryInfo& e : od.entries())
    if (!eds.entries.count({e.index, e.spec.subindex}))
      p.push_back(where({e.index, e.spec.subindex}) + " (" + e.spec.name +
                  "): in the device, not in the EDS");
  return p;
}

// [DeviceInfo] against the device: the PDO counts and the identity.
std::vector<std::string> device_info_vs_device(const Eds& eds, const canopen::DriveDevice& dev) {
  std::vector<std::string> p;
  const auto it = eds.ini.find("DEVICEINFO");
  if (it == eds.ini.end()) return {"no [DeviceInfo]"};
  const Section& d = it->second;
  const canopen::ObjectDictionary& od = dev.dictionary();
  int rx = 0, tx = 0;
  for (const canopen::ObjectInfo& o : od.objects()) {
    rx += o.index >= 0x1400 && o.index <= 0x15FF;
    tx += o.index >= 0x1800 && o.index <= 0x19FF;
  }
  const auto num = [&](const char* k) { return d.count(k) ? eds_number(d.at(k), 0) : -1; };
  if (num("NROFRXPDO") != rx) p.push_back("NrOfRXPDO, device " + std::to_string(rx));
  if (num("NROFTXPDO") != tx) p.push_back("NrOfTXPDO, device " + std::to_string(tx));
  if (num("VENDORNUMBER") != od.value<std::uint32_t>(0x1018, 1))
    p.push_back("VendorNumber vs 0x1018:01");
  if (num("PRODUCTNUMBER") != od.value<std::uint32_t>(0x1018, 2))
    p.push_back("ProductNumber vs 0x1018:02");
  if (num("REVISIONNUMBER") != od.value<std::uint32_t>(0x1018, 3))
    p.push_back("RevisionNumber vs 0x1018:03");
  if (num("SIMPLEBOOTUPSLAVE") != 1) p.push_back("SimpleBootUpSlave is not 1");
  if (num("GRANULARITY") != 8) p.push_back("Granularity is not 8 (the device maps whole bytes)");
  for (const std::uint16_t m : {0x1000, 0x1001, 0x1018}) {
    const auto o = eds.objects.find(m);
    if (o == eds.objects.end() || o->second.list != "MANDATORYOBJECTS")
      p.push_back(hex(m, 4) + " is not in [MandatoryObjects]");
  }
  return p;
}

// ---- the device over the bus: SDO frames by hand (CiA 301 §7.2.4.3) ----

struct SdoResult {
  bool answered = false;
  std::uint32_t abort = 0;  // 0: success
  std::vector<std::uint8_t> data;
};

class Bus {
 public:
  explicit Bus(canopen::DriveDevice& d) : dev_(d) {
    dev_.power_on(0);
    for (can::Frame f; dev_.pop(f);) {
    }  // the boot-up
  }

  // One request, the device's SDO answer (other frames are not expected here).
  std::optional<can::Frame> ask(const std::vector<std::uint8_t>& request) {
    dev_.on_frame(test::frame(0x600u + node(), request), 0);
    std::optional<can::Frame> answer;
    for (can::Frame f; dev_.pop(f);) {
      if (f.id == 0x580u + node() && f.len == 8 && !answer) answer = f;
    }
    return answer;
  }

  SdoResult upload(std::uint16_t index, std::uint8_t sub) {
    SdoResult r;
    const auto lo = static_cast<std::uint8_t>(index & 0xFF),
               hi = static_cast<std::uint8_t>(index >> 8);
    auto a = ask({0x40, lo, hi, sub, 0, 0, 0, 0});
    if (!a) return r;
    r.answered = true;
    const std::uint8_t cmd = a->data[0];
    if (cmd == 0x80) {
      r.abort = le32(*a, 4);
      return r;
    }
    if ((cmd & 0xE0) != 0x40 || a->data[1] != lo || a->data[2] != hi || a->data[3] != sub) {
      r.abort = 0xFFFFFFFF;  // not an answer to this upload
      return r;
    }
    if (cmd & 0x02) {  // expedited: e = 1; s = 1: n = bits 2..3 unused bytes
      const std::size_t n = (cmd & 0x01) ? 4u - ((cmd >> 2) & 3u) : 4u;
      r.data.assign(a->data + 4, a->data + 4 + n);
      return r;
    }
    const std::uint32_t size = (cmd & 0x01) ? le32(*a, 4) : 0xFFFFFFFF;
    for (std::uint8_t toggle = 0; r.data.size() < 4096; toggle ^= 0x10) {
      auto s = ask({static_cast<std::uint8_t>(0x60 | toggle), 0, 0, 0, 0, 0, 0, 0});
      if (!s || s->data[0] == 0x80 || (s->data[0] & 0xE0) != 0x00 ||
          (s->data[0] & 0x10) != toggle) {
        r.abort = s && s->data[0] == 0x80 ? le32(*s, 4) : 0xFFFFFFFF;
        return r;
      }
      const std::size_t unused = (s->data[0] >> 1) & 7u;
      r.data.insert(r.data.end(), s->data + 1, s->data + 8 - unused);
      if (s->data[0] & 0x01) break;
    }
    if (size != 0xFFFFFFFF && r.data.size() != size) r.abort = 0xFFFFFFFF;
    return r;
  }

  // An expedited download of 1..4 bytes.
  SdoResult download(std::uint16_t index, std::uint8_t sub, std::vector<std::uint8_t> value) {
    SdoResult r;
    value.resize(std::min<std::size_t>(std::max<std::size_t>(value.size(), 1), 4));
    const auto n = static_cast<std::uint8_t>(4 - value.size());
    std::vector<std::uint8_t> req = {static_cast<std::uint8_t>(0x23 | (n << 2)),
                                     static_cast<std::uint8_t>(index & 0xFF),
                                     static_cast<std::uint8_t>(index >> 8),
                                     sub,
                                     0,
                                     0,
                                     0,
                                     0};
    std::copy(value.begin(), value.end(), req.begin() + 4);
    auto a = ask(req);
    if (!a) return r;
    r.answered = true;
    if (a->data[0] == 0x80)
      r.abort = le32(*a, 4);
    else if (a->data[0] != 0x60)
      r.abort = 0xFFFFFFFF;
    return r;
  }

  std::uint8_t node() const { return dev_.config().node_id; }

 private:
  static std::uint32_t le32(const can::Frame& f, int at) {
    return std::uint32_t{f.data[at]} | std::uint32_t{f.data[at + 1]} << 8 |
           std::uint32_t{f.data[at + 2]} << 16 | std::uint32_t{f.data[at + 3]} << 24;
  }
  canopen::DriveDevice& dev_;
};

// What the device answers over SDO (after power on, pre-operational) against the EDS.
std::vector<std::string> bus_vs_eds(const Eds& eds, canopen::DriveDevice& dev,
                                    const std::set<Key>& exempt = {}) {
  std::vector<std::string> p;
  Bus bus(dev);
  const int node = bus.node();
  for (const auto& [key, e] : eds.entries) {
    const std::string w = where(key) + " (" + e.name + "): ";
    const SdoResult r = bus.upload(key.first, key.second);
    if (!r.answered) {
      p.push_back(w + "no SDO answer");
      continue;
    }
    if (e.access == "wo") {
      if (r.abort != 0x06010001)
        p.push_back(w + "wo, but an upload is not refused with 0x06010001");
    } else if (r.abort != 0) {
      p.push_back(w + "upload aborted 0x" + hex(r.abort, 8));
      continue;
    } else {
      const auto t = type_info(e.data_type);
      if (t && t->size != 0 && r.data.size() != t->size)
        p.push_back(w + std::to_string(r.data.size()) + " bytes uploaded for a " +
                    std::to_string(t->size) + "-byte type");
      // Configuration reads back its default after power on; process input data (ro and
      // TPDO-mappable: statusword, actual values, error register/code) is the device's live state.
      const bool process_input = e.access == "ro" && e.pdo;
      if (!process_input && !exempt.count(key))
        if (const auto m = default_mismatch(e, node, r.data)) p.push_back(w + *m + " (SDO upload)");
    }
    // Writing back what it holds: refused for access exactly when the EDS says read-only.
    if (e.access != "wo" && r.abort == 0) {
      std::vector<std::uint8_t> v = r.data;
      if (v.size() > 4) v.resize(4);
      const SdoResult wr = bus.download(key.first, key.second, v);
      const bool read_only = e.access == "ro" || e.access == "const";
      if (read_only && wr.abort != 0x06010002)
        p.push_back(w + e.access + ", but a download is not refused with 0x06010002 (0x" +
                    hex(wr.abort, 8) + ")");
      if (!read_only && wr.abort == 0x06010002)
        p.push_back(w + e.access + ", but a download is refused as read-only");
    }
  }
  // Nothing the device answers is missing: every index, then the subindexes of what exists.
  for (std::uint32_t index = 0; index <= 0xFFFF; ++index) {
    const auto i = static_cast<std::uint16_t>(index);
    const SdoResult r = bus.upload(i, 0);
    if (r.answered && r.abort == 0x06020000) continue;
    if (!eds.objects.count(i))
      p.push_back(hex(i, 4) + ": the device answers it (0x" + hex(r.abort, 8) +
                  "), the EDS lacks it");
    for (unsigned sub = 0; sub <= 0xFF; ++sub) {
      const auto s = static_cast<std::uint8_t>(sub);
      const SdoResult rs = sub == 0 ? r : bus.upload(i, s);
      const bool exists = rs.answered && rs.abort != 0x06090011 && rs.abort != 0x06020000;
      if (exists != (eds.entries.count({i, s}) != 0))
        p.push_back(where({i, s}) + (exists ? ": answered, not in the EDS"
                                            : ": in the EDS, the device says no such subindex"));
    }
  }
  return p;
}

using test::joined;

// ---- the tests ----

TEST(CanopenPublishedEds, IsAValidEdsByCia306) {
  const Eds eds = parse_eds(read_file(kEdsPath));
  EXPECT_TRUE(eds.problems.empty()) << joined(eds.problems);
  EXPECT_EQ(eds.ini.at("FILEINFO").at("EDSVERSION"), "4.0");
  EXPECT_EQ(eds.ini.at("FILEINFO").at("FILENAME"), "wtsim-drive.eds");
  // CiA 402 in the device type's low word, the default PDO mapping of the session.
  EXPECT_EQ(eds_number(eds.entries.at({0x1000, 0}).default_text, 1) & 0xFFFF, 402);
  EXPECT_EQ(eds_number(eds.entries.at({0x1800, 1}).default_text, 1), 0x40000181);  // bit 30: no RTR
  EXPECT_EQ(eds_number(eds.entries.at({0x1400, 1}).default_text, 2), 0x202);
  EXPECT_EQ(eds_number(eds.entries.at({0x1014, 0}).default_text, 2), 0x082);
  EXPECT_EQ(eds_number(eds.entries.at({0x1A00, 1}).default_text, 1), 0x60410010);
  EXPECT_EQ(eds_number(eds.entries.at({0x1A00, 2}).default_text, 1), 0x606C0020);
  EXPECT_EQ(eds_number(eds.entries.at({0x1A00, 3}).default_text, 1), 0x60770010);
  EXPECT_EQ(eds_number(eds.entries.at({0x1600, 1}).default_text, 1), 0x60400010);
  EXPECT_EQ(eds_number(eds.entries.at({0x1600, 2}).default_text, 1), 0x60710010);
  // The shipped drive files' units: 100 N m rated, 10^-3 min^-1, +-400 N m, 100 ms heartbeat,
  // the master (16) watched for 300 ms.
  EXPECT_EQ(eds_number(eds.entries.at({0x6076, 0}).default_text, 1), 100'000);
  EXPECT_EQ(eds_number(eds.entries.at({0x60A9, 0}).default_text, 1), 0xFDB44700);
  EXPECT_EQ(eds_number(eds.entries.at({0x6072, 0}).default_text, 1), 4000);
  EXPECT_EQ(eds_number(eds.entries.at({0x1017, 0}).default_text, 1), 100);
  EXPECT_EQ(eds_number(eds.entries.at({0x1016, 1}).default_text, 1), (16 << 16) | 300);
}

TEST(CanopenPublishedEds, DriveDictionaryMatchesItBothWays) {
  const Eds eds = parse_eds(read_file(kEdsPath));
  const canopen::DriveDevice dev(device_config("wtsim-emulated.yaml"));
  const auto p = dictionary_vs_eds(eds, dev);
  EXPECT_TRUE(p.empty()) << joined(p);
  const auto d = device_info_vs_device(eds, dev);
  EXPECT_TRUE(d.empty()) << joined(d);
}

TEST(CanopenPublishedEds, DriveAnswersOverSdoAsItSays) {
  const Eds eds = parse_eds(read_file(kEdsPath));
  canopen::DriveDevice dev(device_config("wtsim-emulated.yaml"));
  const auto p = bus_vs_eds(eds, dev);
  EXPECT_TRUE(p.empty()) << joined(p);
}

TEST(CanopenPublishedEds, GeneratorIsTheSameDeviceAtNode2) {
  const Eds eds = parse_eds(read_file(kEdsPath));
  const canopen::DriveDeviceConfig c = device_config("wtsim-emulated-generator.yaml");
  ASSERT_EQ(c.node_id, 2);
  canopen::DriveDevice dev(c);
  // The same device, 0x1008 included; every object the EDS's, with $NODEID = 2.
  EXPECT_EQ(eds.entries.at({0x1008, 0}).default_text, "wtsim emulated drive");
  EXPECT_EQ(dev.dictionary().get_string(0x1008, 0), "wtsim emulated drive");
  const auto p = dictionary_vs_eds(eds, dev);
  EXPECT_TRUE(p.empty()) << joined(p);
  const auto b = bus_vs_eds(eds, dev);
  EXPECT_TRUE(b.empty()) << joined(b);
}

// The checks above are not vacuous: the published text with one thing changed fails them.
std::string with_key(std::string text, const std::string& section, const std::string& key,
                     const std::string& value) {
  const auto s = text.find("[" + section + "]\n");
  if (s == std::string::npos) throw std::runtime_error("no [" + section + "]");
  const auto k = text.find("\n" + key + "=", s);
  const auto next = text.find("\n[", s + 1);
  if (k == std::string::npos || (next != std::string::npos && k > next))
    throw std::runtime_error("no " + key + " in [" + section + "]");
  const auto end = text.find('\n', k + 1);
  return text.replace(k + 1, end - k - 1, key + "=" + value);
}

TEST(CanopenPublishedEds, ADriftedEdsFails) {
  const std::string text = read_file(kEdsPath);
  const canopen::DriveDevice dev(device_config("wtsim-emulated.yaml"));
  const auto fails = [&](const std::string& t) {
    const Eds eds = parse_eds(t);
    return !dictionary_vs_eds(eds, dev).empty();
  };
  ASSERT_FALSE(fails(text));
  EXPECT_TRUE(fails(with_key(text, "6076", "DefaultValue", "0x186A1")));
  EXPECT_TRUE(fails(with_key(text, "1800sub1", "DefaultValue", "$NODEID+0x181")));
  EXPECT_TRUE(fails(with_key(text, "1800sub1", "DefaultValue", "0x181")));  // not $NODEID-relative
  EXPECT_TRUE(fails(with_key(text, "6040", "AccessType", "rw")));
  EXPECT_TRUE(fails(with_key(text, "6077", "PDOMapping", "0")));
  EXPECT_TRUE(fails(with_key(text, "6071", "DataType", "0x0006")));
  EXPECT_TRUE(fails(with_key(text, "605A", "HighLimit", "7")));
  EXPECT_TRUE(fails(with_key(text, "1008", "DefaultValue", "another drive")));
  EXPECT_TRUE(fails(with_key(text, "1018", "SubNumber", "4")));
  // An object the device has, left out of the list (its section then is in no list either).
  std::string missing = with_key(text, "OptionalObjects", "SupportedObjects", "43");
  missing.erase(missing.find("44=0x6502\n"), 10);
  EXPECT_TRUE(fails(missing));
  // An object the device lacks.
  std::string extra = with_key(text, "OptionalObjects", "SupportedObjects", "45");
  extra.replace(extra.find("44=0x6502\n"), 10, "44=0x6502\n45=0x6064\n");
  extra +=
      "\n[6064]\nParameterName=Position actual value\nObjectType=0x7\nDataType=0x0004\n"
      "AccessType=ro\nDefaultValue=0\nPDOMapping=1\n";
  EXPECT_TRUE(fails(extra));
  // And over the bus.
  canopen::DriveDevice dev2(device_config("wtsim-emulated.yaml"));
  EXPECT_FALSE(
      bus_vs_eds(parse_eds(with_key(text, "6087", "DefaultValue", "0x2711")), dev2).empty());
}

}  // namespace
}  // namespace wtsim
