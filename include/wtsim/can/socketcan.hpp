#pragma once
// SocketCAN (AF_CAN, CAN_RAW) transport. Opening (setup, throws CanSetupError with what to do)
// binds to an interface by name, installs receive filters for exactly the IDs in use, subscribes
// to error frames, asks for kernel receive timestamps and the receive-overflow counter, and sets
// the socket non-blocking. send()/receive() are real-time safe: they never block beyond the
// deadline, and every failure is a status and a counter.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "wtsim/can/transport.hpp"

namespace wtsim::can {

class CanSetupError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class SocketCanTransport final : public Transport {
 public:
  SocketCanTransport(const std::string& interface, const std::vector<std::uint32_t>& ids);
  ~SocketCanTransport() override;
  SocketCanTransport(const SocketCanTransport&) = delete;
  SocketCanTransport& operator=(const SocketCanTransport&) = delete;

  SendStatus send(const Frame& f) noexcept override;
  RecvStatus receive(Frame& f, std::int64_t deadline_ns,
                     std::int64_t& rx_time_ns) noexcept override;
  BusStats& stats() noexcept override { return stats_; }
  const std::string& interface() const { return iface_; }
  // Whether the interface is up now (SIOCGIFFLAGS). Not for the cyclic path.
  bool interface_up() const;

 private:
  std::string iface_;
  int fd_ = -1;
  std::uint32_t last_overflow_ = 0;
  BusStats stats_;
};

// Raises CanSetupError explaining a socket/bind errno in words a user can act on.
[[noreturn]] void throw_can_setup_error(const std::string& what, const std::string& iface, int err);

}  // namespace wtsim::can
