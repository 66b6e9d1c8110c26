#include "drivers/can/bus_timing.hpp"


namespace flexarm::can {
namespace {

constexpr std::uint32_t kIntermission = 3;

std::uint32_t worst_stuff_bits(std::uint32_t stuffable) { return stuffable == 0 ? 0 : (stuffable - 1) / 4; }

std::int64_t ceil_div(std::int64_t a, std::int64_t b) { return (a + b - 1) / b; }

std::uint64_t gcd(std::uint64_t a, std::uint64_t b) {
  while (b != 0) {
    const std::uint64_t t = a % b;
    a = b;
    b = t;
  }
  return a;
}

}  // namespace

FrameBits frame_bits(const FrameFormat& f, Stuffing stuffing) {
  const std::uint32_t n = f.len;
  const bool worst = stuffing == Stuffing::kWorstCase;
  FrameBits b;
  if (!f.fd) {
    // SOF, id (11 or 11 + SRR + IDE + 18), RTR, IDE/r1, r0, DLC, data, CRC 15 | delimiter, ACK, ACK delimiter, EOF, IFS.
    const std::uint32_t header = f.extended ? 1 + 11 + 1 + 1 + 18 + 1 + 1 + 1 + 4 : 1 + 11 + 1 + 1 + 1 + 4;
    const std::uint32_t stuffable = header + 8 * n + 15;
    b.nominal = stuffable + 1 + 1 + 1 + 7 + kIntermission + (worst ? worst_stuff_bits(stuffable) : 0);
    return b;
  }
  // CAN FD (ISO 11898-1:2015).
  const std::uint32_t arbitration = f.extended ? 1 + 11 + 1 + 1 + 18 + 1 + 1 + 1 + 1 : 1 + 11 + 1 + 1 + 1 + 1 + 1;
  const std::uint32_t control = 1 + 4;  // ESI, DLC
  const std::uint32_t crc_len = n <= 16 ? 17 : 21;
  const std::uint32_t crc_field = 4 + crc_len;                 // stuff count (3 + parity) + CRC
  const std::uint32_t fixed_stuff = (crc_field + 3) / 4;       // one before the stuff count, then every 4 bits
  const std::uint32_t tail = 1 + 1 + 1 + 7 + kIntermission;   // CRC delimiter, ACK, ACK delimiter, EOF, IFS
  std::uint32_t stuff_nominal = 0;
  std::uint32_t stuff_data = 0;
  if (worst) {
    const std::uint32_t total = worst_stuff_bits(arbitration + control + 8 * n);
    stuff_nominal = worst_stuff_bits(arbitration);
    if (stuff_nominal > total) stuff_nominal = total;
    stuff_data = total - stuff_nominal;
  }
  const std::uint32_t nominal = arbitration + tail + stuff_nominal;
  const std::uint32_t data = control + 8 * n + crc_field + fixed_stuff + stuff_data;
  if (f.brs) {
    b.nominal = nominal;
    b.data = data;
  } else {
    b.nominal = nominal + data;
  }
  return b;
}

double frame_time_s(const FrameFormat& f, const BitRates& rates, Stuffing stuffing) {
  const FrameBits b = frame_bits(f, stuffing);
  return static_cast<double>(b.nominal) / rates.nominal_bps + static_cast<double>(b.data) / rates.data_bps;
}

std::int64_t frame_time_ns(const FrameFormat& f, const BitRates& rates, Stuffing stuffing) {
  const FrameBits b = frame_bits(f, stuffing);
  const std::int64_t ns_nominal = ceil_div(static_cast<std::int64_t>(b.nominal) * 1'000'000'000, rates.nominal_bps);
  const std::int64_t ns_data =
      b.data == 0 ? 0 : ceil_div(static_cast<std::int64_t>(b.data) * 1'000'000'000, rates.data_bps);
  return ns_nominal + ns_data;
}

BusLoad bus_load(const ScheduledFrame* frames, std::size_t n, const BitRates& rates, double tick_rate_hz,
                 Stuffing stuffing) {
  BusLoad r;
  r.tick_s = 1.0 / tick_rate_hz;
  std::uint64_t hyper = 1;
  double event_s = 0;
  std::uint32_t event_frames = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (frames[i].period_ticks == 0) {
      event_s += frame_time_s(frames[i].format, rates, stuffing);
      ++event_frames;
    } else {
      hyper = hyper / gcd(hyper, frames[i].period_ticks) * frames[i].period_ticks;
    }
  }
  r.hyperperiod_ticks = static_cast<std::uint32_t>(hyper);
  double sum_s = 0;
  r.worst_tick_busy_s = -1;
  for (std::uint64_t k = 0; k < hyper; ++k) {
    double busy = 0;
    std::uint32_t count = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const ScheduledFrame& s = frames[i];
      if (s.period_ticks != 0 && k % s.period_ticks == s.slot_ticks % s.period_ticks) {
        busy += frame_time_s(s.format, rates, stuffing);
        ++count;
      }
    }
    sum_s += busy;
    if (busy + event_s > r.worst_tick_busy_s) {
      r.worst_tick_busy_s = busy + event_s;
      r.worst_tick = static_cast<std::uint32_t>(k);
      r.worst_tick_frames = count + event_frames;
    }
  }
  r.worst_tick_load = r.worst_tick_busy_s / r.tick_s;
  r.mean_load = sum_s / static_cast<double>(hyper) / r.tick_s;
  return r;
}

std::size_t profile_schedule(const ProfileSpec& p, ScheduledFrame* out, std::size_t cap) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < p.frame_count && n < cap; ++i, ++n) {
    const FrameSpec& f = p.frames[i];
    out[n] = ScheduledFrame{f.id, format_of(f), f.period_ticks, f.slot_ticks};
  }
  return n;
}

BusLoad profile_bus_load(const ProfileSpec& p, Stuffing stuffing, const BitRates* rates, double tick_rate_hz) {
  ScheduledFrame frames[kMaxProfileFrames];
  const std::size_t n = profile_schedule(p, frames, kMaxProfileFrames);
  const BitRates r = rates != nullptr ? *rates : rates_of(p);
  return bus_load(frames, n, r, tick_rate_hz > 0 ? tick_rate_hz : static_cast<double>(p.tick_rate_hz), stuffing);
}

BusPacer::Slot BusPacer::reserve(const FrameFormat& f, std::int64_t ready_ns) {
  Slot s;
  s.start_ns = ready_ns > busy_until_ns_ ? ready_ns : busy_until_ns_;
  const std::int64_t d = frame_time_ns(f, rates_, stuffing_);
  s.end_ns = s.start_ns + d;
  busy_until_ns_ = s.end_ns;
  busy_ns_total_ += d;
  ++frames_;
  return s;
}

bool pace_tick(const CanFrame* frames, std::size_t n, std::int64_t t0_ns, const BitRates& rates, Stuffing stuffing,
               BusPacer::Slot* slots) {
  if (n > kMaxPacedFrames) return false;
  std::size_t order[kMaxPacedFrames];
  for (std::size_t i = 0; i < n; ++i) {  // insertion sort by id, stable: arbitration order
    std::size_t j = i;
    while (j > 0 && frames[order[j - 1]].id > frames[i].id) {
      order[j] = order[j - 1];
      --j;
    }
    order[j] = i;
  }
  BusPacer pacer(rates, stuffing);
  for (std::size_t i = 0; i < n; ++i) slots[order[i]] = pacer.reserve(format_of(frames[order[i]]), t0_ns);
  return true;
}

}  // namespace flexarm::can
