// The EDS reader (CiA 306 v1.3): INI text into canopen::Eds, every malformed line an EdsError
// naming it. See include/wtsim/canopen/eds.hpp for what it accepts and refuses.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <system_error>
#include <utility>

#include "wtsim/canopen/eds.hpp"
#include "wtsim/canopen/hex.hpp"

namespace wtsim::canopen {

namespace {

// ---- text ----

std::string_view trim(std::string_view s) {
  constexpr std::string_view kSpace = " \t\r\n\v\f";
  const auto b = s.find_first_not_of(kSpace);
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(kSpace);
  return s.substr(b, e - b + 1);
}

std::string upper(std::string_view s) {
  std::string u(s);
  for (char& c : u) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return u;
}

std::string lower(std::string_view s) {
  std::string u(s);
  for (char& c : u) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return u;
}

// Text from the file for a message: quoted, at most 60 characters, control bytes as '?'.
std::string quote(std::string_view s) {
  std::string q = "'";
  for (std::size_t i = 0; i < s.size() && i < 60; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    q += (c < 0x20 || c == 0x7F) ? '?' : static_cast<char>(c);
  }
  if (s.size() > 60) q += "...";
  return q + "'";
}

bool is_hex_digit(char c) {
  return std::isxdigit(static_cast<unsigned char>(c)) != 0;
}

// ---- errors ----

struct Context {
  const std::string& source;

  [[noreturn]] void fail(int line, const std::string& found, const std::string& expected) const {
    throw EdsError(source + ":" + std::to_string(line) + ": found " + found + ", expected " +
                   expected);
  }
};

// ---- the INI layer ----

struct Value {
  std::string text;  // trimmed
  int line = 0;
};

struct Section {
  std::string name;  // upper-case, as the lookups use it
  int line = 0;
  std::map<std::string, Value> keys;  // upper-case keys

  const Value* get(const char* key) const {
    const auto it = keys.find(key);
    return it == keys.end() ? nullptr : &it->second;
  }
  std::string text(const char* key) const {
    const Value* v = get(key);
    return v ? v->text : std::string();
  }
};

struct Ini {
  std::vector<Section> sections;             // in the file's order
  std::map<std::string, std::size_t> named;  // upper-case name -> sections[]

  const Section* get(const std::string& name) const {
    const auto it = named.find(name);
    return it == named.end() ? nullptr : &sections[it->second];
  }
};

Ini parse_ini(std::string_view text, const Context& c) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // a UTF-8 byte order mark
  Ini ini;
  int n = 0;
  for (std::size_t pos = 0; pos < text.size();) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = trim(text.substr(pos, end - pos));
    pos = end + 1;
    ++n;
    if (line.empty() || line.front() == ';') continue;
    if (line.front() == '[') {
      const std::string name = line.size() >= 2 && line.back() == ']'
                                   ? upper(trim(line.substr(1, line.size() - 2)))
                                   : std::string();
      if (name.empty()) c.fail(n, quote(line), "a section name in brackets, e.g. [DeviceInfo]");
      const auto [it, fresh] = ini.named.emplace(name, ini.sections.size());
      if (!fresh)
        c.fail(n, "[" + name + "] again",
               "each section once (first at line " + std::to_string(ini.sections[it->second].line) +
                   ")");
      ini.sections.push_back(Section{name, n, {}});
      continue;
    }
    const auto eq = line.find('=');
    if (eq == std::string_view::npos)
      c.fail(n, quote(line), "a [section], a key=value line or a ;comment");
    const std::string key = upper(trim(line.substr(0, eq)));
    if (key.empty()) c.fail(n, quote(line), "a key before '='");
    if (ini.sections.empty()) c.fail(n, "key " + key + " before any section", "a [section] first");
    Section& s = ini.sections.back();
    const auto [it, fresh] = s.keys.emplace(key, Value{std::string(trim(line.substr(eq + 1))), n});
    if (!fresh)
      c.fail(n, key + " again in [" + s.name + "]",
             "each key once (first at line " + std::to_string(it->second.line) + ")");
  }
  return ini;
}

