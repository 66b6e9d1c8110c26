#include "can/socketcan_bus.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>

namespace flexarm::can {
namespace {

std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

const char* kNoSocketCan =
    "SocketCAN is not available: socket(AF_CAN, SOCK_RAW, CAN_RAW) failed with EAFNOSUPPORT (this kernel "
    "has no CAN support; use the udp_multicast bus)";

}  // namespace

bool socketcan_available(std::string& reason) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int err = errno;
    char buf[320];
    if (err == EAFNOSUPPORT) {
      std::snprintf(buf, sizeof buf, "%s", kNoSocketCan);
    } else {
      std::snprintf(buf, sizeof buf, "SocketCAN is not available: socket(AF_CAN, SOCK_RAW, CAN_RAW): %s (errno %d)",
                    std::strerror(err), err);
    }
    reason = buf;
    return false;
  }
  ::close(fd);
  reason.clear();
  return true;
}

SocketCanBus::~SocketCanBus() { close(); }

void SocketCanBus::set_error(const char* what, int err) {
  if (err == EAFNOSUPPORT) {
    std::snprintf(last_error_, sizeof last_error_, "%s", kNoSocketCan);
  } else if (err != 0) {
    std::snprintf(last_error_, sizeof last_error_, "%s: %s (errno %d)", what, std::strerror(err), err);
  } else {
    std::snprintf(last_error_, sizeof last_error_, "%s", what);
  }
}

void SocketCanBus::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool SocketCanBus::open(const SocketCanConfig& cfg, std::string& error) {
  close();
  stats_ = {};
  counters_ = {};
  auto fail = [&](const char* what, int err) {
    set_error(what, err);
    error = last_error_;
    close();
    return false;
  };
  if (cfg.interface.empty() || cfg.interface.size() >= IFNAMSIZ) return fail("socketcan: bad interface name", 0);
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) return fail("socketcan: socket(AF_CAN, SOCK_RAW, CAN_RAW)", errno);
  fd_frames_ = cfg.fd;
  const int on = cfg.fd ? 1 : 0;
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) != 0)
    return fail("socketcan: CAN_RAW_FD_FRAMES", errno);
  const int own = cfg.receive_own ? 1 : 0;
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own) != 0)
    return fail("socketcan: CAN_RAW_RECV_OWN_MSGS", errno);
  const unsigned index = if_nametoindex(cfg.interface.c_str());
  if (index == 0) return fail("socketcan: no such interface (e.g. `ip link add dev vcan0 type vcan`)", errno);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) return fail("socketcan: bind", errno);
  last_error_[0] = '\0';
  return true;
}

bool SocketCanBus::send(const CanFrame& frame) {
  if (fd_ < 0) {
    set_error("socketcan: send on a closed bus", 0);
    ++stats_.send_errors;
    return false;
  }
  canfd_frame out{};
  out.can_id = frame.extended ? ((frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (frame.id & CAN_SFF_MASK);
  std::size_t size = CAN_MTU;
  if (frame.fd) {
    if (!fd_frames_ || !is_valid_fd_length(frame.len)) {
      set_error("socketcan: CAN FD frame on a bus opened without fd, or invalid FD length", 0);
      ++stats_.send_errors;
      return false;
    }
    out.flags = static_cast<std::uint8_t>((frame.brs ? CANFD_BRS : 0) | (frame.esi ? CANFD_ESI : 0));
    size = CANFD_MTU;
  } else if (frame.len > kClassicMaxLen) {
    set_error("socketcan: classical frame longer than 8 bytes", 0);
    ++stats_.send_errors;
    return false;
  }
  out.len = frame.len;
  std::memcpy(out.data, frame.data, frame.len);
  ssize_t n;
  do {
    n = ::write(fd_, &out, size);
  } while (n < 0 && errno == EINTR);
  if (n != static_cast<ssize_t>(size)) {
    set_error("socketcan: write", n < 0 ? errno : 0);
    ++stats_.send_errors;
    return false;
  }
  ++stats_.frames_sent;
  return true;
}

RecvStatus SocketCanBus::recv(CanFrame& frame, std::int64_t timeout_us) {
  if (fd_ < 0) {
    set_error("socketcan: recv on a closed bus", 0);
    ++stats_.recv_errors;
    return RecvStatus::kError;
  }
  const std::int64_t deadline = timeout_us >= 0 ? monotonic_ns() + timeout_us * 1000 : 0;
  for (;;) {
    canfd_frame in{};
    const ssize_t n = ::recv(fd_, &in, sizeof in, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) {
        set_error("socketcan: recv", errno);
        ++stats_.recv_errors;
        return RecvStatus::kError;
      }
      pollfd pfd{fd_, POLLIN, 0};
      timespec wait{};
      const timespec* wait_p = nullptr;
      if (timeout_us >= 0) {
        const std::int64_t left = deadline - monotonic_ns();
        if (left <= 0) return RecvStatus::kTimeout;
        wait.tv_sec = static_cast<time_t>(left / 1'000'000'000);
        wait.tv_nsec = static_cast<long>(left % 1'000'000'000);
        wait_p = &wait;
      }
      const int pr = ::ppoll(&pfd, 1, wait_p, nullptr);
      if (pr < 0 && errno != EINTR) {
        set_error("socketcan: ppoll", errno);
        ++stats_.recv_errors;
        return RecvStatus::kError;
      }
      if (pr == 0) return RecvStatus::kTimeout;
      continue;
    }
    if (n != static_cast<ssize_t>(CAN_MTU) && n != static_cast<ssize_t>(CANFD_MTU)) {
      ++counters_.bad_size;
      ++stats_.rejected;
      continue;
    }
    if ((in.can_id & CAN_ERR_FLAG) != 0) {
      ++counters_.error_frames;
      ++stats_.rejected;
      continue;
    }
    if ((in.can_id & CAN_RTR_FLAG) != 0) {
      ++counters_.remote_frames;
      ++stats_.rejected;
      continue;
    }
    const bool fd = n == static_cast<ssize_t>(CANFD_MTU);
    if (in.len > (fd ? kFdMaxLen : kClassicMaxLen)) {
      ++counters_.bad_size;
      ++stats_.rejected;
      continue;
    }
    frame.extended = (in.can_id & CAN_EFF_FLAG) != 0;
    frame.id = in.can_id & (frame.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
    frame.fd = fd;
    frame.brs = fd && (in.flags & CANFD_BRS) != 0;
    frame.esi = fd && (in.flags & CANFD_ESI) != 0;
    frame.len = in.len;
    std::memcpy(frame.data, in.data, in.len);
    if (!frame.extended && ignored_.contains(frame.id)) {
      ++stats_.filtered;
      continue;
    }
    ++stats_.frames_received;
    return RecvStatus::kFrame;
  }
}

}  // namespace flexarm::can
