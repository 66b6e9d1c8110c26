#include "drivers/can/posix_can_bus.hpp"

#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>

namespace flexarm::can {

PosixCanBus::~PosixCanBus() { close(); }

void PosixCanBus::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void PosixCanBus::reset() {
  close();
  stats_ = {};
}

void PosixCanBus::set_error(const char* what, int err) {
  if (err != 0) {
    std::snprintf(last_error_, sizeof last_error_, "%s: %s: %s (errno %d)", name_, what, std::strerror(err), err);
  } else {
    std::snprintf(last_error_, sizeof last_error_, "%s: %s", name_, what);
  }
}

bool PosixCanBus::fail_open(const char* what, int err, std::string& error) {
  set_error(what, err);
  error = last_error_;
  close();
  return false;
}

bool PosixCanBus::send_failed(const char* what, int err) {
  set_error(what, err);
  ++stats_.send_errors;
  return false;
}

bool PosixCanBus::check_open_for_send() { return fd_ >= 0 || send_failed("send on a closed bus", 0); }

RecvStatus PosixCanBus::recv_failed(const char* what, int err) {
  set_error(what, err);
  ++stats_.recv_errors;
  return RecvStatus::kError;
}

RecvStatus PosixCanBus::recv(CanFrame& frame, std::int64_t timeout_us) {
  if (fd_ < 0) return recv_failed("recv on a closed bus", 0);
  const std::int64_t deadline = timeout_us >= 0 ? monotonic_ns() + timeout_us * 1000 : 0;
  // A flood of input that is not returned (rejected, filtered) ends the call at its deadline,
  // checked on every such read, and after kMaxDiscardedPerRecv of them at most (a poll too).
  int discarded = 0;
  const auto flooded = [&]() {
    return ++discarded >= kMaxDiscardedPerRecv || (timeout_us > 0 && monotonic_ns() >= deadline);
  };
  for (;;) {
    switch (read_frame(frame)) {
      case ReadResult::kRetry:
        if (flooded()) return RecvStatus::kTimeout;
        continue;
      case ReadResult::kError: return recv_failed(read_call_, errno);
      case ReadResult::kRejected:
        ++stats_.rejected;
        if (flooded()) return RecvStatus::kTimeout;
        continue;
      case ReadResult::kWouldBlock: {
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
        if (pr < 0 && errno != EINTR) return recv_failed("ppoll", errno);
        if (pr == 0) return RecvStatus::kTimeout;
        continue;
      }
      case ReadResult::kFrame:
        if (!frame.extended && ignored_.contains(frame.id)) {
          ++stats_.filtered;
          if (flooded()) return RecvStatus::kTimeout;
          continue;
        }
        ++stats_.frames_received;
        return RecvStatus::kFrame;
    }
  }
}

}  // namespace flexarm::can
