#include "wtsim/config/drive_draft.hpp"

#include <algorithm>
#include <cstdio>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>

#include "wtsim/canopen/drive402.hpp"
#include "wtsim/canopen/hex.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/canopen/object_dictionary.hpp"
#include "wtsim/canopen/pdo.hpp"

namespace wtsim::config {
namespace {

using State = Fact::State;
constexpr std::uint32_t kNotValid = 0x80000000u;

// "0x6076" for subindex 0 of a VAR, "0x1016:01" for an entry.
std::string object_name(std::uint16_t index, int sub = -1) {
  char b[16];
  if (sub < 0) {
    std::snprintf(b, sizeof b, "0x%04X", index);
  } else {
    std::snprintf(b, sizeof b, "0x%04X:%02X", index, static_cast<unsigned>(sub));
  }
  return b;
}

// "0x6040:00/16"
std::string entry_text(std::uint32_t e) {
  char b[24];
  std::snprintf(b, sizeof b, "0x%04X:%02X/%u", e >> 16, (e >> 8) & 0xFFu, e & 0xFFu);
  return b;
}

std::string list_text(std::span<const std::uint32_t> entries) {
  std::string s;
  for (const std::uint32_t e : entries) s += (s.empty() ? "" : ", ") + entry_text(e);
  return s.empty() ? "nothing" : s;
}

// Why a fact gives no value, as a phrase about `what`.
std::string why_not(const Fact& f, const std::string& what) {
  const std::string note = f.note.empty() ? "" : " (" + f.note + ")";
  switch (f.state) {
    case State::kAbsent:
      return what + " does not exist" + note;
    case State::kPresent:
      return what + " exists but its value is not known" + note;
    case State::kUnknown:
      return what + " could not be read" + note;
    case State::kKnown:
      break;
  }
  return what + " is known";
}

// A YAML double-quoted scalar.
std::string yaml_quoted(const std::string& s) {
  std::string q = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      q += '\\';
      q += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      q += ' ';
    } else {
      q += c;
    }
  }
  return q + "\"";
}

// v / 1000 exactly, in decimal ("120", "12.345").
std::string thousandths(std::uint32_t v) {
  std::string s = std::to_string(v / 1000);
  std::uint32_t frac = v % 1000;
  if (frac == 0) return s;
  char b[8];
  std::snprintf(b, sizeof b, "%03u", frac);
  std::string f = b;
  while (!f.empty() && f.back() == '0') f.pop_back();
  return s + "." + f;
}

// 10^e as a decimal ("0.01", "1", "100").
std::string power_of_ten(int e) {
  if (e >= 0) return "1" + std::string(static_cast<std::size_t>(e), '0');
  return "0." + std::string(static_cast<std::size_t>(-e - 1), '0') + "1";
}

const char* unit_code_name(std::uint32_t code) {
  switch (code) {
    case 0xB4:
      return "revolution";
    case 0xB5:
      return "increment";
    case 0x47:
      return "minute";
    case 0x03:
      return "second";
    case 0x00:
      return "none";
    default:
      return "an unknown unit";
  }
}

std::string transmission_text(std::uint32_t t) {
  if (t == 0) return "0 (synchronous, acyclic)";
  if (t <= 240) return std::to_string(t) + " (synchronous, every " + std::to_string(t) + " SYNCs)";
  if (t == 254 || t == 255) return std::to_string(t) + " (event-driven)";
  return std::to_string(t) + " (reserved)";
}

// The draft being written: the YAML text, and the summary and missing lists.
class Writer {
 public:
  void line(const std::string& s = "") { text_ += s + "\n"; }
  // A comment, wrapped at 100 columns after `lead` ("# " or "  # ").
  void comment(const std::string& s, const std::string& lead = "# ") {
    std::string rest = s;
    const std::size_t width = 100 - lead.size();
    while (rest.size() > width) {
      std::size_t cut = rest.rfind(' ', width);
      if (cut == std::string::npos || cut == 0) cut = width;
      text_ += lead + rest.substr(0, cut) + "\n";
      rest = rest.substr(cut + (rest[cut] == ' ' ? 1 : 0));
    }
    text_ += lead + rest + "\n";
  }
  void choose(const std::string& s) { summary_.push_back(s); }
  void not_found(const std::string& s) {
    missing_.push_back(s);
    comment("NOT FOUND: " + s);
  }
  DriveDraft take() { return {std::move(text_), std::move(summary_), std::move(missing_)}; }

 private:
  std::string text_;
  std::vector<std::string> summary_;
  std::vector<std::string> missing_;
};

