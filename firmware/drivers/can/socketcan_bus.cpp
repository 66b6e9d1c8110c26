#include "drivers/can/socketcan_bus.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace flexarm::can {
namespace {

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

void SocketCanBus::set_error(const char* what, int err) {
  if (err == EAFNOSUPPORT) {
    std::snprintf(last_error_, sizeof last_error_, "%s", kNoSocketCan);
  } else {
    PosixCanBus::set_error(what, err);
  }
}

bool SocketCanBus::open(const SocketCanConfig& cfg, std::string& error) {
  reset();
  counters_ = {};
  if (cfg.interface.empty() || cfg.interface.size() >= IFNAMSIZ) return fail_open("bad interface name", 0, error);
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) return fail_open("socket(AF_CAN, SOCK_RAW, CAN_RAW)", errno, error);
  fd_frames_ = cfg.fd;
  const int on = cfg.fd ? 1 : 0;
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) != 0)
    return fail_open("CAN_RAW_FD_FRAMES", errno, error);
  const int own = cfg.receive_own ? 1 : 0;
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own) != 0)
    return fail_open("CAN_RAW_RECV_OWN_MSGS", errno, error);
  const unsigned index = if_nametoindex(cfg.interface.c_str());
  if (index == 0) return fail_open("no such interface (e.g. `ip link add dev vcan0 type vcan`)", errno, error);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) return fail_open("bind", errno, error);
  last_error_[0] = '\0';
  return true;
}

bool SocketCanBus::send(const CanFrame& frame) {
  if (!check_open_for_send()) return false;
  canfd_frame out{};
  out.can_id = frame.extended ? ((frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (frame.id & CAN_SFF_MASK);
  std::size_t size = CAN_MTU;
  if (frame.fd) {
    if (!fd_frames_ || !is_valid_fd_length(frame.len))
      return send_failed("CAN FD frame on a bus opened without fd, or invalid FD length", 0);
    out.flags = static_cast<std::uint8_t>((frame.brs ? CANFD_BRS : 0) | (frame.esi ? CANFD_ESI : 0));
    size = CANFD_MTU;
  } else if (frame.len > kClassicMaxLen) {
    return send_failed("classical frame longer than 8 bytes", 0);
  }
  out.len = frame.len;
  std::memcpy(out.data, frame.data, frame.len);
  ssize_t n;
  do {
    n = ::write(fd_, &out, size);
  } while (n < 0 && errno == EINTR);
  if (n != static_cast<ssize_t>(size)) return send_failed("write", n < 0 ? errno : 0);
  count_sent();
  return true;
}

PosixCanBus::ReadResult SocketCanBus::read_frame(CanFrame& frame) {
  canfd_frame in{};
  const ssize_t n = ::recv(fd_, &in, sizeof in, MSG_DONTWAIT);
  if (n < 0) {
    if (errno == EINTR) return ReadResult::kRetry;
    return errno == EAGAIN || errno == EWOULDBLOCK ? ReadResult::kWouldBlock : ReadResult::kError;
  }
  if (n != static_cast<ssize_t>(CAN_MTU) && n != static_cast<ssize_t>(CANFD_MTU)) {
    ++counters_.bad_size;
    return ReadResult::kRejected;
  }
  if ((in.can_id & CAN_ERR_FLAG) != 0) {
    ++counters_.error_frames;
    return ReadResult::kRejected;
  }
  if ((in.can_id & CAN_RTR_FLAG) != 0) {
    ++counters_.remote_frames;
    return ReadResult::kRejected;
  }
  const bool fd = n == static_cast<ssize_t>(CANFD_MTU);
  if (in.len > (fd ? kFdMaxLen : kClassicMaxLen)) {
    ++counters_.bad_size;
    return ReadResult::kRejected;
  }
  frame.extended = (in.can_id & CAN_EFF_FLAG) != 0;
  frame.id = in.can_id & (frame.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  frame.fd = fd;
  frame.brs = fd && (in.flags & CANFD_BRS) != 0;
  frame.esi = fd && (in.flags & CANFD_ESI) != 0;
  frame.len = in.len;
  std::memcpy(frame.data, in.data, in.len);
  return ReadResult::kFrame;
}

}  // namespace flexarm::can
