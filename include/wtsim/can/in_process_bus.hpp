#pragma once
// The offline harness's bus: two bounded queues (controller -> drive, drive -> controller)
// carrying messages with a delivery time. An honest, separate transport: no kernel, no
// SocketCAN. Real-time safe (fixed capacity, no allocation).

#include <array>
#include <cstddef>
#include <optional>
#include <variant>

#include "wtsim/can/messages.hpp"

namespace wtsim::can {

using Message = std::variant<SyncMsg, CommandMsg, FeedbackMsg>;

class InProcessBus {
 public:
  enum class Direction { kToDrive, kToController };
  static constexpr std::size_t kCapacity = 32;

  // False (message dropped, counted) when that direction's queue is full.
  bool send(Direction d, const Message& m, double deliver_at_s) noexcept {
    Queue& q = queues_[static_cast<std::size_t>(d)];
    if (q.size == kCapacity) {
      ++q.dropped;
      return false;
    }
    q.items[(q.head + q.size) % kCapacity] = {m, deliver_at_s};
    ++q.size;
    return true;
  }
  // The oldest message due by now_s, in send order.
  std::optional<Message> receive(Direction d, double now_s) noexcept {
    Queue& q = queues_[static_cast<std::size_t>(d)];
    if (q.size == 0 || q.items[q.head].at > now_s) return std::nullopt;
    const Message m = q.items[q.head].m;
    q.head = (q.head + 1) % kCapacity;
    --q.size;
    return m;
  }
  std::size_t dropped(Direction d) const noexcept {
    return queues_[static_cast<std::size_t>(d)].dropped;
  }

 private:
  struct Item {
    Message m;
    double at;
  };
  struct Queue {
    std::array<Item, kCapacity> items{};
    std::size_t head = 0;
    std::size_t size = 0;
    std::size_t dropped = 0;
  };
  std::array<Queue, 2> queues_{};
};

}  // namespace wtsim::can
