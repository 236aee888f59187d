#include "wtsim/config/run_log.hpp"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <span>
#include <stdexcept>
#include <string_view>

#include "wtsim/canopen/candump.hpp"
#include "wtsim/canopen/sdo.hpp"
#include "wtsim/config/drive_file.hpp"
#include "wtsim/control/telemetry_samples.hpp"

namespace wtsim::config {
namespace {

std::ifstream open_log(const std::string& path, const char* expected) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw std::runtime_error(path + ": is a directory, expected " + expected);
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::runtime_error(
        path + ": cannot be read (" +
        (std::filesystem::exists(path, ec) ? "permission denied" : "no such file") + ")");
  }
  return in;
}

std::string fmt(int precision, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  return buf;
}

std::string hex_id(std::uint32_t id) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%03X", static_cast<unsigned>(id));
  return buf;
}

// The default layout's PDOs, decoded by their mappings: an object's byte offset in the frame,
// and the frame's length (whole bytes, the entries in order).
constexpr std::size_t mapped_offset(std::span<const std::uint32_t> mapping, std::uint16_t index) {
  std::size_t offset = 0;
  for (const std::uint32_t e : mapping) {
    if ((e >> 16) == index) break;
    offset += (e & 0xFF) / 8;
  }
  return offset;
}
constexpr std::size_t mapped_length(std::span<const std::uint32_t> mapping) {
  std::size_t bytes = 0;
  for (const std::uint32_t e : mapping) bytes += (e & 0xFF) / 8;
  return bytes;
}
constexpr std::size_t kTpdoLength = mapped_length(canopen::kDefaultTpdo1Mapping);
constexpr std::size_t kTpdoVelocity = mapped_offset(canopen::kDefaultTpdo1Mapping, 0x606C);
constexpr std::size_t kTpdoTorque = mapped_offset(canopen::kDefaultTpdo1Mapping, 0x6077);
constexpr std::size_t kRpdoLength = mapped_length(canopen::kDefaultRpdo1Mapping);
constexpr std::size_t kRpdoControlword = mapped_offset(canopen::kDefaultRpdo1Mapping, 0x6040);
constexpr std::size_t kRpdoTarget = mapped_offset(canopen::kDefaultRpdo1Mapping, 0x6071);
static_assert(kTpdoLength == 8 && kTpdoVelocity == 2 && kTpdoTorque == 6);
static_assert(kRpdoLength == 4 && kRpdoControlword == 0 && kRpdoTarget == 2);

void check_default_mapping(const canopen::NodePlan& p, const std::string& what) {
  if (!p.pdo_mapping.configure) return;
  const bool same =
      std::equal(p.pdo_mapping.rpdo1.begin(), p.pdo_mapping.rpdo1.end(),
                 canopen::kDefaultRpdo1Mapping.begin(), canopen::kDefaultRpdo1Mapping.end()) &&
      std::equal(p.pdo_mapping.tpdo1.begin(), p.pdo_mapping.tpdo1.end(),
                 canopen::kDefaultTpdo1Mapping.begin(), canopen::kDefaultTpdo1Mapping.end());
  if (!same) {
    throw std::runtime_error(
        what + " (node " + std::to_string(p.node_id) +
        "): its pdo_mapping is configured otherwise than the default layout (RPDO1 controlword "
        "+ target torque, TPDO1 statusword + velocity actual + torque actual); wtsim identify "
        "decodes a candump log by the default layout only");
  }
}

void check_node_ids(const CandumpNodes& nodes) {
  if (nodes.generator && nodes.generator->node_id == nodes.drive.node_id &&
      nodes.generator_mode != bench::GeneratorMode::kNone) {
    throw std::runtime_error("the drive and the generator are both node " +
                             std::to_string(nodes.drive.node_id));
  }
}

