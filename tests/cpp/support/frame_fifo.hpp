#pragma once
// Fixed-capacity FIFO of CAN frames for the tests' in-memory buses (no allocation).

#include <cstddef>
#include <cstdint>

#include "drivers/can/can_frame.hpp"

namespace flexarm::testing {

template <std::size_t Capacity>
class FrameFifo {
 public:
  // False (and counted) when full.
  bool push(const can::CanFrame& f) {
    if (size_ == Capacity) {
      ++overflows_;
      return false;
    }
    frames_[(head_ + size_) % Capacity] = f;
    ++size_;
    return true;
  }
  bool pop(can::CanFrame& f) {
    if (size_ == 0) return false;
    f = frames_[head_];
    head_ = (head_ + 1) % Capacity;
    --size_;
    return true;
  }
  std::size_t size() const { return size_; }
  std::int64_t overflows() const { return overflows_; }

 private:
  can::CanFrame frames_[Capacity];
  std::size_t head_ = 0, size_ = 0;
  std::int64_t overflows_ = 0;
};

}  // namespace flexarm::testing
