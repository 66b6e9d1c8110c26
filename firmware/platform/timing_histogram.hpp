#pragma once
// Fixed-size histogram of a duration in microseconds: 1 us bins up to kMaxUs, one overflow
// bin, exact maximum. Allocation-free; percentiles are bin upper edges (1 us resolution).

#include <cstdint>

namespace flexarm {

class TimingHistogram {
 public:
  static constexpr int kMaxUs = 5000;

  void add(double us) {
    const int bin = us <= 0.0 ? 0 : (us >= kMaxUs ? kMaxUs : static_cast<int>(us));
    ++counts_[bin];
    ++n_;
    if (us > max_) max_ = us;
  }
  std::int64_t count() const { return n_; }
  double max() const { return max_; }
  // Smallest bin edge with at least fraction p of the samples below it; kMaxUs if in overflow.
  double percentile(double p) const {
    if (n_ == 0) return 0.0;
    const double target = p * static_cast<double>(n_);
    std::int64_t acc = 0;
    for (int b = 0; b <= kMaxUs; ++b) {
      acc += counts_[b];
      if (static_cast<double>(acc) >= target) return b + 1.0;
    }
    return kMaxUs;
  }

 private:
  std::uint32_t counts_[kMaxUs + 1] = {};
  std::int64_t n_ = 0;
  double max_ = 0.0;
};

}  // namespace flexarm
