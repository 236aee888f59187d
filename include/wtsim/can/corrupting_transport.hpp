#pragma once
// Fault injection on the bus: a Transport that corrupts a seeded fraction of the frames it sends,
// the way a misconfigured or failing node does. A corrupted frame is sent in place of the good
// one, in one of three forms, chosen at random:
//   - truncated: its data length one byte short (a misconfigured PDO);
//   - foreign: the same bytes under an identifier nobody in this conversation uses (0x7FE);
//   - destroyed: a bit error that the CRC catches: the frame never arrives (not sent).
// The receiver must reject every one it gets (the CANopen master: a PDO of the wrong length, an
// identifier none of its nodes use) and count it, never act on it. Injection can be held off
// (set_active(false)) while a start-up's SDO transfers run. Real-time safe.

#include <cstdint>
#include <random>

#include "wtsim/can/transport.hpp"
#include "wtsim/model/random.hpp"

namespace wtsim::can {

inline constexpr std::uint32_t kForeignId = 0x7FE;

class CorruptingTransport final : public Transport {
 public:
  // seed: the scenario's fault seed, mixed so that this stream differs from the emulator's.
  CorruptingTransport(Transport& inner, double fraction, std::uint64_t seed)
      : inner_(inner), fraction_(fraction), rng_(seed ^ 0x9E3779B97F4A7C15ULL) {}

  SendStatus send(const Frame& f) noexcept override {
    Frame out = f;
    if (active_ && fraction_ > 0.0 && model::uniform01(rng_) < fraction_) {
      ++corrupted_;
      switch (rng_() % 3) {
        case 0:
          out.len = f.len > 0 ? static_cast<std::uint8_t>(f.len - 1) : 1;
          break;
        case 1:
          out.id = kForeignId;
          break;
        default:
          return SendStatus::kOk;  // destroyed on the wire: the sender saw it go
      }
    }
    return inner_.send(out);
  }
  RecvStatus receive(Frame& f, std::int64_t deadline_ns,
                     std::int64_t& rx_time_ns) noexcept override {
    return inner_.receive(f, deadline_ns, rx_time_ns);
  }
  BusStats& stats() noexcept override { return inner_.stats(); }
  std::uint64_t corrupted() const noexcept { return corrupted_; }
  void set_active(bool on) noexcept { active_ = on; }

 private:
  Transport& inner_;
  double fraction_;
  std::mt19937_64 rng_;
  bool active_ = true;
  std::uint64_t corrupted_ = 0;
};

}  // namespace wtsim::can
