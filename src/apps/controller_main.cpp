// wtsim-controller: the 40 ms periodic SCHED_FIFO task and the bus's CANopen master. It brings
// the drives (the scenario's drive files) up: NMT reset communication and each boot-up, their
// device type and identity checked, the configuration written by SDO (CST, the mapping, the
// heartbeat, the file's own writes), NMT start, and the CiA 402 walk to Operation enabled, each
// step with its timeout; then every cycle: SYNC, the drives' TPDOs up to
// realtime.feedback_timeout_s, the compensated torque through the configured strategy (the same
// ControllerCore as the offline bench), the RPDOs (controlword, target torque in ‰ of the rated
// torque).
//
// Faults and their policy (the protective logic is the core's, protection.hpp, the same as
// offline):
//   - feedback missing or the bus down: the last speed is held, the event counted and logged,
//     the cycle goes on; an outage shorter than protection.max_missing_feedback cycles is ridden
//     through and the run resumes by itself;
//   - a latched fault (feedback missing for that many cycles, a drive's fault bit, a lost
//     heartbeat, a drive that reset or left operational, over/underspeed, a frozen sensor, a
//     non-finite value, torque limited too long, or realtime.max_consecutive_overruns overruns in
//     a row): the torque ramps to zero over protection.fault_ramp_s, then the clean stop (the
//     drives disabled: switched on, not enabled; NMT pre-operational), exit status 3. Leaving a
//     drive's fault takes an explicit reset: --reset-drive-fault (the fault-reset edge at the
//     start-up); nothing else sends one.
//   - a start-up that fails (a drive that does not boot, answers an abort, has the wrong
//     identity, does not reach Operation enabled): the error names the node, the step, the object
//     and the abort code; no torque was sent; exit status 4.
//   - SIGINT/SIGTERM: the same ramp and clean stop, then exit 0.
//
// Exit status: 0 after a clean stop (duration reached, or a signal); 2 on bad configuration or
// missing rights; 3 after a trip; 4 when the start-up failed; 5 when --identify's estimate was
// refused (the data could not determine the plant: the reason is logged and in the JSON).
//
// --identify DIR: the scenario's identification block runs (its excitation added to the
// compensated command, the protection active); after the run its window is identified off the
// loop, as `wtsim identify` would on the telemetry, into DIR/identification.json and
// DIR/identified-bench.yaml. compensation.design identified or tracking redesign in the loop
// (the core's self-tuning); the summary's "tuning" records the designs and the estimates.
//
// --http ADDR: the operator page (web::Server, read-only) on its own threads at normal priority,
// started before the loop goes SCHED_FIFO. It is fed from the writer thread's copy of the
// telemetry ring (web::LiveFeed: the references from the same wind, the running deviations) and
// from web::LiveStatus, which the loop only stores atomics into. --http-linger-s keeps it
// serving the final state for that long after the stop.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <filesystem>
#include <optional>

#include "rt_support.hpp"
#include "sd_supervisor.hpp"
#include "wtsim/bench/controller_node.hpp"
#include "wtsim/can/socketcan.hpp"
#include "wtsim/canopen/receive_ids.hpp"
#include "wtsim/config/scenario.hpp"
#include "wtsim/discon/discon.hpp"
#include "wtsim/io/atomic_file.hpp"
#include "wtsim/rt/realtime.hpp"
#include "wtsim/sim/identification.hpp"
#include "wtsim/web/live.hpp"
#include "wtsim/web/server.hpp"

using namespace wtsim;

