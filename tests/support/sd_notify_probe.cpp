// wtsim-controller's systemd wiring without its CAN loop, for tests/e2e/sd_notify_test.py: the
// same apps::SdSupervisor driven by the same BackgroundWriter tick, fed by a stand-in loop that
// stores its cycle count as the controller's loop does, and that the test can stall and resume
// (a hung loop whose process and writer thread live on). Commands on stdin, one a line:
//   stall    the loop stops counting (its thread keeps running)
//   resume   it counts again
//   ticks    prints "ticks N": how many times the writer thread has run the supervisor
//   stop     the clean stop: STOPPING=1, the writer joined, exit 0
#include <atomic>
#include <chrono>
#include <cstdint>
#include <iostream>
#include <string>
#include <thread>

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include "rt_support.hpp"
#include "sd_supervisor.hpp"

int main() {
  using namespace std::chrono_literals;
  // stdout carries the replies alone: the supervisor's log lines (from the writer thread) go to
  // stderr, so that they cannot land inside a "ticks N" line.
  spdlog::set_default_logger(spdlog::stderr_logger_mt("probe"));
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<std::uint64_t> ticks{0};
  std::atomic<bool> stalled{false};
  std::atomic<bool> quit{false};
  wtsim::apps::SdSupervisor sd(cycles);
  wtsim::apps::BackgroundWriter writer("", "", "probe", 64);
  writer.on_tick([&] {
    sd.tick();
    ticks.fetch_add(1);
  });
  writer.start();
  std::thread loop([&] {
    std::uint64_t cycle = 0;
    while (!quit.load()) {
      if (!stalled.load()) cycles.store(++cycle, std::memory_order_relaxed);
      std::this_thread::sleep_for(10ms);
    }
  });
  std::string line;
  while (std::getline(std::cin, line)) {
    if (line == "stall") {
      stalled = true;
    } else if (line == "resume") {
      stalled = false;
    } else if (line == "ticks") {
      std::cout << "ticks " << ticks.load() << std::endl;
    } else if (line == "stop") {
      break;
    }
  }
  quit = true;
  loop.join();
  sd.stopping("stop requested");
  writer.stop();
  std::cout << "stopped" << std::endl;
  return 0;
}