// Why the drive's own PDO is not the master's default layout, every reason; "" when it is.
std::string layout_problem(const PdoFacts& p, const std::string& name, std::uint32_t cob,
                           std::span<const std::uint32_t> want) {
  std::vector<std::string> why;
  if (!p.cob_id.known()) {
    why.push_back(why_not(p.cob_id, name + "'s COB-ID"));
  } else if ((p.cob_id.value & kNotValid) != 0) {
    why.push_back(name + " is not valid as it ships (COB-ID " + canopen::hex(p.cob_id.value, 8) +
                  ")");
  } else if ((p.cob_id.value & 0x1FFFFFFFu) != cob) {
    why.push_back(name + " is on COB-ID " + canopen::hex(p.cob_id.value & 0x1FFFFFFFu, 3) +
                  ", not " + canopen::hex(cob, 3));
  }
  if (!p.transmission_type.known()) {
    why.push_back(why_not(p.transmission_type, name + "'s transmission type"));
  } else if (p.transmission_type.value != 1) {
    why.push_back(name + " has transmission type " + transmission_text(p.transmission_type.value) +
                  ", the master needs 1 (synchronous, every SYNC)");
  }
  if (!p.count.known()) {
    why.push_back(why_not(p.count, name + "'s mapping count"));
  } else {
    std::vector<std::uint32_t> have;
    bool all = true;
    for (std::size_t k = 0; k < p.entries.size() && all; ++k) {
      const Fact& e = p.entries[k];
      if (!e.known()) {
        why.push_back(why_not(e, name + "'s mapping entry " + std::to_string(k + 1)));
        all = false;
      } else {
        have.push_back(e.value);
      }
    }
    if (all && !std::equal(have.begin(), have.end(), want.begin(), want.end())) {
      why.push_back(name + " maps " + list_text(have) + ", the master's default is " +
                    list_text(want));
    }
  }
  std::string s;
  for (const std::string& w : why) s += (s.empty() ? "" : "; ") + w;
  return s;
}

void write_mapping(Writer& w, const char* key, std::span<const std::uint32_t> entries) {
  w.line(std::string("  ") + key + ":");
  for (const std::uint32_t e : entries) {
    char b[80];
    std::snprintf(b, sizeof b, "    - {index: 0x%04X, subindex: %u, bits: %u}", e >> 16,
                  (e >> 8) & 0xFFu, e & 0xFFu);
    w.line(b);
  }
}

struct Write {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t size = 4;
  std::string value;                  // as written
  std::vector<std::string> comments;  // above it
};

std::uint8_t size_or(const Fact& f, std::uint8_t fallback) {
  return f.size >= 1 && f.size <= 4 ? f.size : fallback;
}

}  // namespace

SpinUpMode spin_up_mode(const DriveFacts& f) noexcept {
  if (!f.supported_modes.known()) return SpinUpMode::kUnknown;
  if ((f.supported_modes.value & (1u << 8)) != 0) return SpinUpMode::kCsv;
  if ((f.supported_modes.value & (1u << 2)) != 0) return SpinUpMode::kPv;
  return SpinUpMode::kNone;
}

