#pragma once
// The offline harness's bus: two endpoints joined by bounded queues, one per direction. An
// honest, separate transport (no kernel, no SocketCAN): a frame or message sent by one endpoint
// is at once receivable by the other. receive() never waits (virtual time does not pass while
// waiting): it returns kTimeout when nothing is queued. Real-time safe.
//

#include <array>
#include <cstddef>

#include "wtsim/can/transport.hpp"

namespace wtsim::can {

template <typename T>
class BoundedQueue {
 public:
  static constexpr std::size_t kCapacity = 64;
  bool push(const T& v) noexcept {
    if (size_ == kCapacity) return false;
    items_[(head_ + size_) % kCapacity] = v;
    ++size_;
    return true;
  }
  bool pop(T& v) noexcept {
    if (size_ == 0) return false;
    v = items_[head_];
    head_ = (head_ + 1) % kCapacity;
    --size_;
    return true;
  }

 private:
  std::array<T, kCapacity> items_{};
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

// One side of an in-process bus carrying T (Frame or Message).
template <typename T>
class InProcessSide {
 public:
  InProcessSide(BoundedQueue<T>& in, BoundedQueue<T>& out) : in_(in), out_(out) {}
  SendStatus push(const T& v) noexcept {
    if (!out_.push(v)) {
      ++stats_.send_buffer_full;
      return SendStatus::kBufferFull;
    }
    ++stats_.sent;
    return SendStatus::kOk;
  }
  RecvStatus take(T& v) noexcept {
    if (!in_.pop(v)) return RecvStatus::kTimeout;
    ++stats_.received;
    return RecvStatus::kMessage;
  }
  BusStats stats_;

 private:
  BoundedQueue<T>& in_;
  BoundedQueue<T>& out_;
};

class InProcessFrameEndpoint final : public Transport {
 public:
  InProcessFrameEndpoint(BoundedQueue<Frame>& in, BoundedQueue<Frame>& out) : side_(in, out) {}
  SendStatus send(const Frame& f) noexcept override { return side_.push(f); }
  RecvStatus receive(Frame& f, std::int64_t, std::int64_t& rx) noexcept override {
    rx = 0;
    return side_.take(f);
  }
  BusStats& stats() noexcept override { return side_.stats_; }

 private:
  InProcessSide<Frame> side_;
};

template <typename T, typename EndpointT>
class InProcessBusOf {
 public:
  EndpointT& controller() { return controller_; }
  EndpointT& drive() { return drive_; }

 private:
  BoundedQueue<T> to_controller_, to_drive_;
  EndpointT controller_{to_controller_, to_drive_};
  EndpointT drive_{to_drive_, to_controller_};
};

using InProcessFrameBus = InProcessBusOf<Frame, InProcessFrameEndpoint>;

}  // namespace wtsim::can
