#pragma once
// What wtsim-controller and wtsim-emulator share around their cyclic threads: stop signals, a
// transport decorator that copies every frame into a ring for the bus log, and the
// normal-priority writer thread that turns rings into files and log lines (CSV telemetry,
// candump log, spdlog). The cyclic thread only ever try_push()es.

#include <pthread.h>
#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "wtsim/can/transport.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/control/controller_core.hpp"
#include "wtsim/control/telemetry.hpp"
#include "wtsim/dsp/histogram.hpp"
#include "wtsim/model/turbine_controller.hpp"
#include "wtsim/rt/realtime.hpp"
#include "wtsim/rt/spsc_ring.hpp"

namespace wtsim::apps {

// Keeps what mlockall locks small: one malloc arena for all threads (a per-thread arena reserves
// 64 MiB, all of it locked under MCL_FUTURE). Call first thing.
void limit_locked_memory();

// Set by SIGINT/SIGTERM (install_stop_signals, which also ignores SIGPIPE: a reader of the
// telemetry or bus log that goes away makes a write fail, not the program die).
extern std::atomic<bool> g_stop;
void install_stop_signals();

struct LoggedFrame {
  std::int64_t realtime_ns = 0;
  can::Frame frame;
};

class LoggingTransport final : public can::Transport {
 public:
  LoggingTransport(can::Transport& inner, rt::SpscRing<LoggedFrame>* ring)
      : inner_(inner), ring_(ring) {}
  can::SendStatus send(const can::Frame& f) noexcept override;
  can::RecvStatus receive(can::Frame& f, std::int64_t deadline_ns,
                          std::int64_t& rx) noexcept override;
  can::BusStats& stats() noexcept override { return inner_.stats(); }

 private:
  can::Transport& inner_;
  rt::SpscRing<LoggedFrame>* ring_;
};

// A log line the cyclic thread wants written: formatted later, by the writer.
struct LogEvent {
  enum Kind : std::uint8_t {
    kOverrun,
    kFeedbackMissing,
    kBusDown,
    kSendFailure,
    kDriveFault,
    kWatchdog,
    kTrip,
    kCanopen,  // a CANopen master event: node, code (the MasterEventKind), value (EMCY code)
    kNote
  };
  Kind kind = kNote;
  std::uint64_t cycle = 0;
  double value = 0.0;
  std::uint8_t node = 0;
  std::uint8_t code = 0;
};

struct RtRecord {
  control::ControlRecord rec;
  double wakeup_latency_us = 0.0;
  double sync_to_command_us = 0.0;
  double compute_us = 0.0;
  double controller_call_us = -1.0;  // the turbine's DISCON call (TimedController); < 0: none
  bool feedback_ok = false;
};

// The turbine's external controller (a DISCON library), its per-cycle call timed on the
// monotonic clock: the harness's, so that the core stays free of clocks. Real-time safe (two
// clock reads around the call).
class TimedController final : public model::TurbineController {
 public:
  explicit TimedController(model::TurbineController& inner) : inner_(inner) {}
  bool start(const model::ControllerInputs& in, model::ControllerDemands& out) override {
    return inner_.start(in, out);
  }
  bool step(const model::ControllerInputs& in, model::ControllerDemands& out) noexcept override {
    const std::int64_t from = rt::monotonic_ns();
    const bool ok = inner_.step(in, out);
    last_ns_ = rt::monotonic_ns() - from;
    ++calls_;
    return ok;
  }
  std::string_view message() const noexcept override { return inner_.message(); }
  std::string_view name() const noexcept override { return inner_.name(); }
  bool restartable() const noexcept override { return inner_.restartable(); }
  // The last step()'s duration, and how many there were.
  std::int64_t last_ns() const noexcept { return last_ns_; }
  std::uint64_t calls() const noexcept { return calls_; }

 private:
  model::TurbineController& inner_;
  std::int64_t last_ns_ = 0;
  std::uint64_t calls_ = 0;
};

class BackgroundWriter {
 public:
  // Files are opened here (setup); empty paths mean "not wanted".
  BackgroundWriter(const std::string& telemetry_path, const std::string& bus_log_path,
                   const std::string& interface, std::size_t ring_capacity);
  ~BackgroundWriter();
  // Called on the writer thread after every drain (about every 50 ms), e.g. the systemd
  // notifications; set before start().
  void on_tick(std::function<void()> f) { tick_ = std::move(f); }
  // Called on the writer thread with every record drained from the ring, in order (a record the
  // ring dropped is missing); set before start().
  void on_record(std::function<void(const RtRecord&)> f) { record_ = std::move(f); }
  void start();
  // Drains every ring, flushes and closes the files.
  void stop();
  rt::SpscRing<RtRecord>& telemetry() { return telemetry_; }
  rt::SpscRing<LoggedFrame>* frames() { return bus_log_ ? &frames_ : nullptr; }
  rt::SpscRing<LogEvent>& events() { return events_; }

 private:
  void drain();
  void run();
  std::FILE* telemetry_file_ = nullptr;
  std::FILE* bus_log_ = nullptr;
  std::string iface_;
  rt::SpscRing<RtRecord> telemetry_;
  rt::SpscRing<LoggedFrame> frames_;
  rt::SpscRing<LogEvent> events_;
  std::function<void()> tick_;
  std::function<void(const RtRecord&)> record_;
  std::atomic<bool> running_{false};
  pthread_t thread_{};
  bool started_ = false;
};

// The options both programs take.
struct CommonOptions {
  std::string config;
  std::vector<std::string> sets;
  std::string interface = "vcan0";
  double duration_s = 0.0;
  std::string summary_json;
  std::string bus_log;
  bool best_effort = false;
};
void add_common_options(CLI::App& app, CommonOptions& o, const char* duration_help);
// Parses, runs body, maps errors: a parse error to CLI11's exit code, any other exception to
// "NAME: error: ..." and exit 2.
int run_program(const char* name, CLI::App& app, int argc, char** argv,
                const std::function<int()>& body);

// enter_realtime with the scenario's priority and CPU; warns when best effort.
rt::RtStatus enter_realtime_for(int priority, int cpu, bool best_effort);
nlohmann::json realtime_json(const rt::RtStatus& s);

// {"p50": .., "p99": .., "max": .., "mean": .., "count": ..} of a histogram, scaled.
nlohmann::json histogram_json(const dsp::Histogram& h, double scale);

}  // namespace wtsim::apps