DriveDraft draft_drive_file(const DriveFacts& f, const DraftOptions& o) {
  if (f.node_id < 1 || f.node_id > 127) throw std::invalid_argument("node id outside 1..127");
  if (o.master_node < 1 || o.master_node > 127 || o.master_node == f.node_id) {
    throw std::invalid_argument("the master's node id must be 1..127 and not the drive's (" +
                                std::to_string(f.node_id) + ")");
  }
  if (o.master_consumer_ms < 1) throw std::invalid_argument("master consumer time must be >= 1");
  if (o.period_ms < 1) throw std::invalid_argument("the period must be 1..255 ms");
  if (o.fallback_heartbeat_ms < 1) throw std::invalid_argument("fallback heartbeat must be >= 1");

  Writer w;
  const unsigned node = f.node_id;

  // ---- header ----
  std::string who;
  if (!f.vendor_name.empty()) who = f.vendor_name;
  if (f.product_name.rfind(who, 0) == 0) who.clear();  // "wtsim" + "wtsim emulated drive"
  if (!f.product_name.empty()) who += (who.empty() ? "" : " ") + f.product_name;
  if (who.empty() && f.device_name.known()) who = f.device_name.text;
  w.comment("A DRAFT drive file for node " + std::to_string(node) +
            (who.empty() ? "" : ": " + who) + ". Written by `" + f.command + "` from " + f.source +
            ".");
  w.comment(
      "Each choice is explained where it is made; read them all and the lines marked "
      "CHECK or NOT FOUND before giving it to the controller (can.drive_file or "
      "can.generator_file of a scenario). The keys: include/wtsim/config/drive_file.hpp; "
      "config/drives/template-real-drive.yaml explains each one.");
  w.line();

  // ---- name, node ----
  std::string name;
  if (f.device_name.known() && !f.device_name.text.empty()) {
    name = f.device_name.text;
  } else if (!f.product_name.empty()) {
    name = f.product_name;
  } else {
    name = "node " + std::to_string(node);
  }
  w.line("name: " + yaml_quoted(name) + "  # " +
         (f.device_name.known() && !f.device_name.text.empty() ? "0x1008 device name" : "a label"));
  w.line("node_id: " + std::to_string(node));
  if (!o.eds_path.empty()) {
    w.comment(
        "The drive's EDS: offline (wtsim simulate, a campaign's prediction) the emulated "
        "drive is this drive's twin, and checks every write and the mapping as the drive "
        "will.");
    w.line("eds: " + yaml_quoted(o.eds_path));
    w.choose("eds: " + o.eds_path + " (offline, the drive's twin)");
  }
  w.line();

  // ---- device type ----
  if (f.device_type.known()) {
    if ((f.device_type.value & 0xFFFFu) != 402) {
      w.comment("CHECK: 0x1000 (device type) = " + canopen::hex(f.device_type.value, 8) +
                ": its low 16 bits are " + std::to_string(f.device_type.value & 0xFFFFu) +
                ", not 402: this is not a CiA 402 drive, and the master's start-up will refuse "
                "it.");
      w.choose("device type: 0x1000 = " + canopen::hex(f.device_type.value, 8) +
               " is NOT a CiA 402 drive");
    } else {
      w.comment("0x1000 (device type) = " + canopen::hex(f.device_type.value, 8) +
                ": a CiA 402 drive (the master checks the low 16 bits, 402).");
    }
  } else {
    w.not_found(why_not(f.device_type, "0x1000 (device type)") +
                "; the master reads it at start-up and needs 402 in its low 16 bits.");
  }

  // ---- units ----
  w.line();
  w.line("# --- units ---");
  bool rated_known = false;
  if (f.rated_torque.known() && f.rated_torque.value > 0) {
    rated_known = true;
    const std::string nm = thousandths(f.rated_torque.value);
    w.comment("0x6076 (motor rated torque) = " + std::to_string(f.rated_torque.value) +
              " mN m: the reference of every per-thousand torque (1 per thousand = " +
              thousandths(f.rated_torque.value) +
              " mN m on the wire); the master reads it back at start-up.");
    w.line("rated_torque_nm: " + nm);
    w.line("verify_rated_torque: true");
    w.choose("rated_torque_nm: " + nm + " (0x6076 = " + std::to_string(f.rated_torque.value) +
             " mN m), verify_rated_torque: true");
  } else {
    const std::string why = f.rated_torque.known()
                                ? "0x6076 (motor rated torque) is 0"
                                : why_not(f.rated_torque, "0x6076 (motor rated torque)");
    w.not_found(why +
                ". CHECK: put the motor's rated torque in N m here (its name plate, as the "
                "drive was commissioned); until then it is 1 N m and max_torque_permille "
                "1, so this draft cannot command real torque.");
    w.line("rated_torque_nm: 1  # CHECK: placeholder");
    // An existing 0x6076 is read back: the start-up stops until the value above is the drive's.
    const bool verify = f.rated_torque.exists() && !f.rated_torque.known();
    w.line(std::string("verify_rated_torque: ") + (verify ? "true" : "false") +
           (verify ? "  # 0x6076 exists: the master reads it and stops unless it is the value "
                     "above"
                   : ""));
    w.choose("rated_torque_nm: 1 N m PLACEHOLDER (" + why +
             "), verify_rated_torque: " + (verify ? "true" : "false"));
  }

  if (!rated_known) {
    w.comment(
        "Held at 1 per thousand until rated_torque_nm is the drive's: then take 0x6072 "
        "(max torque" +
        (f.max_torque.known() ? " = " + std::to_string(f.max_torque.value) : "") + ").");
    w.line("max_torque_permille: 1  # CHECK");
    w.choose("max_torque_permille: 1 (held until the rated torque is known)");
  } else if (f.max_torque.known() && f.max_torque.value >= 1) {
    const std::uint32_t m = std::min<std::uint32_t>(f.max_torque.value, 32767);
    w.comment("0x6072 (max torque) = " + std::to_string(f.max_torque.value) +
              " per thousand of rated, the drive's own limit: the master clamps its targets to "
              "it" +
              (m != f.max_torque.value ? " (32767 at most in a drive file)" : "") + ".");
    w.line("max_torque_permille: " + std::to_string(m));
    w.choose("max_torque_permille: " + std::to_string(m) + " (0x6072)");
  } else {
    w.not_found((f.max_torque.known() ? std::string("0x6072 (max torque) is 0")
                                      : why_not(f.max_torque, "0x6072 (max torque)")) +
                "; 1000 (the rated torque) is used: CHECK the drive's own limit.");
    w.line("max_torque_permille: 1000  # CHECK");
    w.choose("max_torque_permille: 1000 (0x6072 not found)");
  }

  bool unit_known = false;
  if (f.si_unit_velocity.known()) {
    const std::uint32_t v = f.si_unit_velocity.value;
    // The prefix byte is signed (CiA 402: 0xFD = 10^-3).
    const int e = static_cast<int>((v >> 24) & 0xFFu) - ((v & 0x80000000u) != 0 ? 256 : 0);
    if (canopen::si_unit_velocity_exponent(v)) {  // 10^e min^-1
      unit_known = true;
      const std::string rpm = power_of_ten(e);
      w.comment("0x60A9 (SI unit velocity) = " + canopen::hex(v, 8) + ": one 0x606C unit is 10^" +
                std::to_string(e) + " min^-1; the master reads it back at start-up.");
      w.line("velocity_unit_rpm: " + rpm);
      w.line("verify_velocity_unit: true");
      w.choose("velocity_unit_rpm: " + rpm + " (0x60A9 = " + canopen::hex(v, 8) +
               "), verify_velocity_unit: true");
    } else {
      w.comment("CHECK: 0x60A9 (SI unit velocity) = " + canopen::hex(v, 8) + ": prefix 10^" +
                std::to_string(e) + ", " + unit_code_name((v >> 16) & 0xFFu) + " per " +
                unit_code_name((v >> 8) & 0xFFu) +
                ": not a power of ten of min^-1, so the velocity unit could not be told. Put "
                "one 0x606C unit in min^-1 here (for increments per second: 60 / increments "
                "per revolution of the encoder; the manual says which).");
      w.line("velocity_unit_rpm: 1  # CHECK");
      w.line("verify_velocity_unit: false  # the unit is not 10^e min^-1");
      w.choose("velocity_unit_rpm: 1 CHECK (0x60A9 = " + canopen::hex(v, 8) +
               " is not 10^e min^-1: the unit could not be told)");
    }
  }
  if (!unit_known && !f.si_unit_velocity.known()) {
    w.not_found(why_not(f.si_unit_velocity, "0x60A9 (SI unit velocity)") +
                ", so the velocity unit could not be told. CHECK: put one 0x606C unit in min^-1 "
                "here (the manual says which: 1 for whole rpm, 0.001 for milli-rpm, 60 / "
                "increments per revolution for increments per second).");
    w.line("velocity_unit_rpm: 1  # CHECK");
    w.line("verify_velocity_unit: false");
    w.choose("velocity_unit_rpm: 1 CHECK (" + why_not(f.si_unit_velocity, "0x60A9") + ")");
  }
  w.line();

  // ---- heartbeat ----
  w.line("# --- heartbeat ---");
  std::uint32_t hb = o.fallback_heartbeat_ms;
  if (f.heartbeat.known() && f.heartbeat.value > 0 && f.heartbeat.value <= 65535) {
    hb = f.heartbeat.value;
    w.comment("0x1017 (producer heartbeat) = " + std::to_string(hb) +
              " ms as the drive ships; the master writes heartbeat_ms to it.");
    w.choose("heartbeat_ms: " + std::to_string(hb) + " (0x1017)");
  } else if (f.heartbeat.known()) {
    w.comment("0x1017 (producer heartbeat) is " + std::to_string(f.heartbeat.value) +
              " as the drive ships (no heartbeat): the master writes " + std::to_string(hb) +
              " ms to it, so that it can watch the drive.");
    w.choose("heartbeat_ms: " + std::to_string(hb) + " (0x1017 ships as " +
             std::to_string(f.heartbeat.value) + ": off)");
  } else {
    w.not_found(why_not(f.heartbeat, "0x1017 (producer heartbeat)") +
                "; the master writes heartbeat_ms to it at start-up, which fails if it does "
                "not exist. CHECK.");
    w.choose("heartbeat_ms: " + std::to_string(hb) + " CHECK (0x1017 not found)");
  }
  const std::uint32_t consumer = std::min<std::uint32_t>(3 * hb, 65535);
  w.line("heartbeat_ms: " + std::to_string(hb));
  if (consumer > hb) {
    w.line("consumer_heartbeat_ms: " + std::to_string(consumer) +
           "  # the master declares the drive lost after 3 heartbeats");
  } else {
    w.line("consumer_heartbeat_ms: 0  # a heartbeat this slow cannot be watched");
  }
  w.line();

  // ---- identity ----
  w.line("# --- identity ---");
  if (f.vendor_id.known() && f.product_code.known()) {
    w.comment(
        "0x1018:01 vendor id and 0x1018:02 product code: the master checks them at "
        "start-up.");
    w.line("identity:");
    w.line("  vendor_id: " + canopen::hex(f.vendor_id.value, 8));
    w.line("  product_code: " + canopen::hex(f.product_code.value, 8));
    w.choose("identity: vendor " + canopen::hex(f.vendor_id.value, 8) + ", product " +
             canopen::hex(f.product_code.value, 8) + " (0x1018)");
  } else {
    const Fact& bad = f.vendor_id.known() ? f.product_code : f.vendor_id;
    w.not_found(
        why_not(bad, f.vendor_id.known() ? "0x1018:02 (product code)" : "0x1018:01 (vendor id)") +
        ": the identity is not checked.");
    w.choose("identity: not checked (0x1018 not found)");
  }
  if (f.revision.known())
    w.comment("revision number (0x1018:03) " + canopen::hex(f.revision.value, 8));
  if (f.serial.known()) w.comment("serial number (0x1018:04) " + canopen::hex(f.serial.value, 8));
  w.line();

  // ---- spin-up ----
  // (The master reads 0x6502 itself at each start-up and chooses the same way: no key.)
  w.line("# --- spin-up (the master reads 0x6502 at each start-up and chooses as here) ---");
  const SpinUpMode spin = spin_up_mode(f);
  const std::string modes =
      f.supported_modes.known() ? canopen::hex(f.supported_modes.value, 8) : "";
  switch (spin) {
    case SpinUpMode::kCsv:
      w.comment("spin-up: CSV (mode 9): 0x6502 (supported modes) = " + modes +
                " has bit 8 (cyclic synchronous velocity): the master maps RPDO2 to the "
                "target velocity 0x60FF and sends it every cycle of the spin-up.");
      w.choose("spin-up: CSV (mode 9): 0x6502 = " + modes + " has bit 8");
      break;
    case SpinUpMode::kPv:
      w.comment("spin-up: PV (mode 3): 0x6502 (supported modes) = " + modes +
                " has bit 2 (profile velocity) but not bit 8 (CSV): the spin-up sets 0x60FF "
                "once, with 0x6083/0x6084 as the ramps.");
      w.choose("spin-up: PV (mode 3): 0x6502 = " + modes + " has bit 2, not bit 8");
      break;
    case SpinUpMode::kNone:
      w.comment("spin-up: none: 0x6502 (supported modes) = " + modes +
                " has neither bit 8 (CSV) nor bit 2 (PV): a start from rest is refused "
                "(naming 0x6502) unless the shaft is already at the start speed.");
      w.choose("spin-up: none: 0x6502 = " + modes + " has neither CSV nor PV");
      break;
    case SpinUpMode::kUnknown:
      w.not_found(why_not(f.supported_modes, "0x6502 (supported drive modes)") +
                  ": the spin-up mode could not be told.");
      w.choose("spin-up: unknown (0x6502 not found)");
      break;
  }
  if (f.supported_modes.known() && (f.supported_modes.value & (1u << 9)) == 0) {
    w.comment("CHECK: 0x6502 = " + modes +
              " lacks bit 9 (cyclic synchronous torque): the master writes 0x6060 = 10 (CST), "
              "which the drive will likely refuse.");
    w.choose("WARNING: 0x6502 = " + modes + " does not list CST (mode 10)");
  }
  w.line();

  // ---- PDO mapping (decided first: the writes below depend on nothing of it) ----
  const std::string rpdo_problem =
      layout_problem(f.rpdo[0], "RPDO1", 0x200u + node, canopen::kDefaultRpdo1Mapping);
  std::vector<std::uint32_t> tpdo_want(canopen::kDefaultTpdo1Mapping.begin(),
                                       canopen::kDefaultTpdo1Mapping.end());
  const std::string tpdo_problem =
      layout_problem(f.tpdo[0], "TPDO1", 0x180u + node, canopen::kDefaultTpdo1Mapping);

  // ---- extra SDO writes ----
  std::vector<Write> writes;
  std::vector<std::string> write_notes;  // commented lines among the writes
  if (f.consumer_heartbeat.exists()) {
    Write x;
    x.index = 0x1016;
    x.sub = 1;
    x.size = 4;
    const std::uint32_t v = (std::uint32_t{o.master_node} << 16) | o.master_consumer_ms;
    x.value = canopen::hex(v, 8);
    x.comments.push_back(
        "0x1016:01 (consumer heartbeat): the drive watches the master's "
        "heartbeat (node " +
        std::to_string(o.master_node) + ") and declares it lost after " +
        std::to_string(o.master_consumer_ms) + " ms: (" + std::to_string(o.master_node) +
        " << 16) | " + std::to_string(o.master_consumer_ms) + "." +
        (f.consumer_heartbeat.known() && f.consumer_heartbeat.value != v
             ? " It ships as " + canopen::hex(f.consumer_heartbeat.value, 8) + "."
             : ""));
    writes.push_back(x);
    w.choose("sdo_writes 0x1016:01 = " + canopen::hex(v, 8) +
             " (the drive watches the master, node " + std::to_string(o.master_node) + ", " +
             std::to_string(o.master_consumer_ms) + " ms)");
  } else {
    write_notes.push_back(
        "NOT FOUND: " + why_not(f.consumer_heartbeat, "0x1016:01 (consumer heartbeat)") +
        ": the drive cannot be told to watch the master's heartbeat.");
  }
  if (f.interpolation_value.exists()) {
    Write x;
    x.index = 0x60C2;
    x.sub = 1;
    x.size = size_or(f.interpolation_value, 1);
    x.value = std::to_string(o.period_ms);
    x.comments.push_back("0x60C2 (interpolation time period) = " + std::to_string(o.period_ms) +
                         " x 10^-3 s: the SYNC period the drive should expect.");
    writes.push_back(x);
    Write y;
    y.index = 0x60C2;
    y.sub = 2;
    y.size = size_or(f.interpolation_index, 1);
    y.value = "-3";
    writes.push_back(y);
    w.choose("sdo_writes 0x60C2 = " + std::to_string(o.period_ms) + " x 10^-3 s (the period)");
  } else {
    write_notes.push_back(
        "NOT FOUND: " + why_not(f.interpolation_value, "0x60C2:01 (interpolation time period)") +
        ": the drive is not told the SYNC period.");
  }
  if (f.abort_connection.exists()) {
    Write x;
    x.index = 0x6007;
    x.sub = 0;
    x.size = size_or(f.abort_connection, 2);
    x.value = "3";
    x.comments.push_back(
        "0x6007 (abort connection option) = 3: quick stop when the "
        "connection is lost (a lost heartbeat); 1 = fault, 2 = disable "
        "voltage. CHECK the manual.");
    writes.push_back(x);
    w.choose("sdo_writes 0x6007 = 3 (quick stop on a lost connection)");
  } else {
    write_notes.push_back(
        "NOT FOUND: " + why_not(f.abort_connection, "0x6007 (abort connection option)") +
        ": what the drive does on a lost connection is its own.");
  }
  if (f.quick_stop_option.exists()) {
    write_notes.push_back(
        "0x605A (quick stop option code) exists" +
        (f.quick_stop_option.known()
             ? " (" + std::to_string(static_cast<std::int16_t>(f.quick_stop_option.value)) +
                   " as it ships)"
             : std::string()) +
        " and is left as it is; to set it (2 = quick stop ramp, then Switch on disabled):");
    write_notes.push_back("- {index: 0x605A, subindex: 0, size: " +
                          std::to_string(size_or(f.quick_stop_option, 2)) + ", value: 2}");
  } else {
    write_notes.push_back(
        "NOT FOUND: " + why_not(f.quick_stop_option, "0x605A (quick stop option code)") + ".");
  }
  // The PDOs the master does not use, valid as the drive ships: made not valid.
  for (int t = 0; t < 2; ++t) {
    const bool tx = t == 1;
    const std::array<PdoFacts, 4>& pdos = tx ? f.tpdo : f.rpdo;
    for (std::size_t n = 1; n < 4; ++n) {
      const std::string pdo = (tx ? "TPDO" : "RPDO") + std::to_string(n + 1);
      const auto comm = static_cast<std::uint16_t>((tx ? 0x1800 : 0x1400) + n);
      const PdoFacts& p = pdos[n];
      if (p.cob_id.known()) {
        if ((p.cob_id.value & kNotValid) != 0) continue;  // not valid already
        std::vector<std::uint32_t> mapped;
        for (const Fact& e : p.entries) {
          if (e.known()) mapped.push_back(e.value);
        }
        Write x;
        x.index = comm;
        x.sub = 1;
        x.size = 4;
        x.value = canopen::hex(p.cob_id.value | kNotValid, 8);
        x.comments.push_back(
            pdo + " (COB-ID " + canopen::hex(p.cob_id.value & 0x1FFFFFFFu, 3) +
            ") is valid as the drive ships" + (mapped.empty() ? "" : ", " + list_text(mapped)) +
            ": the master does not use it, so it is made not valid (bit 31) and " +
            (tx ? "does not load the bus."
             : n == 1 && spin_up_mode(f) == SpinUpMode::kCsv
                 ? "no frame on its COB-ID can write the drive (the master maps it to "
                   "0x60FF itself for the spin-up, after these writes)."
                 : "no frame on its COB-ID can write the drive."));
        writes.push_back(x);
        w.choose("sdo_writes " + object_name(comm, 1) + " = " + x.value + " (" + pdo +
                 " made not valid: valid by default)");
      } else if (!p.cob_id.absent()) {
        write_notes.push_back(
            "CHECK: " + why_not(p.cob_id, pdo + "'s COB-ID (" + object_name(comm, 1) + ")") +
            ": make it not valid here if it is valid.");
      }
    }
  }

  w.line("# --- extra SDO writes (after 0x6060, the mapping and 0x1017, in order) ---");
  if (writes.empty()) {
    w.line("sdo_writes: []");
  } else {
    w.line("sdo_writes:");
  }
  for (const Write& x : writes) {
    for (const std::string& c : x.comments) w.comment(c, "  # ");
    char b[96];
    std::snprintf(b, sizeof b, "  - {index: 0x%04X, subindex: %u, size: %u, value: %s}", x.index,
                  x.sub, x.size, x.value.c_str());
    w.line(b);
  }
  for (const std::string& n : write_notes) {
    if (n.rfind("NOT FOUND: ", 0) == 0) {
      w.not_found(n.substr(11));
    } else if (n.rfind("- {", 0) == 0) {
      w.line("#  " + n);
    } else {
      w.comment(n);
    }
  }
  w.line();

  // ---- PDO mapping ----
  w.line("# --- PDO mapping ---");
  if (rpdo_problem.empty() && tpdo_problem.empty()) {
    w.comment("The drive's own RPDO1 (" + list_text(canopen::kDefaultRpdo1Mapping) +
              ") and TPDO1 (" + list_text(canopen::kDefaultTpdo1Mapping) +
              "), synchronous, are the master's default layout: used as they are, nothing "
              "written.");
    w.line("pdo_mapping: default");
    w.choose("pdo_mapping: default (the drive's RPDO1 and TPDO1 are the master's layout)");
  } else {
    if (f.torque_actual.absent()) {
      tpdo_want.erase(
          std::remove(tpdo_want.begin(), tpdo_want.end(), canopen::pdo_map_entry(0x6077, 0, 16)),
          tpdo_want.end());
    }
    std::string why;
    if (!rpdo_problem.empty()) why += rpdo_problem;
    if (!tpdo_problem.empty()) why += (why.empty() ? "" : "; ") + tpdo_problem;
    w.comment(
        "Remapped by the master to its layout (CiA 301's sequence, in pre-operational; "
        "transmission type 1) because " +
        why + ".");
    if (f.torque_actual.absent()) {
      w.comment(
          "0x6077 (torque actual value) does not exist: TPDO1 maps the statusword and the "
          "velocity only (not usable as a measured generator).");
    }
    for (const auto& [fact, what] :
         {std::pair<const Fact*, const char*>{&f.target_torque, "0x6071 (target torque)"},
          std::pair<const Fact*, const char*>{&f.velocity_actual,
                                              "0x606C (velocity actual value)"}}) {
      if (!fact->exists()) {
        w.comment("CHECK: " + why_not(*fact, what) + ": the remap below will be refused.");
      }
    }
    w.line("pdo_mapping:");
    write_mapping(w, "rpdo1", canopen::kDefaultRpdo1Mapping);
    write_mapping(w, "tpdo1", tpdo_want);
    w.choose("pdo_mapping: remap RPDO1 to " + list_text(canopen::kDefaultRpdo1Mapping) +
             ", TPDO1 to " + list_text(tpdo_want) + ", because " + why);
  }
  w.line();
  w.comment(
      "timeouts: the defaults (boot_up_ms 5000, sdo_ms 500, state_step_ms 1000); a drive "
      "that takes seconds to boot needs a larger boot_up_ms.");
  return w.take();
}

