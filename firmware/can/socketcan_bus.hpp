#pragma once
// Linux SocketCAN backend of CanBus for real interfaces (can0) and the kernel's virtual CAN
// (vcan0): a CAN_RAW socket with CAN FD frames enabled. The kernels of the development
// machines have no SocketCAN: socket(AF_CAN, ...) fails with EAFNOSUPPORT and open() says so;
// the udp_multicast bus is the virtual bus there.

#include <cstdint>
#include <string>

#include "can/can_bus.hpp"
#include "can/can_frame.hpp"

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

class SocketCanBus final : public CanBus {
 public:
  SocketCanBus() = default;
  ~SocketCanBus() override;

  bool open(const SocketCanConfig& cfg, std::string& error);
  void close();

  bool is_open() const override { return fd_ >= 0; }
  bool send(const CanFrame& frame) override;
  RecvStatus recv(CanFrame& frame, std::int64_t timeout_us) override;
  void ignore_id(std::uint32_t id) override { ignored_.insert(id); }
  int fileno() const override { return fd_; }
  const CanBusStats& stats() const override { return stats_; }
  const char* last_error() const override { return last_error_; }
  const SocketCanCounters& counters() const { return counters_; }

 private:
  void set_error(const char* what, int err);

  int fd_ = -1;
  bool fd_frames_ = false;
  CanBusStats stats_{};
  SocketCanCounters counters_{};
  StandardIdSet ignored_{};
  char last_error_[240] = "";
};

}  // namespace flexarm::can
