#include "drivers/lcm/lcm_bus.hpp"

#include <poll.h>

#include <cerrno>
#include <ctime>

namespace flexarm {

LcmBus::~LcmBus() {
  if (lcm_) lcm_destroy(lcm_);
}

bool LcmBus::open(const std::string& url, std::string& err) {
  lcm_ = lcm_create(url.c_str());
  if (!lcm_) {
    err = "cannot create LCM on '" + url + "' (is there a multicast route? see docs/sil.md)";
    return false;
  }
  fd_ = lcm_get_fileno(lcm_);  // runs LCM's self-test (may block when multicast is broken)
  if (fd_ < 0) {
    err = "LCM self-test failed on '" + url + "'";
    return false;
  }
  return true;
}

void LcmBus::dispatch(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
  auto* sub = static_cast<Subscription*>(user);
  sub->handler(channel, static_cast<const std::uint8_t*>(rbuf->data), rbuf->data_size, sub->user);
}

bool LcmBus::subscribe(const char* channel, Handler handler, void* user, int queue_capacity, std::string& err) {
  if (n_subs_ == kMaxSubscriptions) {
    err = "too many subscriptions";
    return false;
  }
  Subscription* s = &subs_[n_subs_];
  *s = Subscription{handler, user};
  lcm_subscription_t* sub = lcm_subscribe(lcm_, channel, &LcmBus::dispatch, s);
  if (!sub) {
    err = std::string("cannot subscribe to ") + channel + " (LCM self-test failed?)";
    return false;
  }
  ++n_subs_;
  lcm_subscription_set_queue_capacity(sub, queue_capacity);
  return true;
}

int LcmBus::wait_and_handle(std::int64_t timeout_us) {
  int handled = 0;
  timespec ts{static_cast<time_t>(timeout_us / 1000000), static_cast<long>((timeout_us % 1000000) * 1000)};
  for (;;) {
    pollfd p{fd_, POLLIN, 0};
    const int r = ppoll(&p, 1, &ts, nullptr);
    if (r < 0) {
      if (errno == EINTR) return handled;
      return -1;
    }
    if (r == 0) return handled;
    if (lcm_handle(lcm_) != 0) return -1;
    if (++handled == kMaxHandledPerWait) return handled;  // a flood costs at most this much per call
    ts = timespec{0, 0};  // then drain whatever else is ready
  }
}

}  // namespace flexarm
