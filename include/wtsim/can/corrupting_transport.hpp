#pragma once
// Fault injection on the bus: a Transport that corrupts a seeded fraction of the frames it sends,
// the way a misconfigured or failing node does. A corrupted frame is sent in place of the good
// one, in one of three forms, chosen at random:
//   - truncated: its data length one byte short;
//   - foreign: the same bytes under an identifier nobody in this conversation uses (0x7FE);
//   - repeated: the previous frame sent again (a stale counter).
// The receiver must reject every one (the codec: length or identifier; the node: the counter)
// and count it, never act on it. Real-time safe.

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
    if (fraction_ > 0.0 && model::uniform01(rng_) < fraction_) {
      ++corrupted_;
      switch (rng_() % 3) {
        case 0:
          out.len = f.len > 0 ? static_cast<std::uint8_t>(f.len - 1) : 1;
          break;
        case 1:
          out.id = kForeignId;
          break;
        default:
          if (have_previous_)
            out = previous_;
          else
            out.len = f.len > 0 ? static_cast<std::uint8_t>(f.len - 1) : 1;
          break;
      }
    }
    previous_ = f;
    have_previous_ = true;
    return inner_.send(out);
  }
  RecvStatus receive(Frame& f, std::int64_t deadline_ns,
                     std::int64_t& rx_time_ns) noexcept override {
    return inner_.receive(f, deadline_ns, rx_time_ns);
  }
  BusStats& stats() noexcept override { return inner_.stats(); }
  std::uint64_t corrupted() const noexcept { return corrupted_; }

 private:
  Transport& inner_;
  double fraction_;
  std::mt19937_64 rng_;
  Frame previous_;
  bool have_previous_ = false;
  std::uint64_t corrupted_ = 0;
};

}  // namespace wtsim::can
