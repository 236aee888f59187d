// A CANopen session over a known plant written as a `candump -L` log, for wtsim identify's
// integration test (tests/integration/identify_cli_test.cpp): the controller's canopen::Master
// (nodes from the two drive files, master node 16) against two canopen::DriveDevice on one shaft,
// over an in-memory bus with a virtual clock, as tests/support/canopen_session_log.cpp, but the
// shaft is a two-tap plant of this program's own: the net command u_k = drive - generator target
// of the RPDO1s sent after SYNC k acts from t_k + (k0 + lambda) T on, so over [t_k, t_{k+1}) the
// shaft (inertia J, no friction) sees u_{k-k0-1} for lambda T, then u_{k-k0}:
//
//   omega_{k+1} = omega_k + (lambda u_{k-k0-1} + (1 - lambda) u_{k-k0}) T / J
//
// and each drive reports (TPDO1 torque actual) its own target of k-k0-1, the torque in effect at
// t_k. The command is random (uniform, +-amplitude N m, a fixed seed) about a speed hold
// (-gain (omega - 10 rad/s)), split as drive = 20 N m + u/2, generator = 20 N m - u/2.
//
//   wtsim_canopen_plant_log OUT_LOG DRIVE_FILE GENERATOR_FILE [CYCLES]
//
// Prints "k0 K", "lambda L", "inertia_kgm2 J", "period_s T", "cycles N". Exits 1 when the master
// fails or does not become ready.
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <exception>
#include <iostream>
#include <random>
#include <string>

#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/config/drive_file.hpp"

namespace {

using wtsim::can::Frame;
using wtsim::canopen::DriveDevice;
using wtsim::canopen::Master;

constexpr std::int64_t kPeriodNs = 40'000'000;
constexpr std::int64_t kPollNs = 10'000'000;
constexpr double kPeriodS = 0.04;
constexpr int kK0 = 3;
constexpr double kLambda = 0.7;
constexpr double kInertia = 0.8;
constexpr double kAmplitudeNm = 10.0;
constexpr double kGain = 2.0;  // N m per rad/s
constexpr double kSpeedRef = 10.0;
constexpr int kMaxStartCycles = 300;
constexpr int kMaxStopCycles = 100;

class Bus {
 public:
  Bus(std::FILE* log, Master& m, DriveDevice& a, DriveDevice& b, std::uint8_t drive_id,
      std::uint8_t gen_id, const wtsim::canopen::DriveUnits& du,
      const wtsim::canopen::DriveUnits& gu)
      : log_(log),
        master_(m),
        drive_(a),
        generator_(b),
        drive_id_(drive_id),
        gen_id_(gen_id),
        du_(du),
        gu_(gu),
        drive_hist_(kK0 + 2, 0.0),
        gen_hist_(kK0 + 2, 0.0) {}