// ---- numbers (CiA 306 §4.6.3) ----

// One unsigned literal: decimal, 0x/0X hexadecimal, or octal after a leading 0.
bool parse_literal(std::string_view t, std::uint64_t& out) {
  int base = 10;
  if (t.size() >= 2 && t[0] == '0' && (t[1] == 'x' || t[1] == 'X')) {
    base = 16;
    t.remove_prefix(2);
  } else if (t.size() >= 2 && t[0] == '0') {
    base = 8;
    t.remove_prefix(1);
  }
  if (t.empty()) return false;
  const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), out, base);
  return ec == std::errc() && p == t.data() + t.size();
}

struct Number {
  std::int64_t value = 0;  // the constant terms' sum
  bool node_relative = false;
  bool wide = false;  // one unsigned literal above INT64_MAX: `value` holds its bits
};

// Terms joined by '+' or '-', the first one optionally signed, each a literal or $NODEID (at
// most once, added): "0x180", "-3", "$NODEID+0x180", "0x80000000+$NODEID+0x400".
std::optional<Number> parse_number(std::string_view text) {
  std::string s;
  for (const char ch : text)
    if (ch != ' ' && ch != '\t') s += ch;
  if (s.empty()) return std::nullopt;
  Number r;
  int literals = 0;
  for (std::size_t i = 0; i < s.size();) {
    bool negative = false;
    if (s[i] == '+' || s[i] == '-') {
      negative = s[i] == '-';
      ++i;
    } else if (i != 0) {
      return std::nullopt;
    }
    std::size_t j = s.find_first_of("+-", i);
    if (j == std::string::npos) j = s.size();
    const std::string_view term = std::string_view(s).substr(i, j - i);
    i = j;
    if (term.empty()) return std::nullopt;
    if (upper(term) == "$NODEID") {
      if (negative || r.node_relative) return std::nullopt;
      r.node_relative = true;
      continue;
    }
    std::uint64_t m = 0;
    if (!parse_literal(term, m)) return std::nullopt;
    ++literals;
    constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
    std::int64_t v = 0;
    if (negative) {
      if (m > kMax + 1) return std::nullopt;
      v = m == kMax + 1 ? std::numeric_limits<std::int64_t>::min() : -static_cast<std::int64_t>(m);
    } else if (m > kMax) {
      r.wide = true;
      v = static_cast<std::int64_t>(m);  // its bits (two's complement)
    } else {
      v = static_cast<std::int64_t>(m);
    }
    if (r.wide) {
      r.value = v;
    } else if (__builtin_add_overflow(r.value, v, &r.value)) {
      return std::nullopt;
    }
  }
  if (r.wide && (literals != 1 || r.node_relative)) return std::nullopt;
  if (literals == 0 && !r.node_relative) return std::nullopt;
  return r;
}

struct IntType {
  int bits = 0;
  bool is_signed = false;
  const char* name = "";
};

// CiA 301 Table 44: the integer types (BOOLEAN included).
std::optional<IntType> int_type(std::uint16_t code) {
  switch (code) {
    case 0x0001:
      return IntType{1, false, "BOOLEAN"};
    case 0x0002:
      return IntType{8, true, "INTEGER8"};
    case 0x0003:
      return IntType{16, true, "INTEGER16"};
    case 0x0004:
      return IntType{32, true, "INTEGER32"};
    case 0x0005:
      return IntType{8, false, "UNSIGNED8"};
    case 0x0006:
      return IntType{16, false, "UNSIGNED16"};
    case 0x0007:
      return IntType{32, false, "UNSIGNED32"};
    case 0x0010:
      return IntType{24, true, "INTEGER24"};
    case 0x0012:
      return IntType{40, true, "INTEGER40"};
    case 0x0013:
      return IntType{48, true, "INTEGER48"};
    case 0x0014:
      return IntType{56, true, "INTEGER56"};
    case 0x0015:
      return IntType{64, true, "INTEGER64"};
    case 0x0016:
      return IntType{24, false, "UNSIGNED24"};
    case 0x0018:
      return IntType{40, false, "UNSIGNED40"};
    case 0x0019:
      return IntType{48, false, "UNSIGNED48"};
    case 0x001A:
      return IntType{56, false, "UNSIGNED56"};
    case 0x001B:
      return IntType{64, false, "UNSIGNED64"};
    default:
      return std::nullopt;
  }
}

