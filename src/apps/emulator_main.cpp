// wtsim-emulator: the bench's drives as CiA 402 devices on the bus, on one shaft. The drive motor
// (can.drive_file) and the generator (can.generator_file, unless can.emulate_generator is false or
// can.generator_mode is none) answer a CANopen master as real drives would: boot-up, SDO, NMT,
// heartbeat, EMCY, PDOs, the 402 state machine, CST (bench::EmulatorNode and canopen::DriveDevice,
// described by config/can/wtsim-drive.eds). A torque actuated at a SYNC takes effect
// (k0 + lambda0) T after the SYNC of the cycle that computed it and is held; the shaft is
// integrated in sub-steps of bench.substep_s on this periodic thread (the same EmulatorCore as
// the offline bench). Watchdog (a drive without RPDO faults) and fault injection from the
// scenario's emulator section. Runs until SIGINT/SIGTERM (or --duration-s), then writes its
// summary.
//
// Exit status: 0 after a clean stop; 2 on bad configuration or missing rights.

#include <spdlog/spdlog.h>

#include <time.h>
#include <CLI/CLI.hpp>

#include <array>
#include <cmath>
#include <optional>
#include <vector>

#include "rt_support.hpp"
#include "wtsim/bench/emulator_node.hpp"
#include "wtsim/can/corrupting_transport.hpp"
#include "wtsim/can/socketcan.hpp"
#include "wtsim/canopen/receive_ids.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/io/atomic_file.hpp"
#include "wtsim/rt/realtime.hpp"

using namespace wtsim;

