#include "rt_support.hpp"

#include <malloc.h>
#include <spdlog/spdlog.h>
#include <time.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <stdexcept>

#include "wtsim/canopen/candump.hpp"

namespace wtsim::apps {

std::atomic<bool> g_stop{false};

namespace {
extern "C" void on_stop(int) {
  g_stop.store(true);
}

std::int64_t realtime_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

const char* event_text(LogEvent::Kind k) {
  switch (k) {
    case LogEvent::kOverrun:
      return "overrun: slots skipped";
    case LogEvent::kFeedbackMissing:
      return "feedback missing (speed held), consecutive";
    case LogEvent::kBusDown:
      return "CAN interface down";
    case LogEvent::kSendFailure:
      return "send failed";
    case LogEvent::kDriveFault:
      return "drive reports a fault";
    case LogEvent::kWatchdog:
      return "watchdog tripped: torque ramped to zero";
    case LogEvent::kTrip:
      return "latched, torque ramps to zero";
    case LogEvent::kCanopen:
      return "CANopen";
    case LogEvent::kNote:
      return "note";
  }
  return "?";
}
}  // namespace

void limit_locked_memory() {
  mallopt(M_ARENA_MAX, 1);
}

void install_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  // A telemetry or bus-log reader that goes away (a pipe, a FIFO) must not kill the program
  // before its clean stop: the write fails with EPIPE instead, and the records are lost, not the
  // zero-torque stop and the summary.
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigemptyset(&ign.sa_mask);
  sigaction(SIGPIPE, &ign, nullptr);
}

can::SendStatus LoggingTransport::send(const can::Frame& f) noexcept {
  const can::SendStatus st = inner_.send(f);
  if (ring_ && st == can::SendStatus::kOk) ring_->try_push({realtime_ns(), f});
  return st;
}

can::RecvStatus LoggingTransport::receive(can::Frame& f, std::int64_t deadline_ns,
                                          std::int64_t& rx) noexcept {
  const can::RecvStatus st = inner_.receive(f, deadline_ns, rx);
  if (ring_ && st == can::RecvStatus::kMessage) ring_->try_push({rx ? rx : realtime_ns(), f});
  return st;
}

BackgroundWriter::BackgroundWriter(const std::string& telemetry_path,
                                   const std::string& bus_log_path, const std::string& interface,
                                   std::size_t ring_capacity)
    : iface_(interface), telemetry_(ring_capacity), frames_(ring_capacity * 4), events_(1024) {
  if (!telemetry_path.empty()) {
    telemetry_file_ = std::fopen(telemetry_path.c_str(), "w");
    if (!telemetry_file_) {
      throw std::runtime_error("cannot write telemetry '" + telemetry_path +
                               "': " + std::strerror(errno));
    }
    std::fprintf(telemetry_file_,
                 "%s,wakeup_latency_us,sync_to_command_us,compute_us,feedback_ok\n",
                 control::control_record_csv_header());
  }
  if (!bus_log_path.empty()) {
    bus_log_ = std::fopen(bus_log_path.c_str(), "w");
    if (!bus_log_) {
      throw std::runtime_error("cannot write the bus log '" + bus_log_path +
                               "': " + std::strerror(errno));
    }
  }
}

BackgroundWriter::~BackgroundWriter() {
  stop();
}

void BackgroundWriter::start() {
  running_ = true;
  // A small stack: under mlockall every byte of it stays locked.
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, std::size_t{256} * 1024);
  const int e = pthread_create(
      &thread_, &attr,
      [](void* self) -> void* {
        static_cast<BackgroundWriter*>(self)->run();
        return nullptr;
      },
      this);
  pthread_attr_destroy(&attr);
  if (e != 0)
    throw std::runtime_error(std::string("cannot start the writer thread: ") + std::strerror(e));
  started_ = true;
}

void BackgroundWriter::run() {
  while (running_.load()) {
    drain();
    if (tick_) tick_();
    const timespec ts{0, 50000000};
    nanosleep(&ts, nullptr);
  }
}

