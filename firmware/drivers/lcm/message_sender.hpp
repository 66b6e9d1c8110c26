#pragma once
// The sending end of one control channel, as a link sees it: straight to the bus
// (ChannelSender), or through the fault injector of the run's [faults] (FaultInjectingSender,
// fault_injecting_sender.hpp), a decorator of the same interface, so the link neither knows nor
// pays for the faults of a clean run. Nothing allocates.

#include <cstdint>

#include "drivers/lcm/lcm_bus.hpp"

namespace flexarm {

class MessageSender {
 public:
  MessageSender() = default;
  MessageSender(const MessageSender&) = delete;
  MessageSender& operator=(const MessageSender&) = delete;
  virtual ~MessageSender() = default;
  // Sends the encoded message data[0, size); false if a publish failed.
  virtual bool send(const std::uint8_t* data, int size) = 0;
  // The messages are faulted (the run's [faults] has rates): the lockstep protocol then ends
  // each tick with a marker instead of retransmitting (docs/sil.md, "Retransmission").
  virtual bool faulted() const { return false; }
};

class ChannelSender final : public MessageSender {
 public:
  ChannelSender(LcmBus& bus, const char* channel) : bus_(bus), channel_(channel) {}
  bool send(const std::uint8_t* data, int size) override { return bus_.publish_raw(channel_, data, size); }

 private:
  LcmBus& bus_;
  const char* channel_;
};

}  // namespace flexarm