std::string write_drive_draft(const DriveFacts& f, const DraftOptions& o) {
  return draft_drive_file(f, o).text;
}

// ---- from an EDS ----

namespace {

Fact eds_fact(const canopen::Eds& e, std::uint16_t index, std::uint8_t sub, std::uint8_t node) {
  Fact f;
  const canopen::EdsEntry* en = e.find(index, sub);
  if (en == nullptr) {
    f.state = State::kAbsent;
    f.note = e.find(index) != nullptr ? "the EDS declares " + object_name(index) +
                                            " without subindex " + std::to_string(sub)
                                      : "not in the EDS";
    return f;
  }
  const auto type = static_cast<canopen::DataType>(en->data_type);
  f.size = static_cast<std::uint8_t>(canopen::fixed_size(type));
  if (type == canopen::DataType::kVisibleString) {
    if (en->default_text.empty()) {
      f.state = State::kPresent;
      f.note = "the EDS gives no DefaultValue";
    } else {
      f.state = State::kKnown;
      f.text = en->default_text;
    }
    return f;
  }
  const std::optional<std::int64_t> v = e.default_integer(index, sub, node);
  if (!v) {
    f.state = State::kPresent;
    f.note = "the EDS gives no DefaultValue";
    return f;
  }
  f.state = State::kKnown;
  auto raw = static_cast<std::uint32_t>(static_cast<std::uint64_t>(*v));
  if (f.size >= 1 && f.size < 4) raw &= (1u << (8 * f.size)) - 1u;
  f.value = raw;
  return f;
}

void eds_pdo(const canopen::Eds& e, std::uint16_t comm, std::uint8_t node, PdoFacts& p) {
  p.cob_id = eds_fact(e, comm, 1, node);
  p.transmission_type = eds_fact(e, comm, 2, node);
  const auto map = static_cast<std::uint16_t>(comm + 0x200);
  p.count = eds_fact(e, map, 0, node);
  if (p.count.known()) {
    const std::uint32_t n = std::min<std::uint32_t>(p.count.value, 64);
    for (std::uint32_t s = 1; s <= n; ++s)
      p.entries.push_back(eds_fact(e, map, static_cast<std::uint8_t>(s), node));
  }
}

}  // namespace