// The number as a value of `t`: within its range, or (a signed type) its two's complement
// written as an unsigned number, e.g. 0xFF85 for an INTEGER16 -123. nullopt when it does not fit.
std::optional<std::int64_t> fit(const Number& n, const IntType& t) {
  if (t.bits == 64) {
    if (t.is_signed || n.wide || n.value >= 0) return n.value;
    return std::nullopt;  // a negative UNSIGNED64
  }
  if (n.wide) return std::nullopt;
  const std::int64_t v = n.value;
  if (t.bits == 1) return v == 0 || v == 1 ? std::optional<std::int64_t>(v) : std::nullopt;
  const std::int64_t span = std::int64_t{1} << t.bits;
  if (!t.is_signed) return v >= 0 && v < span ? std::optional<std::int64_t>(v) : std::nullopt;
  const std::int64_t half = span / 2;
  if (v >= -half && v < half) return v;
  if (v >= half && v < span) return v - span;
  return std::nullopt;
}

std::string range_text(const IntType& t) {
  if (t.bits == 1) return "0 or 1";
  if (t.bits == 64) return t.is_signed ? "a 64-bit signed number" : "0 .. 0xFFFFFFFFFFFFFFFF";
  const std::int64_t span = std::int64_t{1} << t.bits;
  if (!t.is_signed) return "0 .. " + std::to_string(span - 1);
  return std::to_string(-span / 2) + " .. " + std::to_string(span / 2 - 1) +
         " (or its two's complement)";
}

const char* kNumberForms = "a number (decimal, 0x hexadecimal or 0 octal)";

// A plain number (no $NODEID) in 0..max.
std::uint64_t read_unsigned(const Context& c, const Value& v, const std::string& key,
                            std::uint64_t max) {
  const auto n = parse_number(v.text);
  if (!n || n->node_relative || (!n->wide && n->value < 0) ||
      (!n->wide && static_cast<std::uint64_t>(n->value) > max) ||
      (n->wide && max < std::numeric_limits<std::uint64_t>::max()))
    c.fail(v.line, key + "=" + quote(v.text),
           std::string(kNumberForms) + " in 0 .. " + std::to_string(max));
  return static_cast<std::uint64_t>(n->value);
}

// A REAL32 as written: a decimal float, or 0x and its IEEE 754 bits.
std::optional<float> real32_of(std::string_view text) {
  text = trim(text);
  if (text.empty()) return std::nullopt;
  std::uint64_t bits = 0;
  if (text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X')) {
    if (!parse_literal(text, bits) || bits > 0xFFFFFFFFu) return std::nullopt;
    const auto b = static_cast<std::uint32_t>(bits);
    float f = 0.0f;
    std::memcpy(&f, &b, sizeof f);
    return f;
  }
  if (text.front() == '+') text.remove_prefix(1);
  double d = 0.0;
  const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), d);
  if (ec != std::errc() || p != text.data() + text.size()) return std::nullopt;
  return static_cast<float>(d);
}

bool real64_ok(std::string_view text) {
  text = trim(text);
  std::uint64_t bits = 0;
  if (text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X'))
    return parse_literal(text, bits);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  double d = 0.0;
  const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), d);
  return !text.empty() && ec == std::errc() && p == text.data() + text.size();
}

// ---- entries ----

