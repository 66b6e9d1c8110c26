#pragma once
// Bit-level timing of the arm's bus, as on hardware: the bit count of a frame (classical CAN or
// ISO CAN FD with or without bit rate switch) at the nominal and data bit rates, with bit
// stuffing (none, or the worst case), the bus load of a profile's per-tick schedule, and a pacer
// that gives the frames of a tick their earliest transmission times at the bit rate.
//
// Bit counts (11-bit ids; 29-bit ids handled too), all including the 3-bit intermission:
//   classical: 47 + 8n bits, stuffable SOF..CRC = 34 + 8n bits  (n = 8: 111 bits, 135 worst case)
//   CAN FD:    nominal phase SOF..BRS (17) + CRC delimiter, ACK, EOF, IFS (13) = 30 bits;
//              data phase ESI, DLC (5) + 8n + stuff count (4) + CRC 17 (n <= 16) or 21, plus its
//              fixed stuff bits (6 or 7). Without BRS every bit is at the nominal rate.
// Worst-case dynamic stuffing: one stuff bit per 4 bits after the first 5 equal ones,
// floor((g - 1) / 4) for g stuffable bits (SOF to the end of the data field in FD, to the end
// of the CRC in classical CAN); in FD at most floor((17 - 1) / 4) = 4 of them fall in the
// nominal phase, the rest at the data rate. The CRC delimiter is counted at the nominal rate.

#include <cstddef>
#include <cstdint>

#include "drivers/can/can_frame.hpp"
#include "drivers/can/can_profile.hpp"

namespace flexarm::can {

struct BitRates {
  std::uint32_t nominal_bps = 1'000'000;
  std::uint32_t data_bps = 8'000'000;  // CAN FD data phase (BRS frames only)
};

struct FrameFormat {
  std::uint8_t len = 8;  // data bytes
  bool fd = false;
  bool brs = false;
  bool extended = false;
};

enum class Stuffing { kNone, kWorstCase };

struct FrameBits {
  std::uint32_t nominal = 0;  // bits at the nominal rate
  std::uint32_t data = 0;     // bits at the data rate (CAN FD with BRS), else 0
  std::uint32_t total() const { return nominal + data; }
};

FrameBits frame_bits(const FrameFormat& f, Stuffing stuffing);
double frame_time_s(const FrameFormat& f, const BitRates& rates, Stuffing stuffing);
std::int64_t frame_time_ns(const FrameFormat& f, const BitRates& rates, Stuffing stuffing);  // rounded up

inline FrameFormat format_of(const CanFrame& f) { return FrameFormat{f.len, f.fd, f.fd && f.brs, f.extended}; }
inline FrameFormat format_of(const FrameSpec& f) { return FrameFormat{f.length, f.fd, f.fd && f.brs, false}; }
inline BitRates rates_of(const ProfileSpec& p) { return BitRates{p.nominal_bps, p.data_bps}; }

struct ScheduledFrame {
  std::uint32_t id = 0;
  FrameFormat format;
  std::uint32_t period_ticks = 1;  // 0: event frame, counted once in every tick (worst case)
  std::uint32_t slot_ticks = 0;    // sent in the ticks k with k mod period_ticks == slot_ticks
};

struct BusLoad {
  double tick_s = 0;                   // tick period
  std::uint32_t hyperperiod_ticks = 0; // least common multiple of the periods
  std::uint32_t worst_tick = 0;        // tick (mod hyperperiod) with the most bus time
  std::uint32_t worst_tick_frames = 0; // frames in that tick, event frames included
  double worst_tick_busy_s = 0;        // bus time of that tick: its periodic frames + every event frame once
  double worst_tick_load = 0;          // worst_tick_busy_s / tick_s
  double mean_load = 0;                // periodic frames averaged over the hyperperiod (no event frames)
};

BusLoad bus_load(const ScheduledFrame* frames, std::size_t n, const BitRates& rates, double tick_rate_hz,
                 Stuffing stuffing);

// The schedule of a profile from its DBC metadata (out must hold p.frame_count entries).
std::size_t profile_schedule(const ProfileSpec& p, ScheduledFrame* out, std::size_t cap);
// The bus load of a profile at its configured bit rates and tick rate, or at the given ones
// (rates == nullptr / tick_rate_hz <= 0: the profile's).
BusLoad profile_bus_load(const ProfileSpec& p, Stuffing stuffing, const BitRates* rates = nullptr,
                         double tick_rate_hz = 0.0);

// Transmission slots on one bus: a frame starts when it is ready and the bus is idle, and
// occupies it for its frame time (worst-case stuffing unless told otherwise).
class BusPacer {
 public:
  struct Slot {
    std::int64_t start_ns = 0;
    std::int64_t end_ns = 0;  // end of the frame, intermission included: when receivers have it
  };
  BusPacer() = default;
  explicit BusPacer(const BitRates& rates, Stuffing stuffing = Stuffing::kWorstCase)
      : rates_(rates), stuffing_(stuffing) {}
  Slot reserve(const FrameFormat& f, std::int64_t ready_ns);
  std::int64_t busy_until_ns() const { return busy_until_ns_; }
  std::int64_t busy_ns_total() const { return busy_ns_total_; }
  std::uint64_t frames() const { return frames_; }
  const BitRates& rates() const { return rates_; }
  void reset() {
    busy_until_ns_ = 0;
    busy_ns_total_ = 0;
    frames_ = 0;
  }

 private:
  BitRates rates_{};
  Stuffing stuffing_ = Stuffing::kWorstCase;
  std::int64_t busy_until_ns_ = 0;
  std::int64_t busy_ns_total_ = 0;
  std::uint64_t frames_ = 0;
};

inline constexpr std::size_t kMaxPacedFrames = 64;

// Earliest transmission times of the frames of one tick, all ready at t0_ns on an idle bus,
// in arbitration order (lowest id first; equal ids in input order): slots[i] is frames[i]'s.
// False (and nothing written) when n > kMaxPacedFrames.
bool pace_tick(const CanFrame* frames, std::size_t n, std::int64_t t0_ns, const BitRates& rates, Stuffing stuffing,
               BusPacer::Slot* slots);

}  // namespace flexarm::can
