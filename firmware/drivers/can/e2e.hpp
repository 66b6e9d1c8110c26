#pragma once
// End-to-end protection of every frame on the arm's bus, in the style of AUTOSAR E2E
// profiles 1/11 (docs/can.md):
//   byte 0         CRC-8 SAE J1850 (poly 0x1D, init 0xFF, final XOR 0xFF) over the frame's
//                  16-bit data id (low byte, then high byte) followed by bytes 1..n-1
//   byte 1 [3:0]   4-bit rolling counter, +1 per transmission of the frame, 15 wraps to 0
// The data id (DBC attribute E2E_DataID) is not transmitted: a frame received under the wrong
// id, or from the other profile, fails its CRC. The receiver checks length, CRC, counter and
// age, and counts every verdict. Nothing here allocates.

#include <cstddef>
#include <cstdint>

namespace flexarm::can {

// CRC-8 SAE J1850 of data (AUTOSAR Crc_CalculateCRC8): e.g. 00 00 00 00 -> 0x59.
std::uint8_t crc8_sae_j1850(const std::uint8_t* data, std::size_t len);

// The E2E CRC of a frame of len >= 2 bytes (byte 0, the CRC itself, is excluded).
std::uint8_t e2e_crc(std::uint16_t data_id, const std::uint8_t* frame, std::size_t len);

// Writes counter (low nibble of byte 1; the high nibble is kept) and then the CRC (byte 0).
void e2e_protect(std::uint16_t data_id, std::uint8_t counter, std::uint8_t* frame, std::size_t len);

inline std::uint8_t e2e_counter_of(const std::uint8_t* frame) { return frame[1] & 0x0Fu; }

// Sender side of one frame id: protect() stamps the next counter value and the CRC.
class E2eSender {
 public:
  explicit E2eSender(std::uint16_t data_id = 0) : data_id_(data_id) {}
  void set_data_id(std::uint16_t data_id) { data_id_ = data_id; }
  // Protects frame (len >= 2) with the current counter, then advances it; returns the counter used.
  std::uint8_t protect(std::uint8_t* frame, std::size_t len);
  std::uint8_t next_counter() const { return counter_; }
  std::uint16_t data_id() const { return data_id_; }

 private:
  std::uint16_t data_id_;
  std::uint8_t counter_ = 0;
};

enum class E2eVerdict : std::uint8_t {
  kOk,           // valid: length, CRC and counter (first frame, or counter + 1..max_delta)
  kWrongCrc,     // CRC mismatch (corruption, wrong data id, wrong profile)
  kRepeated,     // same counter as the last accepted frame (duplicate)
  kSkipped,      // counter jumped by more than max_delta_counter: frames were lost (re-synchronizes)
  kWrongLength,  // length differs from the DBC's
  kStale,        // no valid frame within max_age_ticks (from check_fresh)
};
inline constexpr int kE2eVerdictCount = 6;
const char* to_string(E2eVerdict v);

struct E2eConfig {
  std::uint16_t data_id = 0;
  std::uint8_t length = 0;            // expected frame length [bytes]
  std::int64_t max_age_ticks = 1;     // fresh while tick - last accepted tick <= max_age_ticks
  std::uint8_t max_delta_counter = 1; // 1: any lost frame is reported as kSkipped
};

struct E2eCounters {
  std::uint64_t by_verdict[kE2eVerdictCount] = {};
  std::uint64_t ok() const { return by_verdict[static_cast<int>(E2eVerdict::kOk)]; }
  std::uint64_t rejected() const;  // everything but kOk and kStale
  std::uint64_t count(E2eVerdict v) const { return by_verdict[static_cast<int>(v)]; }
};

// Receiver state of one frame id.
class E2eReceiver {
 public:
  E2eReceiver() = default;
  explicit E2eReceiver(const E2eConfig& cfg) : cfg_(cfg) {}
  void configure(const E2eConfig& cfg);
  // Checks a frame received during tick `tick`; kOk means the data may be used. Counted.
  E2eVerdict check(const std::uint8_t* frame, std::size_t len, std::int64_t tick);
  // The verdict check() would give now, without counting it or changing any state. The layer
  // above reads a frame whose CRC is good (peek is neither kWrongLength nor kWrongCrc), judges
  // its content (e.g. the tick of a SYNC) and calls check() only for a plausible one: a frame
  // refused for its content never moves the counter, so a forged frame with the next counter
  // cannot make the sender's genuine next frame look repeated (docs/can.md, "Plausibility").
  E2eVerdict peek(const std::uint8_t* frame, std::size_t len) const;
  // kOk if a frame was accepted within max_age_ticks of `tick`, else kStale (counted).
  E2eVerdict check_fresh(std::int64_t tick);
  // Forgets the counter and the age (a restarted sender is accepted again).
  void reset();

  const E2eCounters& counters() const { return counters_; }
  const E2eConfig& config() const { return cfg_; }
  bool has_data() const { return has_ok_; }  // a frame was accepted since reset()
  std::int64_t last_ok_tick() const { return last_ok_tick_; }

 private:
  E2eVerdict count(E2eVerdict v) {
    ++counters_.by_verdict[static_cast<int>(v)];
    return v;
  }
  E2eConfig cfg_{};
  E2eCounters counters_{};
  bool has_counter_ = false;  // last_counter_ is valid
  bool has_ok_ = false;       // last_ok_tick_ is valid
  std::uint8_t last_counter_ = 0;
  std::int64_t last_ok_tick_ = 0;
};

}  // namespace flexarm::can
