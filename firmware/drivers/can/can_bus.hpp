#pragma once
// The firmware's view of a CAN bus: send a frame, receive one with a timeout. Implemented by
// UdpMulticastCanBus (python-can's udp_multicast wire format, the virtual bus of the SIL) and
// SocketCanBus (Linux SocketCAN: vcan0, can0). Neither allocates after open().

#include <cstdint>

#include "drivers/can/can_frame.hpp"

namespace flexarm::can {

enum class RecvStatus {
  kFrame,    // a valid frame was stored
  kTimeout,  // nothing valid arrived within the timeout (rejected input is counted, not returned),
             // or a flood of input to discard ended the call early (the socket backends' bound:
             // posix_can_bus.hpp): a caller that still waits calls again
  kError,    // the socket failed (see last_error())
};

// Counters every backend keeps (cumulative since open()).
struct CanBusStats {
  std::uint64_t frames_sent = 0;
  std::uint64_t send_errors = 0;     // send() returned false
  std::uint64_t frames_received = 0; // returned by recv()
  std::uint64_t rejected = 0;        // malformed input dropped by the backend (details per backend)
  std::uint64_t filtered = 0;        // well-formed frames dropped by the receive filter (ignore_id)
  std::uint64_t recv_errors = 0;
};

class CanBus {
 public:
  CanBus() = default;
  CanBus(const CanBus&) = delete;
  CanBus& operator=(const CanBus&) = delete;
  virtual ~CanBus() = default;

  virtual bool is_open() const = 0;
  // Sends one frame; false on error (counted, reason in last_error()).
  virtual bool send(const CanFrame& frame) = 0;
  // Waits up to timeout_us (0: poll, < 0: forever) for the next valid frame.
  virtual RecvStatus recv(CanFrame& frame, std::int64_t timeout_us) = 0;
  // Drops received frames with this standard id (counted as filtered): a member of the
  // udp_multicast bus receives its own transmissions, so a node ignores the ids it sends.
  virtual void ignore_id(std::uint32_t id) = 0;
  // File descriptor to poll for input, or -1.
  virtual int fileno() const = 0;
  virtual const CanBusStats& stats() const = 0;
  virtual const char* last_error() const = 0;
};

// Set of standard ids (2048 bits) for the receive filter: no allocation.
class StandardIdSet {
 public:
  void insert(std::uint32_t id) {
    if (id <= kMaxStandardId) bits_[id >> 6] |= std::uint64_t{1} << (id & 63u);
  }
  bool contains(std::uint32_t id) const {
    return id <= kMaxStandardId && ((bits_[id >> 6] >> (id & 63u)) & 1u) != 0;
  }
  void clear() {
    for (auto& b : bits_) b = 0;
  }

 private:
  std::uint64_t bits_[32] = {};
};

}  // namespace flexarm::can