// DefaultValue `text` (line `line`) into the entry, by its data type.
void set_default(const Context& c, EdsEntry& e, const std::string& text, int line) {
  e.default_text = text;
  e.default_number.reset();
  e.node_id_relative = false;
  if (text.empty()) return;
  if (const auto t = int_type(e.data_type)) {
    const auto n = parse_number(text);
    if (!n)
      c.fail(line, "DefaultValue=" + quote(text),
             std::string(kNumberForms) + ", optionally with +$NODEID");
    const auto v = fit(*n, *t);
    if (!v)
      c.fail(line, "DefaultValue=" + quote(text), std::string(t->name) + " " + range_text(*t));
    e.default_number = *v;
    e.node_id_relative = n->node_relative;
  } else if (e.data_type == 0x0008) {
    if (!real32_of(text))
      c.fail(line, "DefaultValue=" + quote(text),
             "a REAL32 (a decimal number, or 0x and its bits)");
  } else if (e.data_type == 0x0011) {
    if (!real64_ok(text))
      c.fail(line, "DefaultValue=" + quote(text),
             "a REAL64 (a decimal number, or 0x and its bits)");
  }
  // Strings, domains and the other types keep the text only.
}

std::optional<std::int64_t> read_limit(const Context& c, const EdsEntry& e, const Value* v,
                                       const char* key) {
  if (!v || v->text.empty()) return std::nullopt;
  const auto t = int_type(e.data_type);
  if (!t) return std::nullopt;  // limits of REAL and other types are not kept
  const auto n = parse_number(v->text);
  if (!n || n->node_relative)
    c.fail(v->line, std::string(key) + "=" + quote(v->text), std::string(kNumberForms));
  const auto r = fit(*n, *t);
  if (!r)
    c.fail(v->line, std::string(key) + "=" + quote(v->text), t->name + (" " + range_text(*t)));
  return r;
}

// DataType, AccessType, PDOMapping, DefaultValue, LowLimit/HighLimit of section `s`.
void read_keys(const Context& c, const Section& s, EdsEntry& e) {
  const Value* dt = s.get("DATATYPE");
  if (!dt)
    c.fail(s.line, "[" + s.name + "] without DataType", "DataType=0x0007 or another CiA 301 type");
  const std::uint64_t code = read_unsigned(c, *dt, "DataType", 0xFFFF);
  if (code == 0) c.fail(dt->line, "DataType=" + quote(dt->text), "a CiA 301 data type 0x0001 ..");
  e.data_type = static_cast<std::uint16_t>(code);

  const Value* at = s.get("ACCESSTYPE");
  if (!at)
    c.fail(s.line, "[" + s.name + "] without AccessType",
           "AccessType=ro, wo, rw, rww, rwr or const");
  static constexpr std::pair<const char*, Access> kAccess[] = {
      {"ro", Access::kRo},   {"wo", Access::kWo},   {"rw", Access::kRw},
      {"rww", Access::kRww}, {"rwr", Access::kRwr}, {"const", Access::kConst}};
  const std::string a = lower(at->text);
  const auto* found = std::find_if(std::begin(kAccess), std::end(kAccess),
                                   [&](const auto& p) { return a == p.first; });
  if (found == std::end(kAccess))
    c.fail(at->line, "AccessType=" + quote(at->text), "ro, wo, rw, rww, rwr or const");
  e.access = found->second;

  if (const Value* pdo = s.get("PDOMAPPING"); pdo && !pdo->text.empty()) {
    const auto n = parse_number(pdo->text);
    if (!n || n->node_relative || n->wide || (n->value != 0 && n->value != 1))
      c.fail(pdo->line, "PDOMapping=" + quote(pdo->text), "0 or 1");
    e.pdo_mapping = n->value == 1;
  }
  if (const Value* d = s.get("DEFAULTVALUE")) set_default(c, e, d->text, d->line);
  e.low_limit = read_limit(c, e, s.get("LOWLIMIT"), "LowLimit");
  e.high_limit = read_limit(c, e, s.get("HIGHLIMIT"), "HighLimit");
}

std::uint64_t object_type_code(const Context& c, const Section& s) {
  const Value* v = s.get("OBJECTTYPE");
  if (!v || v->text.empty()) return 0x7;
  return read_unsigned(c, *v, "ObjectType", 0xFF);
}

