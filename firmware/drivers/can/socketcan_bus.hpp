#pragma once
// Linux SocketCAN backend of CanBus for real interfaces (can0) and the kernel's virtual CAN
// (vcan0): a CAN_RAW socket with CAN FD frames enabled. The kernels of the development
// machines have no SocketCAN: socket(AF_CAN, ...) fails with EAFNOSUPPORT and open() says so;
// the udp_multicast bus is the virtual bus there.

#include <cstdint>
#include <string>

#include "drivers/can/can_bus.hpp"
#include "drivers/can/can_frame.hpp"
#include "drivers/can/posix_can_bus.hpp"

namespace flexarm::can {

struct SocketCanConfig {
  std::string interface = "vcan0";
  bool fd = true;            // CAN_RAW_FD_FRAMES: send and receive CAN FD frames (needs an FD-capable interface)
  bool receive_own = false;  // CAN_RAW_RECV_OWN_MSGS
};

struct SocketCanCounters {
  std::uint64_t error_frames = 0;   // CAN_ERR_FLAG frames (dropped)
  std::uint64_t remote_frames = 0;  // RTR frames (dropped)
  std::uint64_t bad_size = 0;       // reads that are neither CAN_MTU nor CANFD_MTU (dropped)
};

// Whether this kernel offers SocketCAN (a CAN_RAW socket can be created); if not, why.
bool socketcan_available(std::string& reason);

class SocketCanBus final : public PosixCanBus {
 public:
  SocketCanBus() : PosixCanBus("socketcan", "recv") {}

  bool open(const SocketCanConfig& cfg, std::string& error);

  bool send(const CanFrame& frame) override;
  const SocketCanCounters& counters() const { return counters_; }

 private:
  ReadResult read_frame(CanFrame& frame) override;
  void set_error(const char* what, int err) override;

  bool fd_frames_ = false;
  SocketCanCounters counters_{};
};

}  // namespace flexarm::can