namespace {

using Options = apps::CommonOptions;

double generator_law(const void* turbine, double speed_radps, double t) {
  return static_cast<const model::Turbine*>(turbine)->generator_torque_bench(speed_radps, t);
}

int run(const Options& o) {
  apps::limit_locked_memory();
  const config::Scenario s = config::load_scenario(o.config, o.sets);
  if (!s.canopen_bus) {
    throw std::runtime_error(o.config + ": bench.bus is ideal: the emulator needs canopen");
  }
  const sim::OperatingPoint op = sim::initial_operating_point(s);
  const emulator::EmulatorConfig ec = sim::emulator_config(s, op);
  emulator::EmulatorCore core(ec);
  const bench::BusConfig& bc = s.can;
  canopen::DriveDevice drive(bench::emulated_device_config(
      bc.drive, bc.master_node, bc.drive_consumer_ms, ec.torque_limit_nm, ec.inertia_kgm2));
  std::optional<canopen::DriveDevice> generator;
  const bool host_generator =
      bc.generator_mode != bench::GeneratorMode::kNone && bc.emulate_generator && bc.generator;
  if (host_generator) {
    generator.emplace(bench::emulated_generator_config(bc, ec.torque_limit_nm, ec.inertia_kgm2));
  }
  std::optional<model::Turbine> turbine;
  bench::GeneratorLaw law;
  if (host_generator && bc.generator_mode == bench::GeneratorMode::kMeasured) {
    if (s.controller.input != control::ControllerConfig::Input::kWind) {
      throw std::runtime_error(o.config +
                               ": can.generator_mode measured needs input.type wind (the "
                               "generator's own controller runs the turbine's generator law)");
    }
    turbine.emplace(s.turbine);
    law = {&generator_law, &*turbine};
  }
  const std::array<const canopen::DriveDevice*, 2> devices{&drive,
                                                           generator ? &*generator : nullptr};
  can::SocketCanTransport socket(o.interface, canopen::device_receive_ids(bc.master_node, devices));
  apps::BackgroundWriter writer("", o.bus_log, o.interface, 1024);
  // Injected bus corruption (emulator.faults.corrupt_frame_fraction) sits between the devices and
  // the socket, so the bus log shows the frames as they went out.
  can::CorruptingTransport wire(socket, ec.faults.corrupt_frame_fraction, ec.faults.seed);
  apps::LoggingTransport logged(wire, writer.frames());
  dsp::Histogram tick_latency(1e-6, 20000);
  apps::install_stop_signals();  // before the writer thread starts: it inherits SIGPIPE ignored
  writer.start();

  const rt::RtStatus rts =
      apps::enter_realtime_for(s.realtime.priority, s.realtime.cpu, o.best_effort);
  const std::string change = ec.delay_change
                                 ? fmt::format(" ({} s from the cycle at {} s on)",
                                               ec.delay_change->delay_s, ec.delay_change->at_s)
                                 : std::string();
  spdlog::info("wtsim-emulator: {} on {}, J_s = {} kg m^2, delay {} s{}, sub-step {} s, nodes {}{}",
               o.config, o.interface, ec.inertia_kgm2, ec.delay_s, change, ec.substep_s,
               drive.config().node_id,
               generator ? " and " + std::to_string(generator->config().node_id) : "");

  const auto step_ns = static_cast<std::int64_t>(std::llround(ec.substep_s * 1e9));
  const std::int64_t t0 = rt::monotonic_ns();
  bench::EmulatorNode node(core, drive, generator ? &*generator : nullptr, logged, t0, law);
  node.run_from_power_on();     // a shaft that never waits: physics from power-up
  node.epoch_at_first_cycle();  // the scenario's times (faults, delay change) from the master's t =
                                // 0
  node.power_on(t0);
  const std::int64_t end =
      o.duration_s > 0.0 ? t0 + static_cast<std::int64_t>(o.duration_s * 1e9) : INT64_MAX;
  auto clock = [] { return rt::monotonic_ns(); };
  std::int64_t next = t0 + step_ns;
  bool was_faulted = false;
  std::uint64_t ticks = 0;
  // ---- the periodic loop: frames handled as they arrive, the shaft advanced every sub-step ----
  while (!apps::g_stop.load(std::memory_order_relaxed) && next < end) {
    node.pump(next, clock);           // returns at the tick deadline
    if (rt::monotonic_ns() < next) {  // returned early: the bus is down; keep the tick rate
      const timespec ts{static_cast<time_t>(next / 1000000000),
                        static_cast<long>(next % 1000000000)};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    }
    const std::int64_t woke = rt::monotonic_ns();
    tick_latency.record(static_cast<double>(woke - next) * 1e-9);
    node.poll(woke);
    if (node.any_fault() != was_faulted) {
      was_faulted = node.any_fault();
      writer.events().try_push(
          {apps::LogEvent::kDriveFault, ticks, static_cast<double>(drive.error_code())});
    }
    ++ticks;
    next += step_ns;
    if (next <= woke) next = woke + step_ns;  // missed sub-steps: integrate over the gap
  }
  writer.stop();
  const emulator::EmulatorStats& st = core.stats();
  const bench::EmulatorNodeStats& ns = node.stats();
  const can::BusStats& bs = socket.stats();
  // The applied delays against the configured ones: before the delay change (throughout without
  // one) and from it on. The error: the p99 or the minimum the farthest from its configured.
  const dsp::Histogram& d = core.applied_delay();
  const dsp::Histogram& d_after = core.applied_delay_after_change();
  auto delay_error = [](const dsp::Histogram& h, double configured) {
    return h.count() == 0 ? 0.0
                          : std::max(std::abs(h.percentile(0.99) - configured),
                                     std::abs(h.min() - configured));
  };
  nlohmann::json j;
  j["program"] = "wtsim-emulator";
  j["config"] = o.config;
  j["interface"] = o.interface;
  j["syncs"] = ns.syncs;
  j["rpdos"] = ns.rpdos;
  j["actuations"] = st.actuations;
  j["commands_late"] = st.commands_late;
  j["commands_dropped"] = st.commands_dropped;
  j["feedback_dropped_injected"] = ns.tpdos_withheld;
  j["frames_corrupted_injected"] = wire.corrupted();
  j["watchdog_trips"] = ns.watchdog_trips;
  j["output_overflows"] = ns.output_overflows;
  nlohmann::json nodes = nlohmann::json::array();
  for (const canopen::DriveDevice* dev : devices) {
    if (dev == nullptr) continue;
    const canopen::DriveDeviceCounters& c = dev->counters();
    nodes.push_back({{"node", dev->config().node_id},
                     {"nmt_state", canopen::to_string(dev->nmt_state())},
                     {"drive_state", canopen::to_string(dev->drive_state())},
                     {"statusword", dev->statusword()},
                     {"error_code", dev->error_code()},
                     {"heartbeat_losses", c.heartbeat_losses},
                     {"rpdo_length_errors", c.rpdo_length_errors},
                     {"frames_ignored", c.frames_ignored}});
  }
  j["nodes"] = nodes;
  // The writes taken without effect (a drive file for another drive, no EDS), once each.
  nlohmann::json notes = nlohmann::json::array();
  for (const canopen::DriveDevice* dev : devices) {
    if (dev == nullptr) continue;
    for (const std::string& n : bench::emulation_notes(*dev)) {
      spdlog::warn("wtsim-emulator: {}", n);
      notes.push_back(n);
    }
  }
  j["emulation_notes"] = notes;
  j["faulted_at_exit"] = node.any_fault();
  j["applied_torque_at_exit_nm"] = core.applied_torque();
  j["commands_superseded"] = st.commands_superseded;
  j["configured_delay_s"] = ec.delay_s;
  j["applied_delay_s"] = apps::histogram_json(d, 1.0);
  double error = delay_error(d, ec.delay_s);
  j["epoch_after_start_s"] = node.epoch_found()
                                 ? nlohmann::json(static_cast<double>(node.epoch_ns() - t0) * 1e-9)
                                 : nlohmann::json(nullptr);
  if (ec.delay_change) {  // the master's time: from its first cyclic SYNC
    j["delay_change_at_s"] = ec.delay_change->at_s;
    j["configured_delay_after_change_s"] = ec.delay_change->delay_s;
    j["applied_delay_after_change_s"] = apps::histogram_json(d_after, 1.0);
    error = std::max(error, delay_error(d_after, ec.delay_change->delay_s));
  }
  j["applied_delay_error_p99_of_period"] = error / ec.period_s;
  j["tick_latency_us"] = apps::histogram_json(tick_latency, 1e6);
  j["ticks"] = ticks;
  j["final_speed_radps"] = core.speed();
  j["send_failures"] = ns.send_failures;
  j["bus"] = {{"sent", bs.sent},
              {"received", bs.received},
              {"send_buffer_full", bs.send_buffer_full},
              {"error_frames", bs.error_frames},
              {"rx_overflow_drops", bs.rx_overflow_drops},
              {"down_events", bs.down_events + ns.bus_down}};
  j["locked_memory_kib"] = rt::locked_memory_kib();
  j["realtime"] = apps::realtime_json(rts);
  if (!o.summary_json.empty()) io::write_file_atomically(o.summary_json, j.dump(2) + "\n");
  spdlog::info("wtsim-emulator: {} syncs, {} RPDOs, {} watchdog trips", ns.syncs, ns.rpdos,
               ns.watchdog_trips);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wtsim-emulator: the converter, motor and shaft on SocketCAN"};
  Options o;
  apps::add_common_options(app, o, "stop after this long (default: at a signal)");
  return apps::run_program("wtsim-emulator", app, argc, argv, [&] { return run(o); });
}
