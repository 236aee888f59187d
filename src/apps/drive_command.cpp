#include "drive_command.hpp"

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "wtsim/canopen/eds.hpp"
#include "wtsim/config/drive_draft.hpp"
#include "wtsim/config/drive_file.hpp"
#include "wtsim/config/yaml_reader.hpp"
#include "wtsim/io/atomic_file.hpp"
#ifdef WTSIM_WITH_PROBE
#include "wtsim/can/socketcan.hpp"
#include "wtsim/canopen/probe.hpp"
#include "wtsim/rt/realtime.hpp"
#endif

namespace wtsim::apps {
namespace {

struct DriveOptions {
  std::string eds;
  std::string interface;
  std::string out;
  int node = 0;
  int master_node = 16;
  int period_ms = 40;
  int timeout_ms = 500;
  bool preoperational = false;
};

// Writes the draft (stdout, or --out atomically), its choices on stderr. The draft is read back
// as a drive file first: one that would not load is this program's bug, and is not written.
int emit(const config::DriveFacts& facts, const DriveOptions& o, const char* prog,
         const std::string& eds_path = "") {
  config::DraftOptions d;
  d.eds_path = eds_path;
  d.master_node = static_cast<std::uint8_t>(o.master_node);
  d.period_ms = static_cast<std::uint8_t>(o.period_ms);
  const config::DriveDraft draft = config::draft_drive_file(facts, d);
  const std::string label = o.out.empty() ? std::string("the draft") : o.out;
  try {
    // As the controller will read it, from where it is written (its eds: relative to it).
    (void)config::read_drive_file(
        YAML::Load(draft.text), o.out.empty() ? label : std::filesystem::absolute(o.out).string());
  } catch (const std::exception& e) {
    std::cerr << prog << ": internal error: the draft does not load as a drive file: " << e.what()
              << '\n';
    return 3;
  }
  if (o.out.empty()) {
    std::cout << draft.text << std::flush;
  } else {
    io::write_file_atomically(o.out, draft.text);
  }
  std::cerr << prog << ": " << (o.out.empty() ? "the draft (stdout)" : o.out) << " for node "
            << o.node << ", from " << facts.source << ":\n";
  for (const std::string& s : draft.summary) std::cerr << "  " << s << '\n';
  for (const std::string& s : draft.missing) std::cerr << "  not found: " << s << '\n';
  return 0;
}

std::string options_text(const DriveOptions& o) {
  std::string s;
  if (o.master_node != 16) s += " --master-node " + std::to_string(o.master_node);
  if (o.period_ms != 40) s += " --period-ms " + std::to_string(o.period_ms);
  return s;
}

int run_from_eds(const DriveOptions& o) {
  const char* prog = "wtsim drive from-eds";
  canopen::Eds eds;
  try {
    eds = canopen::load_eds(o.eds);
  } catch (const std::exception& e) {
    std::cerr << prog << ": " << e.what() << '\n';
    return 1;
  }
  config::DriveFacts f = config::facts_from_eds(eds, static_cast<std::uint8_t>(o.node));
  f.command =
      "wtsim drive from-eds " + o.eds + " --node " + std::to_string(o.node) + options_text(o);
  // The draft names its EDS, relative to where it is written (absolute on stdout).
  namespace fs = std::filesystem;
  const fs::path eds_abs = fs::absolute(o.eds).lexically_normal();
  const std::string eds_path =
      o.out.empty() ? eds_abs.string()
                    : eds_abs.lexically_relative(fs::absolute(o.out).parent_path()).string();
  return emit(f, o, prog, eds_path);
}

#ifdef WTSIM_WITH_PROBE
int run_probe(const DriveOptions& o) {
  const char* prog = "wtsim drive probe";
  const auto node = static_cast<std::uint8_t>(o.node);
  canopen::ProbeConfig pc;
  pc.node = node;
  pc.sdo_timeout_ns = std::int64_t{o.timeout_ms} * 1'000'000;
  pc.enter_preoperational = o.preoperational;
  canopen::Probe probe(pc);
  std::unique_ptr<can::SocketCanTransport> socket;
  try {
    socket = std::make_unique<can::SocketCanTransport>(
        o.interface, std::vector<std::uint32_t>{canopen::sdo_response_id(node)});
  } catch (const can::CanSetupError& e) {
    std::cerr << prog << ": --interface " << o.interface << ": " << e.what() << '\n';
    return 1;
  }
  probe.start(rt::monotonic_ns());
  constexpr std::int64_t kStepNs = 5'000'000;
  while (true) {
    can::Frame f;
    while (probe.pop_frame(f)) {
      can::SendStatus st = socket->send(f);
      for (int retry = 0; st == can::SendStatus::kBufferFull && retry < 100; ++retry) {
        can::Frame ignored;
        std::int64_t rx = 0;
        (void)socket->receive(ignored, rt::monotonic_ns() + 1'000'000, rx);  // wait 1 ms
        st = socket->send(f);
      }
      if (st != can::SendStatus::kOk) {
        std::cerr << prog << ": cannot send on "
                  << o.interface << (st == can::SendStatus::kDown ? " (the interface is down)" : "")
                  << '\n';
        return 1;
      }
    }
    if (probe.done()) break;
    const std::int64_t now = rt::monotonic_ns();
    std::int64_t deadline = now + kStepNs;
    if (probe.deadline_ns() != 0 && probe.deadline_ns() < deadline) deadline = probe.deadline_ns();
    std::int64_t rx = 0;
    const can::RecvStatus rs = socket->receive(f, deadline, rx);
    if (rs == can::RecvStatus::kMessage) probe.on_frame(f, rt::monotonic_ns());
    if (rs == can::RecvStatus::kDown) {
      std::cerr << prog << ": " << o.interface << " is down\n";
      return 1;
    }
    probe.poll(rt::monotonic_ns());
  }
  if (probe.failed()) {
    std::cerr << prog << ": " << probe.error() << " (is node " << o.node << " on "
              << o.interface << " and powered? check --node and the bit rate)\n";
    return 1;
  }
  const canopen::ProbeResult& r = probe.result();
  for (const canopen::ProbeRead& rd : r.reads) {
    const bool absent = rd.outcome == canopen::ProbeOutcome::kAborted && !rd.aborted_by_client &&
                        (rd.abort_code == canopen::abort_code::kNoObject ||
                         rd.abort_code == canopen::abort_code::kNoSubindex);
    if (rd.outcome != canopen::ProbeOutcome::kValue && !absent) {
      std::cerr << prog << ": node " << o.node << ": " << rd.describe(r.sdo_timeout_ns) << '\n';
    }
  }
  config::DriveFacts f = config::facts_from_probe(r);
  f.source = "node " + std::to_string(o.node) + " on " + o.interface +
             " (SDO uploads: the drive as it is now)";
  f.command = "wtsim drive probe --interface " + o.interface + " --node " + std::to_string(o.node) +
              options_text(o);
  return emit(f, o, prog);
}
#endif

void add_common(CLI::App* cmd, DriveOptions& o) {
  cmd->add_option("--node", o.node, "the drive's CANopen node id, 1..127")
      ->required()
      ->check(CLI::Range(1, 127));
  cmd->add_option("--out", o.out,
                  "write the draft to this file (atomically) instead of stdout; the choices go "
                  "to stderr either way");
  cmd->add_option("--master-node", o.master_node,
                  "the controller's node id, whose heartbeat the drive is told to watch "
                  "(0x1016:01)")
      ->default_val(16)
      ->check(CLI::Range(1, 127));
  cmd->add_option("--period-ms", o.period_ms,
                  "the controller's period, written to 0x60C2 when the drive has it")
      ->default_val(40)
      ->check(CLI::Range(1, 255));
}

int guarded(const char* prog, int (*run)(const DriveOptions&), const DriveOptions& o) {
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::cerr << prog << ": " << e.what() << '\n';
    return 1;
  }
}

}  // namespace