EdsEntry read_sub_entry(const Context& c, const Section& s, std::uint8_t sub) {
  EdsEntry e;
  e.subindex = sub;
  e.name = s.text("PARAMETERNAME");
  e.line = s.line;
  if (const std::uint64_t t = object_type_code(c, s); t != 0x7)
    c.fail(s.get("OBJECTTYPE")->line, "ObjectType=" + quote(s.text("OBJECTTYPE")),
           "0x7 (VAR) for a sub-entry");
  read_keys(c, s, e);
  return e;
}

// ---- object sections ----

// What an object-like section name holds: [1018], [1018sub2], [1016Name], [1016Value].
struct ObjectSection {
  enum Kind { kObject, kSub, kName, kValue } kind = kObject;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
};

std::optional<ObjectSection> object_section(const Context& c, const Section& s) {
  const std::string& n = s.name;
  if (n.size() < 4 || !std::all_of(n.begin(), n.begin() + 4, is_hex_digit)) return std::nullopt;
  ObjectSection o;
  o.index = static_cast<std::uint16_t>(std::stoul(n.substr(0, 4), nullptr, 16));
  const std::string rest = n.substr(4);
  if (rest.empty()) return o;
  if (rest == "NAME") {
    o.kind = ObjectSection::kName;
    return o;
  }
  if (rest == "VALUE") {
    o.kind = ObjectSection::kValue;
    return o;
  }
  if (rest.rfind("SUB", 0) != 0) return std::nullopt;  // not an object's section
  const std::string digits = rest.substr(3);
  std::uint64_t sub = 0;
  if (digits.empty() || !std::all_of(digits.begin(), digits.end(), is_hex_digit) ||
      !parse_literal("0x" + digits, sub) || sub > 0xFF)
    c.fail(s.line, "[" + s.name + "]", "[" + n.substr(0, 4) + "subN], N a subindex in hex 0..FF");
  o.kind = ObjectSection::kSub;
  o.sub = static_cast<std::uint8_t>(sub);
  return o;
}

struct Listing {
  std::uint16_t index = 0;
  int line = 0;
};

// [MandatoryObjects], [OptionalObjects], [ManufacturerObjects], in that order.
std::vector<Listing> listings(const Context& c, const Ini& ini) {
  std::vector<Listing> out;
  std::map<std::uint16_t, int> seen;
  for (const char* list : {"MANDATORYOBJECTS", "OPTIONALOBJECTS", "MANUFACTUREROBJECTS"}) {
    const Section* s = ini.get(list);
    if (!s) continue;
    const Value* so = s->get("SUPPORTEDOBJECTS");
    if (!so)
      c.fail(s->line, "[" + s->name + "] without SupportedObjects",
             "SupportedObjects=N, then 1=0x.... to N=0x....");
    const std::uint64_t count = read_unsigned(c, *so, "SupportedObjects", 0xFFFF);
    for (const auto& [key, v] : s->keys) {
      if (key == "SUPPORTEDOBJECTS") continue;
      std::uint64_t k = 0;
      const auto [p, ec] = std::from_chars(key.data(), key.data() + key.size(), k, 10);
      if (ec != std::errc() || p != key.data() + key.size() || k < 1 || k > count)
        c.fail(v.line, "key " + key + " in [" + s->name + "]",
               "SupportedObjects or 1 .. " + std::to_string(count) + " (its SupportedObjects)");
    }
    for (std::uint64_t i = 1; i <= count; ++i) {
      const Value* v = s->get(std::to_string(i).c_str());
      if (!v)
        c.fail(
            s->line, "no " + std::to_string(i) + "= in [" + s->name + "]",
            "1= .. " + std::to_string(count) + "= for SupportedObjects=" + std::to_string(count));
      const auto n = parse_number(v->text);
      if (!n || n->node_relative || n->wide || n->value < 1 || n->value > 0xFFFF)
        c.fail(v->line, std::to_string(i) + "=" + quote(v->text),
               "an object index 0x0001 .. 0xFFFF");
      const auto index = static_cast<std::uint16_t>(n->value);
      const auto [it, fresh] = seen.emplace(index, v->line);
      if (!fresh)
        c.fail(v->line, "0x" + hex_digits(index, 4) + " listed again",
               "each object once (first at line " + std::to_string(it->second) + ")");
      out.push_back({index, v->line});
    }
  }
  return out;
}

