#include "drivers/lcm/message_faults.hpp"

#include <cmath>

#include "platform/counter_rng.hpp"

namespace flexarm {

std::string check(const MessageFaultConfig& c) {
  const double rates[] = {c.drop_rate, c.corrupt_rate, c.delay_rate, c.duplicate_rate, c.reorder_rate};
  double sum = 0.0;
  for (double r : rates) {
    if (!(r >= 0.0 && r <= 1.0)) return "each rate must be in [0, 1]";
    sum += r;
  }
  if (sum > 1.0 + 1e-9) return "the rates sum to more than 1";
  return "";
}

const char* to_string(MessageFate f) {
  switch (f) {
    case MessageFate::kPass: return "pass";
    case MessageFate::kDrop: return "drop";
    case MessageFate::kCorrupt: return "corrupt";
    case MessageFate::kDelay: return "delay";
    case MessageFate::kDuplicate: return "duplicate";
    case MessageFate::kReorder: return "reorder";
    case MessageFate::kCount: break;
  }
  return "?";
}

MessageFaults::MessageFaults(const MessageFaultConfig& cfg, std::uint64_t stream)
    : cfg_(cfg), key_(mix64(mix64(cfg.seed) ^ mix64(stream ^ 0x4C434D46ull))) {}

MessageFate MessageFaults::next() {
  last_ = mix64(key_ ^ mix64(n_++));
  MessageFate f = MessageFate::kPass;
  if (cfg_.any()) {
    const double u = unit_interval(last_);
    double edge = cfg_.drop_rate;
    if (u < edge) {
      f = MessageFate::kDrop;
    } else if (u < (edge += cfg_.corrupt_rate)) {
      f = MessageFate::kCorrupt;
    } else if (u < (edge += cfg_.delay_rate)) {
      f = MessageFate::kDelay;
    } else if (u < (edge += cfg_.duplicate_rate)) {
      f = MessageFate::kDuplicate;
    } else if (u < (edge += cfg_.reorder_rate)) {
      f = MessageFate::kReorder;
    }
  }
  ++counts_[static_cast<int>(f)];
  return f;
}

std::uint32_t MessageFaults::corrupt_bit(std::uint32_t size) const {
  return static_cast<std::uint32_t>(((mix64(last_) >> 32) * (static_cast<std::uint64_t>(size) * 8u)) >> 32);
}

}  // namespace flexarm
