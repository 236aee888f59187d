#include "wtsim/can/socketcan.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace wtsim::can {
namespace {

std::int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

}  // namespace

void throw_can_setup_error(const std::string& what, const std::string& iface, int err) {
  std::string msg = what + " on CAN interface '" + iface + "': " + std::strerror(err) + ". ";
  switch (err) {
    case EAFNOSUPPORT:
    case EPROTONOSUPPORT:
    case ESOCKTNOSUPPORT:
      msg +=
          "This kernel has no SocketCAN support (modules can, can-raw). On a host whose "
          "kernel has them run 'vcan-setup/setup " +
          iface + "'; in a container, on WSL or CI use the VM harness 'vcan-setup/vm-run -- ...'.";
      break;
    case ENODEV:
    case ENXIO:
      msg += "No such interface. Create it with 'vcan-setup/setup " + iface +
             "' (virtual CAN) or bring up the real adapter; 'ip link show' lists interfaces.";
      break;
    case ENETDOWN:
      msg += "The interface is down: 'ip link set " + iface + " up' (or vcan-setup/setup).";
      break;
    case EPERM:
    case EACCES:
      msg += "Permission denied: run with CAP_NET_RAW or as root.";
      break;
    default:
      break;
  }
  throw CanSetupError(msg);
}

SocketCanTransport::SocketCanTransport(const std::string& interface,
                                       const std::vector<std::uint32_t>& ids)
    : iface_(interface) {
  if (interface.empty() || interface.size() >= IFNAMSIZ) {
    throw CanSetupError("CAN interface name '" + interface + "': expected 1 to " +
                        std::to_string(IFNAMSIZ - 1) + " characters");
  }
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) throw_can_setup_error("cannot open a CAN_RAW socket", interface, errno);
  auto fail = [&](const char* what) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw_can_setup_error(what, interface, err);
  };
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, interface.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) fail("cannot find the interface");
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::ioctl(fd_, SIOCGIFFLAGS, &ifr) == 0 && !(ifr.ifr_flags & IFF_UP)) {
    errno = ENETDOWN;
    fail("the interface is not up");
  }
  std::vector<can_filter> filters;
  filters.reserve(ids.size());
  for (std::uint32_t id : ids) filters.push_back({id, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG});
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                   static_cast<socklen_t>(filters.size() * sizeof(can_filter))) < 0) {
    fail("cannot set receive filters");
  }
  const can_err_mask_t err_mask = CAN_ERR_MASK;
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0) {
    fail("cannot subscribe to error frames");
  }
  const int on = 1;
  if (::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) < 0) {
    fail("cannot enable receive timestamps");
  }
  if (::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on) < 0) {
    fail("cannot enable the receive-overflow counter");
  }
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) fail("cannot bind");
}

SocketCanTransport::~SocketCanTransport() {
  if (fd_ >= 0) ::close(fd_);
}

bool SocketCanTransport::interface_up() const {
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, iface_.c_str(), IFNAMSIZ - 1);
  return ::ioctl(fd_, SIOCGIFFLAGS, &ifr) == 0 && (ifr.ifr_flags & IFF_UP);
}

SendStatus SocketCanTransport::send(const Frame& f) noexcept {
  can_frame cf{};
  cf.can_id = f.id & CAN_SFF_MASK;
  cf.can_dlc = f.len;
  std::memcpy(cf.data, f.data, f.len);
  while (true) {
    const ssize_t n = ::write(fd_, &cf, sizeof cf);
    if (n == static_cast<ssize_t>(sizeof cf)) {
      ++stats_.sent;
      return SendStatus::kOk;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == ENOBUFS || errno == EAGAIN)) {
      ++stats_.send_buffer_full;  // dropped: the cycle never blocks on a full queue
      return SendStatus::kBufferFull;
    }
    if (n < 0 && (errno == ENETDOWN || errno == ENXIO || errno == ENODEV)) {
      ++stats_.down_events;
      return SendStatus::kDown;
    }
    ++stats_.send_errors;  // short write or anything else
    return SendStatus::kError;
  }
}

RecvStatus SocketCanTransport::receive(Frame& f, std::int64_t deadline_ns,
                                       std::int64_t& rx_time_ns) noexcept {
  while (true) {
    can_frame cf{};
    iovec iov{&cf, sizeof cf};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) {
        const std::int64_t left = deadline_ns - now_ns();
        if (left <= 0) return RecvStatus::kTimeout;
        pollfd p{fd_, POLLIN, 0};
        const timespec ts{static_cast<time_t>(left / 1000000000),
                          static_cast<long>(left % 1000000000)};
        const int r = ::ppoll(&p, 1, &ts, nullptr);
        if (r < 0 && errno != EINTR) {
          ++stats_.send_errors;
          return RecvStatus::kError;
        }
        if (r > 0 && (p.revents & (POLLERR | POLLHUP | POLLNVAL))) {
          ++stats_.down_events;
          return RecvStatus::kDown;
        }
        continue;
      }
      if (errno == ENETDOWN || errno == ENXIO || errno == ENODEV) {
        ++stats_.down_events;
        return RecvStatus::kDown;
      }
      return RecvStatus::kError;
    }
    rx_time_ns = 0;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMPNS) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        rx_time_ns = static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
      } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
        std::uint32_t drops = 0;
        std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
        stats_.rx_overflow_drops = drops;
        last_overflow_ = drops;
      }
    }
    if (n != static_cast<ssize_t>(sizeof cf)) {  // short read: not a whole frame
      ++stats_.rejected;
      continue;
    }
    if (cf.can_id & CAN_ERR_FLAG) {
      ++stats_.error_frames;
      if (cf.can_id & CAN_ERR_BUSOFF) ++stats_.bus_off;
      if (cf.can_id & CAN_ERR_CRTL) ++stats_.controller_problems;
      continue;
    }
    if ((cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) || cf.can_dlc > 8) {
      ++stats_.rejected;
      continue;
    }
    f.id = cf.can_id & CAN_SFF_MASK;
    f.len = cf.can_dlc;
    std::memcpy(f.data, cf.data, 8);
    ++stats_.received;
    return RecvStatus::kMessage;
  }
}

}  // namespace wtsim::can