// Names or values of a compact ARRAY's entries: [1016Name] / [1016Value], NrOfEntries=K, then
// subindex (decimal) = text.
std::map<std::uint8_t, Value> compact_list(const Context& c, const Section* s, std::uint64_t n) {
  std::map<std::uint8_t, Value> out;
  if (!s) return out;
  for (const auto& [key, v] : s->keys) {
    if (key == "NROFENTRIES") {
      (void)read_unsigned(c, v, "NrOfEntries", n);
      continue;
    }
    std::uint64_t k = 0;
    const auto [p, ec] = std::from_chars(key.data(), key.data() + key.size(), k, 10);
    if (ec != std::errc() || p != key.data() + key.size() || k < 1 || k > n)
      c.fail(v.line, "key " + key + " in [" + s->name + "]",
             "NrOfEntries or a subindex 1 .. " + std::to_string(n) + " (CompactSubObj)");
    out.emplace(static_cast<std::uint8_t>(k), v);
  }
  return out;
}

struct ObjectSections {
  std::map<std::uint16_t, const Section*> object, name, value;
  std::map<std::uint16_t, std::map<std::uint8_t, const Section*>> subs;
};

ObjectSections object_sections(const Context& c, const Ini& ini) {
  ObjectSections out;
  for (const Section& s : ini.sections) {
    const auto o = object_section(c, s);
    if (!o) continue;
    switch (o->kind) {
      case ObjectSection::kObject:
        out.object[o->index] = &s;
        break;
      case ObjectSection::kName:
        out.name[o->index] = &s;
        break;
      case ObjectSection::kValue:
        out.value[o->index] = &s;
        break;
      case ObjectSection::kSub: {
        const auto [it, fresh] = out.subs[o->index].emplace(o->sub, &s);
        if (!fresh)
          c.fail(s.line,
                 "[" + s.name + "], subindex 0x" + hex_digits(o->sub, 2) + " of 0x" +
                     hex_digits(o->index, 4) + " again",
                 "each subindex once (first [" + it->second->name + "] at line " +
                     std::to_string(it->second->line) + ")");
        break;
      }
    }
  }
  return out;
}