std::vector<ident::CycleSample> decode_candump_log(std::istream& in, const std::string& path,
                                                   const CandumpNodes& nodes, bool use_applied) {
  check_default_mapping(nodes.drive, nodes.drive_label);
  const bool with_gen =
      nodes.generator.has_value() && nodes.generator_mode != bench::GeneratorMode::kNone;
  const bool gen_commanded = with_gen && nodes.generator_mode == bench::GeneratorMode::kCommanded;
  if (with_gen) check_default_mapping(*nodes.generator, nodes.generator_label);
  const std::uint32_t drive_id = nodes.drive.node_id;
  const std::uint32_t gen_id = with_gen ? nodes.generator->node_id : 0;

  // The cycle being read: what arrived since its SYNC.
  struct Cycle {
    std::int64_t sec = 0;
    double frac = 0.0;
    std::optional<double> speed, drive_actual, gen_actual, drive_target, gen_target;
    bool not_enabled = false;
  };
  std::vector<ident::CycleSample> samples;
  std::optional<Cycle> cur;
  std::int64_t epoch = 0;
  double last_speed = 0.0;
  std::size_t drive_tpdos = 0, drive_rpdos = 0, gen_pdos = 0;
  auto close = [&]() {
    if (!cur) return;
    ident::CycleSample s;
    s.time_s = static_cast<double>(cur->sec - epoch) + cur->frac;
    s.feedback_held = !cur->speed;
    s.speed_radps = cur->speed.value_or(last_speed);
    last_speed = s.speed_radps;
    const bool have_command = cur->drive_target && (!gen_commanded || cur->gen_target) &&
                              (!with_gen || gen_commanded || cur->gen_actual);
    if (have_command) {
      double gen = 0.0;
      if (gen_commanded) {
        gen = *cur->gen_target;
      } else if (with_gen) {
        gen = *cur->gen_actual;
      }
      s.command_nm = *cur->drive_target - gen;
    }
    s.faulted = !have_command || cur->not_enabled;
    if (use_applied && cur->drive_actual && (!with_gen || cur->gen_actual)) {
      s.applied_nm = *cur->drive_actual - (with_gen ? *cur->gen_actual : 0.0);
    }
    samples.push_back(s);
  };

  std::string line;
  std::size_t line_no = 0;
  canopen::CandumpLine f;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    const std::string where = path + ":" + std::to_string(line_no);
    if (const std::string why = canopen::parse_candump_line(line, f); !why.empty()) {
      throw std::runtime_error(where + ": " + why);
    }
    if (f.extended || f.rtr) continue;
    if (f.id == 0x080) {
      if (!cur && samples.empty()) epoch = f.sec;
      close();
      cur = Cycle{};
      cur->sec = f.sec;
      cur->frac = f.frac;
      const double t = static_cast<double>(f.sec - epoch) + f.frac;
      if (!samples.empty() && !(t > samples.back().time_s)) {
        throw std::runtime_error(where + ": SYNC at " + fmt(17, t) +
                                 " s (from the first), not after the one before");
      }
      continue;
    }
    const bool drive_tpdo = f.id == 0x180 + drive_id, drive_rpdo = f.id == 0x200 + drive_id;
    const bool gen_tpdo = with_gen && f.id == 0x180 + gen_id;
    const bool gen_rpdo = gen_commanded && f.id == 0x200 + gen_id;
    if (!(drive_tpdo || drive_rpdo || gen_tpdo || gen_rpdo)) continue;
    const canopen::NodePlan& plan = (drive_tpdo || drive_rpdo) ? nodes.drive : *nodes.generator;
    const std::string who = std::string(drive_tpdo || drive_rpdo ? "the drive" : "the generator") +
                            " (node " + std::to_string(plan.node_id) + ")";
    const bool tpdo = drive_tpdo || gen_tpdo;
    const std::size_t want = tpdo ? kTpdoLength : kRpdoLength;
    if (f.len != want) {
      throw std::runtime_error(where + ": " + (tpdo ? "TPDO1 " : "RPDO1 ") + hex_id(f.id) + " of " +
                               who + " has " + std::to_string(f.len) +
                               " bytes, the default layout " + std::to_string(want));
    }
    if (drive_tpdo) ++drive_tpdos;
    if (drive_rpdo) ++drive_rpdos;
    if (gen_tpdo || gen_rpdo) ++gen_pdos;
    if (!cur) continue;  // before the first SYNC
    if (tpdo) {
      const double torque =
          plan.units.torque_nm(canopen::load_le_value<std::int16_t>(&f.data[kTpdoTorque]));
      if (drive_tpdo && !cur->speed) {
        cur->speed =
            plan.units.velocity_radps(canopen::load_le_value<std::int32_t>(&f.data[kTpdoVelocity]));
        cur->drive_actual = torque;
      } else if (gen_tpdo && !cur->gen_actual) {
        cur->gen_actual = torque;
      }
    } else {
      std::optional<double>& target = drive_rpdo ? cur->drive_target : cur->gen_target;
      if (!target) {
        target = plan.units.torque_nm(canopen::load_le_value<std::int16_t>(&f.data[kRpdoTarget]));
        if (canopen::load_le_value<std::uint16_t>(&f.data[kRpdoControlword]) != 0x000F) {
          cur->not_enabled = true;
        }
      }
    }
  }
  if (in.bad()) throw std::runtime_error(path + ": read error");
  close();
  if (samples.empty()) {
    throw std::runtime_error(path + ": no SYNC (0x080) in the log: no cycle to identify");
  }
  if (drive_tpdos == 0 || drive_rpdos == 0) {
    throw std::runtime_error(path + ": no " + (drive_tpdos == 0 ? "TPDO1 " : "RPDO1 ") +
                             hex_id((drive_tpdos == 0 ? 0x180 : 0x200) + drive_id) +
                             " of the drive (node " + std::to_string(drive_id) +
                             ") in the log: is the drive file the one of this bus?");
  }
  if (with_gen && gen_pdos == 0) {
    throw std::runtime_error(path + ": no PDO of the generator (node " + std::to_string(gen_id) +
                             ", " + hex_id(0x180 + gen_id) + "/" + hex_id(0x200 + gen_id) +
                             ") in the log: is the generator file the one of this bus?");
  }
  return samples;
}

}  // namespace