  void exchange(std::int64_t t) {
    for (bool moved = true; moved;) {
      moved = false;
      Frame f;
      while (master_.pop_frame(f)) {
        moved = true;
        log(f, t);
        if (f.id == 0x080) {  // the torque in effect at t_k: the targets of k-k0-1 (u_k is not
                              // in the history yet: [k0] is u_{k-k0-1})
          drive_.set_actual(speed_, drive_hist_[kK0]);
          generator_.set_actual(speed_, gen_hist_[kK0]);
        }
        if (f.id == 0x200u + drive_id_ && f.len >= 4) sent_drive_ = target(f, du_);
        if (f.id == 0x200u + gen_id_ && f.len >= 4) sent_gen_ = target(f, gu_);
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

  void cycle(double u) {
    const double drive_nm = 20.0 + 0.5 * u, gen_nm = 20.0 - 0.5 * u;
    const std::int16_t targets[2] = {du_.torque_permille(drive_nm).value,
                                     gu_.torque_permille(gen_nm).value};
    master_.begin_cycle(now_);
    exchange(now_);
    sent_drive_ = sent_gen_ = 0.0;  // no RPDO: no torque
    master_.finish_cycle(targets, now_);
    exchange(now_);
    // Newest first: [0] is u_k, [k0] u_{k-k0}, [k0+1] u_{k-k0-1}.
    drive_hist_.push_front(sent_drive_);
    drive_hist_.pop_back();
    gen_hist_.push_front(sent_gen_);
    gen_hist_.pop_back();
    for (std::int64_t t = now_; t < now_ + kPeriodNs; t += kPollNs) poll(t);
    const double u_old = drive_hist_[kK0 + 1] - gen_hist_[kK0 + 1];
    const double u_new = drive_hist_[kK0] - gen_hist_[kK0];
    speed_ += (kLambda * u_old + (1.0 - kLambda) * u_new) * kPeriodS / kInertia;
    now_ += kPeriodNs;
  }

  double speed() const { return speed_; }
  std::int64_t now_ = 0;

 private:
  static double target(const Frame& f, const wtsim::canopen::DriveUnits& u) {
    return u.torque_nm(static_cast<std::int16_t>(f.data[2] | (f.data[3] << 8)));
  }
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
  std::uint8_t drive_id_, gen_id_;
  wtsim::canopen::DriveUnits du_, gu_;
  std::deque<double> drive_hist_, gen_hist_;  // the RPDO1 targets sent, newest first
  double sent_drive_ = 0.0, sent_gen_ = 0.0;
  double speed_ = 0.0;
};

int run(const char* out, const char* drive_file, const char* generator_file, int cycles) {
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
    std::cerr << "wtsim_canopen_plant_log: cannot write " << out << "\n";
    return 1;
  }
  Bus bus(log, master, drive, generator, df.plan.node_id, gf.plan.node_id, df.plan.units,
          gf.plan.units);
  drive.power_on(0);
  generator.power_on(0);
  bus.exchange(0);
  bus.now_ = kPollNs;
  master.start(bus.now_);
  bus.exchange(bus.now_);

  std::mt19937_64 rng(20240611);
  auto noise = [&rng] {  // uniform [-1, 1), the same on every standard library
    return static_cast<double>(rng() >> 11) * 0x1p-52 - 1.0;
  };
  int n = 0;
  for (; n < kMaxStartCycles && !master.ready() && !master.failed(); ++n) bus.cycle(0.0);
  const bool ready = master.ready();
  for (int k = 0; ready && k < cycles && !master.failed(); ++k, ++n) {
    bus.cycle(kAmplitudeNm * noise() - kGain * (bus.speed() - kSpeedRef));
  }
  if (ready && !master.failed()) {
    master.begin_stop(bus.now_);
    for (int k = 0; k < kMaxStopCycles && !master.stopped() && !master.failed(); ++k, ++n)
      bus.cycle(0.0);
  }
  const bool written = std::fclose(log) == 0;
  std::cout << "k0 " << kK0 << "\nlambda " << kLambda << "\ninertia_kgm2 " << kInertia
            << "\nperiod_s " << kPeriodS << "\ncycles " << n << "\n";
  if (master.failed()) {
    std::cerr << "wtsim_canopen_plant_log: " << wtsim::canopen::describe(master.error()) << "\n";
    return 1;
  }
  if (!ready) {
    std::cerr << "wtsim_canopen_plant_log: the master did not become ready\n";
    return 1;
  }
  return written ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4 && argc != 5) {
    std::cerr << "usage: wtsim_canopen_plant_log OUT_LOG DRIVE_FILE GENERATOR_FILE [CYCLES]\n";
    return 2;
  }
  try {
    return run(argv[1], argv[2], argv[3], argc == 5 ? std::stoi(argv[4]) : 1500);
  } catch (const std::exception& e) {
    std::cerr << "wtsim_canopen_plant_log: " << e.what() << "\n";
    return 1;
  }
}
