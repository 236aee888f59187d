#pragma once
// A wait-free single-producer / single-consumer ring: storage allocated once at construction;
// try_push (producer, the real-time thread) and try_pop (consumer) never block or allocate.

#include <atomic>
#include <cstddef>
#include <memory>
#include <new>

namespace wtsim::rt {

template <typename T>
class SpscRing {
 public:
  // capacity is rounded up to a power of two.
  explicit SpscRing(std::size_t capacity) {
    std::size_t c = 2;
    while (c < capacity) c *= 2;
    mask_ = c - 1;
    items_ = std::make_unique<T[]>(c);
  }
  bool try_push(const T& v) noexcept {
    const std::size_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_.load(std::memory_order_acquire) > mask_) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    items_[h & mask_] = v;
    head_.store(h + 1, std::memory_order_release);
    return true;
  }
  bool try_pop(T& v) noexcept {
    const std::size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return false;
    v = items_[t & mask_];
    tail_.store(t + 1, std::memory_order_release);
    return true;
  }
  std::size_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  std::size_t capacity() const noexcept { return mask_ + 1; }

 private:
  std::unique_ptr<T[]> items_;
  std::size_t mask_ = 0;
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
  alignas(64) std::atomic<std::size_t> dropped_{0};
};

}  // namespace wtsim::rt