void BackgroundWriter::drain() {
  RtRecord r;
  char buf[512];
  bool wrote = false;
  while (telemetry_.try_pop(r)) {
    if (record_) record_(r);
    if (!telemetry_file_) continue;
    int n = control::format_control_record(r.rec, buf, sizeof buf);
    n += std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), ",%.3f,%.3f,%.3f,%d\n",
                       r.wakeup_latency_us, r.sync_to_command_us, r.compute_us,
                       r.feedback_ok ? 1 : 0);
    std::fwrite(buf, 1, static_cast<std::size_t>(n), telemetry_file_);
    wrote = true;
  }
  LoggedFrame lf;
  while (frames_.try_pop(lf)) {
    if (!bus_log_) continue;
    int n = canopen::format_candump_line(buf, sizeof buf - 1, lf.realtime_ns, iface_, lf.frame);
    buf[n++] = '\n';
    std::fwrite(buf, 1, static_cast<std::size_t>(n), bus_log_);
    wrote = true;
  }
  LogEvent e{};
  while (events_.try_pop(e)) {
    if (e.kind == LogEvent::kNote) continue;
    if (e.kind == LogEvent::kCanopen) {
      const auto k = static_cast<canopen::MasterEventKind>(e.code);
      if (k == canopen::MasterEventKind::kEmcy) {
        spdlog::warn("cycle {}: node {}: EMCY 0x{:04X}", e.cycle, e.node,
                     static_cast<unsigned>(e.value));
      } else {
        spdlog::warn("cycle {}: node {}: {}", e.cycle, e.node, canopen::to_string(k));
      }
      continue;
    }
    if (e.kind == LogEvent::kTrip) {
      spdlog::warn("cycle {}: {}: {}", e.cycle, event_text(e.kind),
                   control::to_string(static_cast<control::FaultCause>(e.value)));
      continue;
    }
    spdlog::warn("cycle {}: {} ({})", e.cycle, event_text(e.kind), e.value);
  }
  if (wrote) {
    if (telemetry_file_) std::fflush(telemetry_file_);
    if (bus_log_) std::fflush(bus_log_);
  }
}

void BackgroundWriter::stop() {
  running_ = false;
  if (started_) {
    pthread_join(thread_, nullptr);
    started_ = false;
  }
  drain();
  if (telemetry_file_) {
    std::fclose(telemetry_file_);
    telemetry_file_ = nullptr;
  }
  if (bus_log_) {
    std::fclose(bus_log_);
    bus_log_ = nullptr;
  }
}

void add_common_options(CLI::App& app, CommonOptions& o, const char* duration_help) {
  app.add_option("--config", o.config, "scenario YAML (the same as the offline bench's)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--set", o.sets, "override a scenario key: --set realtime.priority=70");
  app.add_option("--interface", o.interface, "CAN interface")->capture_default_str();
  app.add_option("--duration-s", o.duration_s, duration_help)->check(CLI::PositiveNumber);
  app.add_option("--summary-json", o.summary_json, "write the run summary here (atomically)");
  app.add_option("--bus-log", o.bus_log, "write the bus in candump log format");
  app.add_flag("--best-effort", o.best_effort,
               "run without SCHED_FIFO / mlockall rights (recorded in the summary)");
}

int run_program(const char* name, CLI::App& app, int argc, char** argv,
                const std::function<int()>& body) {
  try {
    app.parse(argc, argv);
    return body();
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", name, e.what());
    return 2;
  }
}

rt::RtStatus enter_realtime_for(int priority, int cpu, bool best_effort) {
  rt::RtRequest req;
  req.priority = priority;
  req.cpu = cpu;
  req.best_effort = best_effort;
  rt::RtStatus st = rt::enter_realtime(req);
  if (st.best_effort) spdlog::warn("{}", st.warning);
  return st;
}

nlohmann::json realtime_json(const rt::RtStatus& s) {
  return {
      {"sched_fifo", s.fifo}, {"priority", s.priority},       {"memory_locked", s.memory_locked},
      {"cpu", s.cpu},         {"best_effort", s.best_effort}, {"warning", s.warning}};
}

nlohmann::json histogram_json(const dsp::Histogram& h, double scale) {
  return {{"p50", h.percentile(0.5) * scale},
          {"p99", h.percentile(0.99) * scale},
          {"max", h.max() * scale},
          {"mean", h.mean() * scale},
          {"count", h.count()}};
}

}  // namespace wtsim::apps