EdsObject read_object(const Context& c, const Listing& l, const ObjectSections& all) {
  const auto sec = all.object.find(l.index);
  if (sec == all.object.end())
    c.fail(l.line,
           "0x" + hex_digits(l.index, 4) + " listed without a section [" + hex_digits(l.index, 4) +
               "]",
           "a section for each listed object");
  const Section& s = *sec->second;
  EdsObject o;
  o.index = l.index;
  o.name = s.text("PARAMETERNAME");
  o.line = s.line;
  const auto subs = all.subs.find(l.index);
  const bool has_subs = subs != all.subs.end() && !subs->second.empty();
  const std::uint64_t type = object_type_code(c, s);
  switch (type) {
    case 0x2:  // DOMAIN, DEFTYPE: one value, as a VAR
    case 0x5:
    case 0x7: {
      if (has_subs)
        c.fail(
            subs->second.begin()->second->line,
            "[" + subs->second.begin()->second->name + "] of the VAR 0x" + hex_digits(l.index, 4),
            "sub-sections of an ARRAY or RECORD only");
      EdsEntry e;
      e.name = o.name;
      e.line = s.line;
      read_keys(c, s, e);
      o.entries.push_back(std::move(e));
      return o;
    }
    case 0x8:
    case 0x9:
      break;
    default:
      c.fail(s.get("OBJECTTYPE")->line, "ObjectType=" + quote(s.text("OBJECTTYPE")),
             "0x7 (VAR), 0x8 (ARRAY), 0x9 (RECORD), or 0x2 (DOMAIN) / 0x5 (DEFTYPE) with a "
             "DataType");
  }
  o.type = type == 0x8 ? ObjectType::kArray : ObjectType::kRecord;
  const Value* compact = s.get("COMPACTSUBOBJ");
  const std::uint64_t n = compact ? read_unsigned(c, *compact, "CompactSubObj", 0xFE) : 0;
  if (n > 0) {
    if (o.type != ObjectType::kArray)
      c.fail(compact->line, "CompactSubObj in the RECORD [" + s.name + "]",
             "CompactSubObj on an ARRAY (ObjectType=0x8) only");
    if (has_subs)
      c.fail(subs->second.begin()->second->line,
             "[" + subs->second.begin()->second->name + "] with CompactSubObj at line " +
                 std::to_string(compact->line),
             "either CompactSubObj or sub-sections");
    EdsEntry sub0;
    sub0.name = "Highest sub-index supported";
    sub0.data_type = 0x0005;
    sub0.access = Access::kRo;
    sub0.line = s.line;
    sub0.default_text = std::to_string(n);
    sub0.default_number = static_cast<std::int64_t>(n);
    o.entries.push_back(std::move(sub0));
    EdsEntry each;
    each.line = s.line;
    read_keys(c, s, each);
    const auto names_it = all.name.find(l.index);
    const auto values_it = all.value.find(l.index);
    const auto names = compact_list(c, names_it == all.name.end() ? nullptr : names_it->second, n);
    const auto values =
        compact_list(c, values_it == all.value.end() ? nullptr : values_it->second, n);
    for (std::uint64_t i = 1; i <= n; ++i) {
      EdsEntry e = each;
      e.subindex = static_cast<std::uint8_t>(i);
      const auto name = names.find(e.subindex);
      e.name = name != names.end() ? name->second.text : o.name + std::to_string(i);
      if (const auto v = values.find(e.subindex); v != values.end())
        set_default(c, e, v->second.text, v->second.line);
      o.entries.push_back(std::move(e));
    }
    return o;
  }
  if (has_subs)
    for (const auto& [sub, ss] : subs->second) o.entries.push_back(read_sub_entry(c, *ss, sub));
  if (const Value* sn = s.get("SUBNUMBER"); sn && !sn->text.empty()) {
    const std::uint64_t count = read_unsigned(c, *sn, "SubNumber", 0x100);
    if (count != o.entries.size())
      c.fail(sn->line,
             "SubNumber=" + sn->text + " with " + std::to_string(o.entries.size()) +
                 " sub-sections [" + hex_digits(l.index, 4) + "subN]",
             "SubNumber counting them");
  }
  return o;
}

// ---- [FileInfo], [DeviceInfo] ----

void read_info(const Context& c, const Ini& ini, Eds& eds) {
  EdsInfo& info = eds.info;
  info = EdsInfo{};
  info.file_name.clear();
  info.file_version = 0;
  info.creation_date.clear();
  info.creation_time.clear();
  info.baud_rates_kbit.clear();
  const auto number = [&](const Section* s, const char* key, std::uint64_t max) -> std::uint64_t {
    const Value* v = s ? s->get(key) : nullptr;
    if (!v || v->text.empty()) return 0;
    return read_unsigned(c, *v, key, max);
  };
  if (const Section* f = ini.get("FILEINFO")) {
    info.file_name = f->text("FILENAME");
    info.file_version = static_cast<unsigned>(number(f, "FILEVERSION", 0xFFFFFFFF));
    info.file_revision = static_cast<unsigned>(number(f, "FILEREVISION", 0xFFFFFFFF));
    info.description = f->text("DESCRIPTION");
    info.created_by = f->text("CREATEDBY");
    info.creation_date = f->text("CREATIONDATE");
    info.creation_time = f->text("CREATIONTIME");
  }
  if (const Section* d = ini.get("DEVICEINFO")) {
    info.vendor_name = d->text("VENDORNAME");
    info.vendor_number = static_cast<std::uint32_t>(number(d, "VENDORNUMBER", 0xFFFFFFFF));
    info.product_name = d->text("PRODUCTNAME");
    info.product_number = static_cast<std::uint32_t>(number(d, "PRODUCTNUMBER", 0xFFFFFFFF));
    info.revision_number = static_cast<std::uint32_t>(number(d, "REVISIONNUMBER", 0xFFFFFFFF));
    info.order_code = d->text("ORDERCODE");
    for (const unsigned r : {10u, 20u, 50u, 125u, 250u, 500u, 800u, 1000u})
      if (number(d, ("BAUDRATE_" + std::to_string(r)).c_str(), 1) == 1)
        info.baud_rates_kbit.push_back(r);
    eds.nr_rxpdo = static_cast<unsigned>(number(d, "NROFRXPDO", 512));
    eds.nr_txpdo = static_cast<unsigned>(number(d, "NROFTXPDO", 512));
  }
}

}  // namespace