std::vector<ident::CycleSample> read_telemetry_csv(const std::string& path,
                                                   double torque_quantum_nm, bool use_applied) {
  std::ifstream in = open_log(path, "a telemetry CSV file");
  return control::read_cycle_samples(in, path, torque_quantum_nm, use_applied);
}

CandumpNodes candump_nodes_of_scenario(const bench::BusConfig& can,
                                       const std::string& scenario_path) {
  CandumpNodes nodes;
  nodes.drive = can.drive.plan;
  if (can.generator) nodes.generator = can.generator->plan;
  nodes.generator_mode = can.generator_mode;
  nodes.drive_label = scenario_path + ": can.drive_file (" + can.drive.name + ")";
  if (can.generator) {
    nodes.generator_label = scenario_path + ": can.generator_file (" + can.generator->name + ")";
  }
  return nodes;
}

CandumpNodes candump_nodes_of_drive_files(const std::string& drive_file,
                                          const std::string& generator_file) {
  CandumpNodes nodes;
  nodes.drive = load_drive_file(drive_file).plan;
  nodes.drive_label = drive_file;
  nodes.generator_label = generator_file;
  if (!generator_file.empty()) nodes.generator = load_drive_file(generator_file).plan;
  nodes.generator_mode =
      nodes.generator ? bench::GeneratorMode::kCommanded : bench::GeneratorMode::kNone;
  return nodes;
}

bool is_candump_log(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    canopen::CandumpLine f;
    return canopen::parse_candump_line(line, f).empty();
  }
  return false;
}

std::vector<ident::CycleSample> read_candump_log(std::istream& in, const std::string& name,
                                                 const CandumpNodes& nodes, bool use_applied) {
  check_node_ids(nodes);
  return decode_candump_log(in, name, nodes, use_applied);
}

std::vector<ident::CycleSample> read_candump_log(const std::string& path, const CandumpNodes& nodes,
                                                 bool use_applied) {
  check_node_ids(nodes);
  std::ifstream in = open_log(path, "a candump log");
  return decode_candump_log(in, path, nodes, use_applied);
}

}  // namespace wtsim::config
