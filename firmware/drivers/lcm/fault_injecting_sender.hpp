#pragma once
// A sender of one control channel under message faults (message_faults.hpp): it sends each
// encoded message according to its fate, holds a delayed or reordered one until the next, and
// reports what went on the wire (for the sender's log). Both the plant (samples) and the
// flight software (commands) send through one; to a link it is a MessageSender decorating the
// bus (message_sender.hpp). Fixed buffers: nothing allocates.

#include <cstdint>
#include <cstring>

#include "drivers/lcm/lcm_bus.hpp"
#include "drivers/lcm/message_faults.hpp"
#include "drivers/lcm/message_sender.hpp"

namespace flexarm {

class FaultInjectingSender final : public MessageSender {
 public:
  static constexpr int kMaxMessage = 1024;  // the control messages' encoded size is ~200 bytes
  // What sending one message did; on_wire is called for each copy that went on the bus.
  struct Sent {
    MessageFate fate = MessageFate::kPass;
    bool ok = true;           // every publish succeeded
    bool data_missing = true;  // this message did not go out intact now (drop, corrupt, delay, reorder)
  };

  FaultInjectingSender(LcmBus& bus, const char* channel, const MessageFaultConfig& cfg, std::uint64_t stream)
      : bus_(bus), channel_(channel), faults_(cfg, stream) {}

  // Sends the encoded message data[0, size) (size <= kMaxMessage) as its fate says; on_wire(user,
  // bytes, n) for each copy put on the bus, in order.
  template <typename OnWire>
  Sent send(const std::uint8_t* data, int size, OnWire&& on_wire) {
    Sent s;
    s.fate = faults_.active() ? faults_.next() : MessageFate::kPass;
    s.data_missing = s.fate != MessageFate::kPass && s.fate != MessageFate::kDuplicate;
    Held prev;  // the message held back by the last send, if any
    if (held_.size > 0) {
      prev = held_;
      held_.size = 0;
    }
    auto put = [&](const std::uint8_t* p, int n) {
      s.ok = bus_.publish_raw(channel_, p, n) && s.ok;
      on_wire(p, n);
    };
    if (prev.size > 0 && prev.fate == MessageFate::kDelay) put(prev.bytes, prev.size);  // late, in order
    switch (s.fate) {
      case MessageFate::kPass: put(data, size); break;
      case MessageFate::kDrop: break;
      case MessageFate::kDuplicate:
        put(data, size);
        put(data, size);
        break;
      case MessageFate::kCorrupt: {
        std::memcpy(scratch_, data, static_cast<std::size_t>(size));
        const std::uint32_t bit = faults_.corrupt_bit(static_cast<std::uint32_t>(size));
        scratch_[bit / 8] = static_cast<std::uint8_t>(scratch_[bit / 8] ^ (1u << (bit % 8)));
        put(scratch_, size);
        break;
      }
      case MessageFate::kDelay:
      case MessageFate::kReorder:
        std::memcpy(held_.bytes, data, static_cast<std::size_t>(size));
        held_.size = size;
        held_.fate = s.fate;
        break;
      case MessageFate::kCount: break;
    }
    if (prev.size > 0 && prev.fate == MessageFate::kReorder) put(prev.bytes, prev.size);  // after a newer one
    return s;
  }
  // As a link's MessageSender: no wire tap.
  bool send(const std::uint8_t* data, int size) override {
    return send(data, size, [](const std::uint8_t*, int) {}).ok;
  }
  bool faulted() const override { return faults_.active(); }
  const MessageFaults& faults() const { return faults_; }
  bool active() const { return faults_.active(); }

 private:
  struct Held {
    std::uint8_t bytes[kMaxMessage];
    int size = 0;
    MessageFate fate = MessageFate::kPass;
  };
  LcmBus& bus_;
  const char* channel_;
  MessageFaults faults_;
  Held held_;
  std::uint8_t scratch_[kMaxMessage];
};

}  // namespace flexarm