// ---- Eds ----

const EdsObject* Eds::find(std::uint16_t index) const noexcept {
  const auto it = std::lower_bound(objects.begin(), objects.end(), index,
                                   [](const EdsObject& o, std::uint16_t i) { return o.index < i; });
  return it != objects.end() && it->index == index ? &*it : nullptr;
}

const EdsEntry* Eds::find(std::uint16_t index, std::uint8_t subindex) const noexcept {
  const EdsObject* o = find(index);
  if (!o) return nullptr;
  const auto it =
      std::lower_bound(o->entries.begin(), o->entries.end(), subindex,
                       [](const EdsEntry& e, std::uint8_t s) { return e.subindex < s; });
  return it != o->entries.end() && it->subindex == subindex ? &*it : nullptr;
}

std::optional<std::int64_t> Eds::default_integer(std::uint16_t index, std::uint8_t subindex,
                                                 std::uint8_t node) const noexcept {
  const EdsEntry* e = find(index, subindex);
  if (!e || !e->default_number) return std::nullopt;
  return *e->default_number + (e->node_id_relative ? std::int64_t{node} : 0);
}

Eds read_eds(std::string_view text, const std::string& source) {
  const Context c{source};
  const Ini ini = parse_ini(text, c);
  Eds eds;
  eds.source = source;
  read_info(c, ini, eds);
  const ObjectSections sections = object_sections(c, ini);
  for (const Listing& l : listings(c, ini)) eds.objects.push_back(read_object(c, l, sections));
  std::sort(eds.objects.begin(), eds.objects.end(),
            [](const EdsObject& a, const EdsObject& b) { return a.index < b.index; });
  return eds;
}

Eds load_eds(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  if (in) s << in.rdbuf();
  if (!in || in.bad())
    throw EdsError(path + ": found no readable file, expected an EDS (CiA 306) to read");
  return read_eds(s.str(), path);
}

std::optional<EntrySpec> entry_spec(const EdsEntry& e) {
  EntrySpec s;
  switch (e.data_type) {
    case 0x0001:
    case 0x0002:
    case 0x0003:
    case 0x0004:
    case 0x0005:
    case 0x0006:
    case 0x0007:
    case 0x0008:
    case 0x0009:
    case 0x000F:
      s.type = static_cast<DataType>(e.data_type);
      break;
    case 0x000A:  // OCTET_STRING: held as DOMAIN
      s.type = DataType::kDomain;
      break;
    default:
      return std::nullopt;
  }
  s.subindex = e.subindex;
  s.name = e.name;
  s.access = e.access;
  s.pdo_mappable = e.pdo_mapping;
  if (s.type == DataType::kReal32) {
    s.default_real = real32_of(e.default_text).value_or(0.0f);
  } else if (s.type == DataType::kVisibleString || s.type == DataType::kDomain) {
    s.default_string = e.default_text;
    if (writable(e.access) || e.default_text.empty())
      s.capacity = std::max(e.default_text.size(), kEdsStringCapacity);
  } else {
    s.default_value = e.default_number.value_or(0);
    s.node_id_relative = e.node_id_relative;
    s.low_limit = e.low_limit;
    s.high_limit = e.high_limit;
  }
  return s;
}

}  // namespace wtsim::canopen
