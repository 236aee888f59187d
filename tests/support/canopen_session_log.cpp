// A whole CANopen session written as a `candump -L` log, for tests/e2e/canopen_session_log_test.py:
// the controller's canopen::Master (nodes from the two shipped drive files, master node 16)
// against two canopen::DriveDevice (config::emulated_device_config(file, 16, 300)) on one shaft,
// over an in-memory bus where every frame reaches every other node, with a virtual clock: the
// drives' power on and boot-up, the master's start-up to kReady, kCycles cycles of 40 ms with a
// nonzero torque target (asked for from the first cycle on: the master must send 0 until the
// drives report Operation enabled), the clean stop, and 300 ms of heartbeats after it. Every
// frame on the bus is logged with the virtual time as its timestamp ("(0.040000) vcan0 080#").
//
//   wtsim_canopen_session_log OUT_LOG DRIVE_FILE GENERATOR_FILE
//
// Prints what the log's reader needs to know, one "key value..." a line: targets_permille,
// inertia_kgm2, period_s, and the cycle numbers where the master became ready and stopped.
// Exits 1 when the master fails or does not get there.
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/config/drive_file.hpp"

namespace {

using wtsim::can::Frame;
using wtsim::canopen::DriveDevice;
using wtsim::canopen::Master;

constexpr std::int64_t kPeriodNs = 40'000'000;
constexpr std::int64_t kPollNs = 10'000'000;       // the nodes' timers run every 10 ms
constexpr double kInertia = 0.72;                  // kg m^2, the Table 1 bench's shaft
constexpr std::int16_t kTargets[2] = {250, -100};  // per thousand: +25 N m, -10 N m
constexpr int kCycles = 50;
constexpr int kMaxStartCycles = 300;
constexpr int kMaxStopCycles = 100;
constexpr std::int64_t kTrailNs = 300'000'000;

class Bus {
 public:
  Bus(std::FILE* log, Master& m, DriveDevice& a, DriveDevice& b)
      : log_(log), master_(m), drive_(a), generator_(b) {}

  // Every queued frame goes on the bus (logged) and to every other node, until all are quiet.
  void exchange(std::int64_t t) {
    for (bool moved = true; moved;) {
      moved = false;
      Frame f;
      while (master_.pop_frame(f)) {
        moved = true;
        log(f, t);
        if (f.id == 0x080) {  // the drives sample the shaft at SYNC
          drive_.set_actual(speed_, drive_.torque_command_nm());
          generator_.set_actual(speed_, generator_.torque_command_nm());
        }
        drive_.on_frame(f, t);
        generator_.on_frame(f, t);
      }
      while (drive_.pop(f)) {
        moved = true;
        log(f, t);
        master_.on_frame(f, t);
        generator_.on_frame(f, t);
      }
      while (generator_.pop(f)) {
        moved = true;
        log(f, t);
        master_.on_frame(f, t);
        drive_.on_frame(f, t);
      }
    }
  }

  void poll(std::int64_t t) {
    drive_.poll(t);
    generator_.poll(t);
    master_.poll(t);
    exchange(t);
  }

  // One 40 ms cycle from now: SYNC, the TPDOs, the RPDOs; the timers every 10 ms; the shaft
  // integrates both drives' torque over the period.
  void cycle() {
    master_.begin_cycle(now_);
    exchange(now_);
    master_.finish_cycle(kTargets, now_);
    exchange(now_);
    for (std::int64_t t = now_; t < now_ + kPeriodNs; t += kPollNs) poll(t);
    speed_ += (drive_.torque_command_nm() + generator_.torque_command_nm()) *
              (static_cast<double>(kPeriodNs) * 1e-9) / kInertia;
    now_ += kPeriodNs;
  }

  std::int64_t now_ = 0;

 private:
  void log(const Frame& f, std::int64_t t) {
    std::fprintf(log_, "(%" PRId64 ".%06" PRId64 ") vcan0 %03X#", t / 1'000'000'000,
                 (t % 1'000'000'000) / 1000, static_cast<unsigned>(f.id));
    for (int i = 0; i < f.len; ++i) std::fprintf(log_, "%02X", f.data[i]);
    std::fputc('\n', log_);
  }

  std::FILE* log_;
  Master& master_;
  DriveDevice& drive_;
  DriveDevice& generator_;
  double speed_ = 0.0;
};

int run(const char* out, const char* drive_file, const char* generator_file) {
  const auto df = wtsim::config::load_drive_file(drive_file);
  const auto gf = wtsim::config::load_drive_file(generator_file);
  wtsim::canopen::MasterConfig mc;
  mc.node_id = 16;
  mc.nodes = {df.plan, gf.plan};
  Master master(mc);
  DriveDevice drive(wtsim::config::emulated_device_config(df, 16, 300));
  DriveDevice generator(wtsim::config::emulated_device_config(gf, 16, 300));

  std::FILE* log = std::fopen(out, "w");
  if (!log) {
    std::cerr << "wtsim_canopen_session_log: cannot write " << out << "\n";
    return 1;
  }
  Bus bus(log, master, drive, generator);
  // Power on: the drives boot (their boot-up goes out before the master listens), the master
  // starts 10 ms later with NMT reset communication.
  drive.power_on(0);
  generator.power_on(0);
  bus.exchange(0);
  bus.now_ = kPollNs;
  master.start(bus.now_);
  bus.exchange(bus.now_);

  int ready_cycle = -1, stopped_cycle = -1, n = 0;
  for (; n < kMaxStartCycles && !master.ready() && !master.failed(); ++n) bus.cycle();
  if (master.ready()) ready_cycle = n;
  for (int k = 0; ready_cycle >= 0 && k < kCycles && !master.failed(); ++k, ++n) bus.cycle();
  if (ready_cycle >= 0 && !master.failed()) {
    master.begin_stop(bus.now_);
    for (int k = 0; k < kMaxStopCycles && !master.stopped() && !master.failed(); ++k, ++n)
      bus.cycle();
    if (master.stopped()) stopped_cycle = n;
  }
  for (std::int64_t end = bus.now_ + kTrailNs; bus.now_ < end; bus.now_ += kPollNs)
    bus.poll(bus.now_);
  const bool written = std::fclose(log) == 0;

  std::cout << "targets_permille " << kTargets[0] << " " << kTargets[1] << "\n"
            << "inertia_kgm2 " << kInertia << "\n"
            << "period_s " << static_cast<double>(kPeriodNs) * 1e-9 << "\n"
            << "ready_cycle " << ready_cycle << "\n"
            << "stopped_cycle " << stopped_cycle << "\n"
            << "cycles " << n << "\n";
  if (master.failed()) {
    std::cerr << "wtsim_canopen_session_log: " << wtsim::canopen::describe(master.error()) << "\n";
    return 1;
  }
  if (ready_cycle < 0 || stopped_cycle < 0) {
    std::cerr << "wtsim_canopen_session_log: the master did not "
              << (ready_cycle < 0 ? "become ready" : "stop") << " (phase "
              << wtsim::canopen::to_string(master.phase()) << ")\n";
    return 1;
  }
  return written ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: wtsim_canopen_session_log OUT_LOG DRIVE_FILE GENERATOR_FILE\n";
    return 2;
  }
  try {
    return run(argv[1], argv[2], argv[3]);
  } catch (const std::exception& e) {
    std::cerr << "wtsim_canopen_session_log: " << e.what() << "\n";
    return 1;
  }
}
