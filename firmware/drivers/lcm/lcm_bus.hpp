#pragma once
// Thin, allocation-free-after-init wrapper of the LCM C API: publish from a preallocated
// encode buffer (the C++ publish() allocates per message), raw subscriptions, and waiting
// with poll() on LCM's file descriptor (lcm_handle_timeout has ms granularity via select).

#include <lcm/lcm.h>

#include <cstdint>
#include <string>

namespace flexarm {

class LcmBus {
 public:
  using Handler = void (*)(const char* channel, const std::uint8_t* data, std::uint32_t size, void* user);

  LcmBus() = default;
  ~LcmBus();
  LcmBus(const LcmBus&) = delete;
  LcmBus& operator=(const LcmBus&) = delete;

  // Init only. False with err set (e.g. no multicast route, self-test failure).
  bool open(const std::string& url, std::string& err);
  bool subscribe(const char* channel, Handler handler, void* user, int queue_capacity, std::string& err);

  // Encodes msg into the preallocated buffer and publishes it. False on failure.
  template <typename Msg>
  bool publish(const char* channel, const Msg& msg) {
    const int n = msg.encode(buf_, 0, kBufSize);
    return n > 0 && lcm_publish(lcm_, channel, buf_, static_cast<unsigned>(n)) == 0;
  }
  // Publishes bytes already encoded (a held or altered message: message_faults.hpp).
  bool publish_raw(const char* channel, const std::uint8_t* data, int size) {
    return size > 0 && lcm_publish(lcm_, channel, data, static_cast<unsigned>(size)) == 0;
  }
  // Encodes msg into the preallocated buffer only (publish_raw sends it): its size, or -1.
  template <typename Msg>
  int encode(const Msg& msg) {
    return msg.encode(buf_, 0, kBufSize);
  }
  // The buffer of the last encode(), to write its CRC (message_crc.hpp) before publish_raw.
  std::uint8_t* encoded() { return buf_; }
  // The bytes of the last publish() or encode() (for a co-located log writer).
  const std::uint8_t* last_encoded() const { return buf_; }

  // Waits until a message is ready or timeout_us passes, then dispatches the pending messages,
  // kMaxHandledPerWait at most (a flood of any channel cannot hold a caller: it calls again if
  // it still waits for its data). Returns messages handled (0 on timeout), -1 on error.
  static constexpr int kMaxHandledPerWait = 64;
  // Messages a control subscription queues before LCM drops the oldest (a burst of foreign or
  // faulted messages must not push out the run's own).
  static constexpr int kControlQueue = 1024;
  int wait_and_handle(std::int64_t timeout_us);
  // Dispatches pending messages without blocking.
  int drain() { return wait_and_handle(0); }

 private:
  static constexpr int kBufSize = 1 << 16;
  static constexpr int kMaxSubscriptions = 8;
  struct Subscription {
    Handler handler;
    void* user;
  };
  static void dispatch(const lcm_recv_buf_t* rbuf, const char* channel, void* user);
  lcm_t* lcm_ = nullptr;
  Subscription subs_[kMaxSubscriptions] = {};
  int n_subs_ = 0;
  int fd_ = -1;
  std::uint8_t buf_[kBufSize];
};

}  // namespace flexarm
