#pragma once
// What the two socket backends of CanBus (SocketCanBus, UdpMulticastCanBus) share: the file
// descriptor, the counters, the receive id filter, the error text, and recv() — a non-blocking
// read in a loop that waits with ppoll until the timeout. A backend supplies only read_frame():
// one non-blocking read of one frame. Nothing here allocates.

#include <cstddef>
#include <cstdint>
#include <string>

#include "drivers/can/can_bus.hpp"
#include "drivers/can/can_frame.hpp"
#include "platform/clock.hpp"

namespace flexarm::can {

class PosixCanBus : public CanBus {
 public:
  ~PosixCanBus() override;

  void close();

  bool is_open() const override { return fd_ >= 0; }
  // Bounded: returns kTimeout at its deadline even while input keeps arriving that it discards
  // (rejected or filtered: the deadline is checked after every such read), and after
  // kMaxDiscardedPerRecv discarded reads in one call whatever the timeout (a poll with 0 too).
  RecvStatus recv(CanFrame& frame, std::int64_t timeout_us) final;
  static constexpr int kMaxDiscardedPerRecv = 256;
  void ignore_id(std::uint32_t id) override { ignored_.insert(id); }
  int fileno() const override { return fd_; }
  const CanBusStats& stats() const override { return stats_; }
  const char* last_error() const override { return last_error_; }

 protected:
  // name: the prefix of every error text ("socketcan", "udp_multicast"); read_call: the name
  // of the call read_frame() makes, for the error text of a failed read ("recv", "recvmsg").
  PosixCanBus(const char* name, const char* read_call) : name_(name), read_call_(read_call) {}

  enum class ReadResult {
    kFrame,       // frame holds a well-formed frame
    kRejected,    // malformed input, dropped (the backend counted why)
    kRetry,       // interrupted (EINTR): read again
    kWouldBlock,  // nothing to read (EAGAIN): wait
    kError,       // the read (read_call) failed: errno says why
  };
  // One non-blocking read of one frame from fd_.
  virtual ReadResult read_frame(CanFrame& frame) = 0;

  // "<name>: <what>", with strerror(err) and the errno if err != 0.
  virtual void set_error(const char* what, int err);
  // Called at the start of open(): closes, resets the counters.
  void reset();
  // open() failed: the error text (also into error), closed; false.
  bool fail_open(const char* what, int err, std::string& error);
  // send() failed: the error text, counted; false.
  bool send_failed(const char* what, int err);
  bool check_open_for_send();  // false (counted) on a closed bus
  void count_sent() { ++stats_.frames_sent; }

  int fd_ = -1;
  CanBusStats stats_{};
  char last_error_[240] = "";

 private:
  RecvStatus recv_failed(const char* what, int err);

  const char* name_;
  const char* read_call_;
  StandardIdSet ignored_{};
};

}  // namespace flexarm::can