DriveFacts facts_from_eds(const canopen::Eds& eds, std::uint8_t node) {
  DriveFacts f;
  f.source = "the EDS " + eds.source + " (each object's DefaultValue: the drive as it ships)";
  f.node_id = node;
  f.vendor_name = eds.info.vendor_name;
  f.product_name = eds.info.product_name;
  f.device_type = eds_fact(eds, 0x1000, 0, node);
  f.vendor_id = eds_fact(eds, 0x1018, 1, node);
  f.product_code = eds_fact(eds, 0x1018, 2, node);
  f.revision = eds_fact(eds, 0x1018, 3, node);
  f.serial = eds_fact(eds, 0x1018, 4, node);
  // [DeviceInfo] states vendor and product too (CiA 306: the same as 0x1018's).
  auto fallback = [](Fact& fact, std::uint32_t info, const char* key) {
    if (!fact.known() && info != 0) {
      fact.state = State::kKnown;
      fact.value = info;
      fact.size = 4;
      fact.note = std::string("[DeviceInfo] ") + key;
    }
  };
  fallback(f.vendor_id, eds.info.vendor_number, "VendorNumber");
  fallback(f.product_code, eds.info.product_number, "ProductNumber");
  fallback(f.revision, eds.info.revision_number, "RevisionNumber");
  f.device_name = eds_fact(eds, 0x1008, 0, node);
  f.supported_modes = eds_fact(eds, 0x6502, 0, node);
  f.rated_torque = eds_fact(eds, 0x6076, 0, node);
  f.si_unit_velocity = eds_fact(eds, 0x60A9, 0, node);
  f.max_torque = eds_fact(eds, 0x6072, 0, node);
  f.heartbeat = eds_fact(eds, 0x1017, 0, node);
  f.consumer_heartbeat = eds_fact(eds, 0x1016, 1, node);
  f.interpolation_value = eds_fact(eds, 0x60C2, 1, node);
  f.interpolation_index = eds_fact(eds, 0x60C2, 2, node);
  f.abort_connection = eds_fact(eds, 0x6007, 0, node);
  f.quick_stop_option = eds_fact(eds, 0x605A, 0, node);
  f.target_torque = eds_fact(eds, 0x6071, 0, node);
  f.velocity_actual = eds_fact(eds, 0x606C, 0, node);
  f.torque_actual = eds_fact(eds, 0x6077, 0, node);
  for (std::uint16_t n = 0; n < 4; ++n) {
    eds_pdo(eds, static_cast<std::uint16_t>(0x1400 + n), node, f.rpdo[n]);
    eds_pdo(eds, static_cast<std::uint16_t>(0x1800 + n), node, f.tpdo[n]);
  }
  return f;
}