void add_drive_command(CLI::App& app) {
  CLI::App* drive = app.add_subcommand(
      "drive", "Commission a drive: a draft drive file from its EDS or from the drive itself");
  drive->require_subcommand(1);

  auto fe = std::make_shared<DriveOptions>();
  CLI::App* from_eds = drive->add_subcommand(
      "from-eds", "Write a draft drive file (config/drives/*.yaml) from the drive's EDS alone");
  from_eds->add_option("eds", fe->eds, "the drive's EDS (CiA 306)")
      ->required()
      ->check(CLI::ExistingFile);
  add_common(from_eds, *fe);
  from_eds->callback([fe] {
    const int rc = guarded("wtsim drive from-eds", run_from_eds, *fe);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });

  auto pr = std::make_shared<DriveOptions>();
  CLI::App* probe = drive->add_subcommand(
      "probe",
      "Ask a drive on a SocketCAN bus over SDO (uploads only: nothing on the drive is changed) "
      "and write the same draft");
#ifdef WTSIM_WITH_PROBE
  probe->add_option("--interface", pr->interface, "the SocketCAN interface, e.g. can0 or vcan0")
      ->required();
  add_common(probe, *pr);
  probe->add_option("--timeout-ms", pr->timeout_ms, "each SDO answer's timeout")
      ->default_val(500)
      ->check(CLI::Range(1, 60000));
  probe->add_flag("--preoperational", pr->preoperational,
                  "first send NMT enter pre-operational (000 [80 N]) to the node: its PDOs stop "
                  "(a drive in operation may fault)");
  probe->callback([pr] {
    const int rc = guarded("wtsim drive probe", run_probe, *pr);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
#else
  probe->allow_extras();
  probe->callback([] {
    std::cerr << "wtsim drive probe: this wtsim was built without SocketCAN "
                 "(WTSIM_BUILD_REALTIME=OFF); build the release preset for it\n";
    throw CLI::RuntimeError(2);
  });
#endif
}

}  // namespace wtsim::apps