namespace {

struct Options : apps::CommonOptions {
  std::string telemetry;
  std::string identify;
  std::string http;
  double http_linger_s = 0.0;
  double http_history_s = 60.0;
  bool reset_drive_fault = false;
};

int run(const Options& o) {
  apps::limit_locked_memory();
  const config::Scenario s = config::load_scenario(o.config, o.sets);
  const double period = s.controller.design.period_s;
  const double duration = o.duration_s > 0.0 ? o.duration_s : s.duration_s;
  const auto cycles = static_cast<std::uint64_t>(std::llround(duration / period)) + 1;
  const control::ExcitationConfig& excitation = s.controller.excitation;
  if (!o.identify.empty() && !excitation.enabled()) {
    throw std::runtime_error("--identify " + o.identify + ": " + o.config +
                             " has no identification block (excitation, amplitude_nm, "
                             "duration_s) to run");
  }
  if (!o.identify.empty() && excitation.end_s() > duration + 1e-9) {
    throw std::runtime_error("--identify: the identification window ends at " +
                             std::to_string(excitation.end_s()) + " s, after the run's " +
                             std::to_string(duration) + " s");
  }

  // Setup: everything allocated, opened and bound before the loop.
  std::optional<model::Turbine> turbine;
  std::optional<model::Wind> wind;
  if (s.controller.input == control::ControllerConfig::Input::kWind) {
    turbine.emplace(s.turbine);
    // Built for the scenario's duration, as offline (a Kaimal series depends on its length), so
    // the two runs see the same wind; a longer run holds the last value.
    wind.emplace(model::Wind::build(s.wind, s.duration_s));
  }
  // The turbine's DISCON controller, when it has one: loaded here, started by core.reset.
  const std::unique_ptr<model::TurbineController> turbine_control =
      turbine ? discon::make_controller(s.turbine, "bench") : nullptr;
  // Its per-cycle call timed, as the rest of the cycle is.
  std::optional<apps::TimedController> timed_control;
  if (turbine_control) timed_control.emplace(*turbine_control);
  control::ControllerCore core(s.controller, turbine ? &*turbine : nullptr, wind ? &*wind : nullptr,
                               timed_control ? &*timed_control : nullptr);
  const sim::OperatingPoint op = sim::initial_operating_point(s);
  core.reset(0.0, op.speed_radps);
  // The drive motor is brought from wherever its shaft is to the start speed (the spin-up).
  canopen::Master master(bench::master_config(sim::bus_config(s, op, true)));
  can::SocketCanTransport socket(o.interface, canopen::master_receive_ids(master));
  std::atomic<std::uint64_t> cycles_done{0};  // stored by the loop, read by sd (writer thread)
  apps::SdSupervisor sd(cycles_done);         // declared before the writer that calls it
  apps::BackgroundWriter writer(o.telemetry, o.bus_log, o.interface,
                                static_cast<std::size_t>(s.realtime.telemetry_ring));
  apps::LoggingTransport logged(socket, writer.frames());
  bench::ControllerNode node(core, master, logged, s.can.generator_mode);
  dsp::Histogram wake(1e-6, 40000), s2c(1e-6, 40000), compute(1e-6, 40000);  // s, to 40 ms
  dsp::Histogram controller_call(1e-6, 40000);  // the DISCON call's, when there is one
  writer.on_tick([&sd] { sd.tick(); });  // systemd: READY=1, then WATCHDOG=1 while cycles advance
  // The identification window's records (and the taps' history before it), for the estimate
  // after the run: collected on the writer thread, never in the loop.
  std::vector<control::ControlRecord> window;
  const sim::IdentificationSpan span = sim::identification_span(s.controller);
  if (excitation.enabled()) {
    window.reserve(static_cast<std::size_t>((span.to_s - span.from_s) / period) + 8);
  }
  // The operator page: the feed on the writer thread, the server on threads of its own.
  web::LiveStatus live_status;
  std::optional<web::LiveFeed> live;
  std::optional<web::Server> server;
  if (!o.http.empty()) {
    web::ServerOptions so;
    try {
      so.address = web::parse_address(o.http);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(std::string("--http: ") + e.what());
    }
    live.emplace(s, turbine ? &*turbine : nullptr, wind ? &*wind : nullptr, &live_status,
                 o.http_history_s);
    web::Site site;
    site.status = [&live](std::string_view) { return live->status(); };
    site.live = &*live;
    server.emplace(so, site);
  }
  if (excitation.enabled() || live) {
    writer.on_record([&](const apps::RtRecord& r) {
      if (excitation.enabled() && span.holds(r.rec.time_s)) {
        window.push_back(r.rec);
      }
      if (live) {
        live->push({r.rec, r.wakeup_latency_us, r.sync_to_command_us, r.feedback_ok,
                    r.controller_call_us});
      }
    });
  }
  apps::install_stop_signals();  // before the threads start: they inherit SIGPIPE ignored
  if (server) {
    server->start();  // normal priority: before enter_realtime
    spdlog::info("wtsim-controller: the operator page at {}", server->url());
  }
  writer.start();

  const rt::RtStatus rts =
      apps::enter_realtime_for(s.realtime.priority, s.realtime.cpu, o.best_effort);
  spdlog::info("wtsim-controller: {} on {}, T = {} s, strategy {}, M = {}, {} cycles", o.config,
               o.interface, period, control::to_string(s.controller.strategy),
               s.controller.design.multiple, cycles);

  const auto period_ns = static_cast<std::int64_t>(std::llround(period * 1e9));
  const auto timeout_ns =
      static_cast<std::int64_t>(std::llround(s.realtime.feedback_timeout_s * 1e9));
  auto clock = [] { return rt::monotonic_ns(); };
  std::uint64_t cycle = 0;
  std::uint64_t controller_calls = 0;  // the timed controller's calls seen so far
  auto log_events = [&] {
    for (const canopen::MasterEvent& e : node.events()) {
      writer.events().try_push({apps::LogEvent::kCanopen, cycle,
                                static_cast<double>(e.emcy.error_code), e.node,
                                static_cast<std::uint8_t>(e.kind)});
    }
  };
  // ---- the start-up: up to NMT start by SDO (no cycle needed), then cycles to Operation
  // enabled; torque 0 throughout ----
  const std::int64_t startup_begin = rt::monotonic_ns();
  node.start(startup_begin);
  if (o.reset_drive_fault) {  // the explicit reset: the fault-reset edge on the way up
    for (std::size_t i = 0; i < master.node_count(); ++i) {
      if (master.plan(i).commanded) master.request_fault_reset(i);
    }
  }
  while (!master.failed() && master.phase() < canopen::MasterPhase::kEnabling &&
         !apps::g_stop.load(std::memory_order_relaxed)) {
    node.pump(rt::monotonic_ns() + 1'000'000, clock);
    live_status.publish_master(master);
  }
  rt::PeriodicTimer timer(period_ns);
  timer.start(rt::monotonic_ns() + period_ns);
  std::uint64_t startup_cycles = 0;  // from NMT start to Operation enabled (RPDOs with torque 0)
  // One cycle of the start-up or the stop: SYNC, the TPDOs, the master's RPDOs with torque 0.
  auto zero_torque_cycle = [&] {
    timer.wait();
    const std::int64_t woke = rt::monotonic_ns();
    node.begin_cycle(woke);
    node.receive(woke + timeout_ns, clock);
    node.finish_startup_cycle(rt::monotonic_ns());
    log_events();
    live_status.publish_master(master);
  };
  while (!master.failed() && !master.ready() && !apps::g_stop.load(std::memory_order_relaxed)) {
    ++startup_cycles;
    zero_torque_cycle();
    timer.finish_cycle();
  }
  const std::int64_t startup_end = rt::monotonic_ns();
  std::string stopped_by = "duration";
  int exit_code = 0;
  if (master.failed()) {
    stopped_by = "startup_failed";
    exit_code = 4;
    spdlog::error("wtsim-controller: start-up failed: {}", canopen::describe(master.error()));
  } else if (!master.ready()) {
    stopped_by = "signal";
  } else {
    const canopen::SpeedReport& sr = master.speed_report();
    spdlog::info(
        "wtsim-controller: drives in Operation enabled after {:.3f} s; spin-up ({}) from {:.3f} "
        "to {:.3f} rad/s in {:.3f} s, holding {:.3f} N m, preset {:.3f} N m",
        static_cast<double>(startup_end - startup_begin) * 1e-9,
        sr.mode == canopen::kModeCsv  ? "CSV"
        : sr.mode == canopen::kModePv ? "PV"
                                      : "none",
        sr.start_speed_radps, sr.speed_at_t0_radps, static_cast<double>(sr.spin_up_ns) * 1e-9,
        sr.holding_torque_nm, sr.preset_torque_nm);
  }
  const bool run_cycles = master.ready();
  const std::int64_t t0 = timer.deadline();
  bool fault_logged = false;
  if (run_cycles) live_status.state.store(web::RunState::kRunning, std::memory_order_relaxed);
  // ---- the cyclic loop: no allocation, no blocking locks, no file I/O, no formatting ----
  for (; run_cycles && cycle < cycles; ++cycle) {
    const std::int64_t latency = timer.wait();
    const std::int64_t woke = timer.deadline() + latency;
    const double t = static_cast<double>(timer.deadline() - t0) * 1e-9;
    if (apps::g_stop.load(std::memory_order_relaxed)) {
      core.raise_fault(control::FaultCause::kStopRequested, t);
    }
    node.begin_cycle(woke);
    apps::RtRecord r;
    node.receive(woke + timeout_ns, clock);
    node.finish_cycle(t, r.rec, rt::monotonic_ns());
    r.feedback_ok = node.feedback_fresh();
    const std::int64_t sent = rt::monotonic_ns();
    wake.record(static_cast<double>(latency) * 1e-9);
    s2c.record(static_cast<double>(sent - woke) * 1e-9);
    r.wakeup_latency_us = static_cast<double>(latency) * 1e-3;
    r.sync_to_command_us = static_cast<double>(sent - woke) * 1e-3;
    r.compute_us = static_cast<double>(rt::monotonic_ns() - woke) * 1e-3;  // busy time
    if (timed_control && timed_control->calls() > controller_calls) {
      controller_calls = timed_control->calls();
      controller_call.record(static_cast<double>(timed_control->last_ns()) * 1e-9);
      r.controller_call_us = static_cast<double>(timed_control->last_ns()) * 1e-3;
    }
    writer.telemetry().try_push(r);
    cycles_done.store(cycle + 1, std::memory_order_relaxed);
    live_status.publish_cycle(cycle + 1, timer.overruns(), core);
    live_status.publish_master(master);
    log_events();
    if (!r.feedback_ok) {
      writer.events().try_push({apps::LogEvent::kFeedbackMissing, cycle,
                                static_cast<double>(core.protection().missing_in_row())});
    }
    if (core.faulted() && !fault_logged) {
      fault_logged = true;
      writer.events().try_push(
          {apps::LogEvent::kTrip, cycle, static_cast<double>(static_cast<int>(core.fault()))});
    }
    if (core.stopped()) {  // the fault ramp is over: zero torque sent
      ++cycle;
      break;
    }
    compute.record(static_cast<double>(rt::monotonic_ns() - woke) * 1e-9);
    const std::int64_t skipped = timer.finish_cycle();
    if (skipped > 0) {
      writer.events().try_push({apps::LogEvent::kOverrun, cycle, static_cast<double>(skipped)});
      if (timer.consecutive_overruns() >= s.realtime.max_consecutive_overruns) {
        core.raise_fault(control::FaultCause::kOverruns, t);
      }
    }
  }
  // ---- clean stop: torque 0, the drives disabled (switched on), NMT pre-operational ----
  if (core.stopped()) {
    const bool requested = core.fault() == control::FaultCause::kStopRequested;
    stopped_by = requested ? "signal" : std::string(control::to_string(core.fault()));
    exit_code = requested ? 0 : 3;
  }
  sd.stopping(stopped_by);
  const std::int64_t stop_begin = rt::monotonic_ns();
  std::uint64_t stop_cycles = 0;  // SYNC and RPDOs with torque 0 until the drives are disabled
  if (master.phase() != canopen::MasterPhase::kIdle && !master.stopped()) {
    node.begin_stop(stop_begin);
    // Bounded: each drive state has its state-step timeout inside the master (then kFailed),
    // the ramp to rest its time limit.
    for (int k = 0; k < 100000 && !master.stopped() && !master.failed(); ++k) {
      ++stop_cycles;
      timer.finish_cycle();
      zero_torque_cycle();
    }
  }
  const bool stopped_clean = master.stopped();
  live_status.publish_master(master);
  live_status.state.store(web::RunState::kStopped, std::memory_order_relaxed);
  if (!stopped_clean && master.failed() && exit_code != 4) {
    spdlog::error("wtsim-controller: stop: {}", canopen::describe(master.error()));
  }
  writer.stop();
  if (live) live->close();
  if (server && o.http_linger_s > 0.0) {  // the final state stays on the page a while
    const timespec ts{static_cast<time_t>(o.http_linger_s),
                      static_cast<long>((o.http_linger_s - std::floor(o.http_linger_s)) * 1e9)};
    nanosleep(&ts, nullptr);
  }
  if (server) server->stop();
  const bench::ControllerNodeStats& ns = node.stats();
  const can::BusStats& bs = socket.stats();
  nlohmann::json j;
  j["program"] = "wtsim-controller";
  j["config"] = o.config;
  j["interface"] = o.interface;
  j["period_s"] = period;
  j["strategy"] = std::string(control::to_string(s.controller.strategy));
  j["multiple"] = s.controller.design.multiple;
  j["cycles"] = ns.cycles;
  j["cycles_requested"] = cycles;
  j["stopped_by"] = stopped_by;
  j["overruns"] = timer.overruns();
  j["feedback_missing"] = ns.feedback_missing;
  j["feedback_late"] = ns.feedback_late;
  j["drive_faulted_cycles"] = ns.drive_faulted_cycles;
  j["drive_limited_cycles"] = ns.drive_limited_cycles;
  j["targets_clamped"] = ns.targets_clamped;
  j["startup_s"] = static_cast<double>(startup_end - startup_begin) * 1e-9;
  j["startup_cycles"] = startup_cycles;
  j["speed_phases"] = master.speed_report();  // the spin-up and the stop (its ramp)
  j["shutdown_mode"] = s.can.speed.ramp_stop ? "ramp" : "coast";
  j["stop_s"] = static_cast<double>(rt::monotonic_ns() - stop_begin) * 1e-9;
  j["stop_cycles"] = stop_cycles;
  j["syncs_sent"] = ns.syncs_sent;
  j["rpdos_sent"] = ns.rpdos_sent;
  j["stopped_clean"] = stopped_clean;
  j["startup_error"] =
      master.failed() ? nlohmann::json(canopen::describe(master.error())) : nlohmann::json(nullptr);
  nlohmann::json nodes = nlohmann::json::array();
  for (std::size_t i = 0; i < master.node_count(); ++i) {
    const canopen::NodeStatus& st = master.status(i);
    nodes.push_back({{"node", st.node_id},
                     {"commanded", master.plan(i).commanded},
                     {"drive_state", st.drive_state ? canopen::to_string(*st.drive_state) : "none"},
                     {"statusword", st.statusword},
                     {"tpdos", st.tpdo_count},
                     {"tpdo_missed", st.tpdo_missed},
                     {"emcy_count", st.emcy_count},
                     {"last_emcy", st.last_emcy.error_code},
                     {"heartbeat_lost", st.heartbeat_lost},
                     {"clamped_targets", st.clamped_targets}});
  }
  j["nodes"] = nodes;
  j["master_phase"] = canopen::to_string(master.phase());
  const control::ProtectionStats& ps = core.protection_stats();
  const bool tripped = core.faulted() && core.fault() != control::FaultCause::kStopRequested;
  j["fault"] = tripped ? nlohmann::json{{"cause", std::string(control::to_string(core.fault()))},
                                        {"at_s", core.fault_time()}}
                       : nlohmann::json(nullptr);
  j["protection"] = {{"feedback_held", ps.feedback_held},
                     {"feedback_invalid", ps.feedback_invalid},
                     {"limited_cycles", ps.limited_cycles},
                     {"faults", ps.faults},
                     {"resets", ps.resets}};
  j["frames_rejected"] = ns.frames_rejected;
  j["send_failures"] = ns.send_failures;
  j["bus"] = {{"sent", bs.sent},
              {"received", bs.received},
              {"send_buffer_full", bs.send_buffer_full},
              {"send_errors", bs.send_errors},
              {"error_frames", bs.error_frames},
              {"bus_off", bs.bus_off},
              {"controller_problems", bs.controller_problems},
              {"rx_overflow_drops", bs.rx_overflow_drops},
              {"down_events", bs.down_events + ns.bus_down}};
  j["wakeup_latency_us"] = apps::histogram_json(wake, 1e6);
  j["sync_to_command_us"] = apps::histogram_json(s2c, 1e6);
  j["cycle_time_us"] = apps::histogram_json(compute, 1e6);
  // The turbine's DISCON call, inside cycle_time_us (null without one).
  j["turbine_controller_call_us"] =
      timed_control ? apps::histogram_json(controller_call, 1e6) : nlohmann::json(nullptr);
  j["telemetry_dropped"] = writer.telemetry().dropped();
  j["bus_log_dropped"] = writer.frames() ? writer.frames()->dropped() : 0;
  j["log_events_dropped"] = writer.events().dropped();
  j["locked_memory_kib"] = rt::locked_memory_kib();
  j["realtime"] = apps::realtime_json(rts);
  if (server) {
    const web::ServerStats hs = server->stats();
    j["http"] = {{"address", server->url()},
                 {"requests", hs.requests},
                 {"refused_busy", hs.refused_busy},
                 {"not_found", hs.not_found},
                 {"streams_opened", hs.streams_opened},
                 {"streams_dropped", hs.streams_dropped},
                 {"bytes_streamed", hs.bytes_streamed}};
  } else {
    j["http"] = nullptr;
  }
  // The identification window, estimated off the loop as wtsim identify would (the same
  // sim::identify_window as wtsim simulate); the design and the loop's estimates.
  std::optional<ident::Result> identified;
  if (excitation.enabled() && !window.empty()) {
    identified = sim::identify_window(window, s.controller);
  }
  const std::optional<sim::Tuning> tuning =
      sim::tuning_record(core, identified ? &*identified : nullptr);
  j["tuning"] = tuning ? nlohmann::json(*tuning) : nlohmann::json(nullptr);
  if (!o.identify.empty()) {
    const std::filesystem::path dir(o.identify);
    std::filesystem::create_directories(dir);
    const double end = tuning && tuning->window_end_s ? *tuning->window_end_s : excitation.end_s();
    const std::string run = o.config + " on " + o.interface + " (its identification window, " +
                            std::to_string(excitation.start_s) + " to " + std::to_string(end) +
                            " s)";
    if (identified) {
      sim::write_identification(*identified, run, s.controller.tuning.k0_min,
                                (dir / "identification.json").string(),
                                (dir / "identified-bench.yaml").string());
      if (identified->ok()) {
        const ident::Estimate& e = *identified->estimate;
        spdlog::info(
            "wtsim-controller: identified k0 = {}, lambda = {:.4f} [{:.4f}, {:.4f}], "
            "J_s = {:.4f} kg m^2 [{:.4f}, {:.4f}]: {}",
            e.k0, e.lambda, e.lambda_ci.low, e.lambda_ci.high, e.inertia_kgm2, e.inertia_ci.low,
            e.inertia_ci.high, (dir / "identified-bench.yaml").string());
      } else {
        spdlog::error("wtsim-controller: --identify: refused ({}): {}",
                      ident::to_string(identified->refusal), identified->reason);
      }
    } else {
      spdlog::error(
          "wtsim-controller: --identify: the run ended before its identification "
          "window");
    }
    if ((!identified || !identified->ok()) && exit_code == 0) exit_code = 5;
  }
  if (!o.summary_json.empty()) io::write_file_atomically(o.summary_json, j.dump(2) + "\n");
  spdlog::info("wtsim-controller: {} cycles, {} overruns, {} feedback missing, stopped by {}",
               ns.cycles, timer.overruns(), ns.feedback_missing, stopped_by);
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wtsim-controller: the real-time inertia-compensation controller on SocketCAN"};
  Options o;
  apps::add_common_options(app, o, "run time (default: the scenario's duration_s)");
  app.add_option("--telemetry", o.telemetry, "write every cycle's telemetry as CSV");
  app.add_option("--identify", o.identify,
                 "run the scenario's identification block (its excitation added to the "
                 "compensated command) and write the estimate to DIR/identification.json and, "
                 "when determined, the design fragment to DIR/identified-bench.yaml (exit 5 "
                 "when refused)");
  app.add_option("--http", o.http,
                 "serve the operator page (read-only) on HOST:PORT, or PORT on 127.0.0.1");
  app.add_option("--http-history-s", o.http_history_s,
                 "with --http: the seconds the live charts keep (the feed's ring)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 3600.0));
  app.add_option("--http-linger-s", o.http_linger_s,
                 "with --http: keep serving the final state this long after the stop")
      ->check(CLI::Range(0.0, 3600.0));
  app.add_flag("--reset-drive-fault", o.reset_drive_fault,
               "the explicit reset: a drive found in Fault at the start-up gets the fault-reset "
               "edge (controlword bit 7) and is walked on to Operation enabled");
  return apps::run_program("wtsim-controller", app, argc, argv, [&] { return run(o); });
}