// ---- from a probe ----

namespace {

// `text`: a VISIBLE_STRING (its text kept, no number); else a number (its value, no text).
Fact probe_fact(const canopen::ProbeResult& r, std::uint16_t index, std::uint8_t sub,
                bool text = false) {
  Fact f;
  const canopen::ProbeRead* p = r.find(index, sub);
  if (p == nullptr || p->outcome == canopen::ProbeOutcome::kNotAsked) {
    f.note = "not asked";
    return f;
  }
  switch (p->outcome) {
    case canopen::ProbeOutcome::kValue:
      f.state = State::kKnown;
      if (text) {
        f.text = p->text();
      } else {
        f.value = p->value();
        f.size = static_cast<std::uint8_t>(std::min<std::size_t>(p->data.size(), 255));
      }
      break;
    case canopen::ProbeOutcome::kAborted: {
      const std::uint32_t c = p->abort_code;
      const std::string code = canopen::hex(c, 8) + " (" + canopen::abort_text(c) + ")";
      if (!p->aborted_by_client &&
          (c == canopen::abort_code::kNoObject || c == canopen::abort_code::kNoSubindex)) {
        f.state = State::kAbsent;
        f.note = "the drive answers " + code;
      } else if (!p->aborted_by_client && c == canopen::abort_code::kReadWriteOnly) {
        f.state = State::kPresent;
        f.note = "the drive answers " + code;
      } else {
        f.note = (p->aborted_by_client ? "the probe aborted: " : "the drive answers ") + code;
      }
      break;
    }
    case canopen::ProbeOutcome::kTimedOut:
      f.note = "no answer within " + std::to_string(r.sdo_timeout_ns / 1'000'000) + " ms";
      break;
    case canopen::ProbeOutcome::kNotAsked:
      break;
  }
  return f;
}

void probe_pdo(const canopen::ProbeResult& r, std::uint16_t comm, PdoFacts& p) {
  p.cob_id = probe_fact(r, comm, 1);
  p.transmission_type = probe_fact(r, comm, 2);
  const auto map = static_cast<std::uint16_t>(comm + 0x200);
  p.count = probe_fact(r, map, 0);
  if (p.count.known()) {
    const std::uint32_t n = std::min<std::uint32_t>(p.count.value, 64);
    for (std::uint32_t s = 1; s <= n; ++s)
      p.entries.push_back(probe_fact(r, map, static_cast<std::uint8_t>(s)));
  }
}

}  // namespace

DriveFacts facts_from_probe(const canopen::ProbeResult& r) {
  DriveFacts f;
  f.source = "node " + std::to_string(r.node) + " itself (SDO uploads: the drive as it is now)";
  f.node_id = r.node;
  f.device_type = probe_fact(r, 0x1000, 0);
  f.vendor_id = probe_fact(r, 0x1018, 1);
  f.product_code = probe_fact(r, 0x1018, 2);
  f.revision = probe_fact(r, 0x1018, 3);
  f.serial = probe_fact(r, 0x1018, 4);
  f.device_name = probe_fact(r, 0x1008, 0, true);
  f.supported_modes = probe_fact(r, 0x6502, 0);
  f.rated_torque = probe_fact(r, 0x6076, 0);
  f.si_unit_velocity = probe_fact(r, 0x60A9, 0);
  f.max_torque = probe_fact(r, 0x6072, 0);
  f.heartbeat = probe_fact(r, 0x1017, 0);
  f.consumer_heartbeat = probe_fact(r, 0x1016, 1);
  f.interpolation_value = probe_fact(r, 0x60C2, 1);
  f.interpolation_index = probe_fact(r, 0x60C2, 2);
  f.abort_connection = probe_fact(r, 0x6007, 0);
  f.quick_stop_option = probe_fact(r, 0x605A, 0);
  f.target_torque = probe_fact(r, 0x6071, 0);
  f.velocity_actual = probe_fact(r, 0x606C, 0);
  f.torque_actual = probe_fact(r, 0x6077, 0);
  for (std::uint16_t n = 0; n < 4; ++n) {
    probe_pdo(r, static_cast<std::uint16_t>(0x1400 + n), f.rpdo[n]);
    probe_pdo(r, static_cast<std::uint16_t>(0x1800 + n), f.tpdo[n]);
  }
  return f;
}

}  // namespace wtsim::config
