#pragma once
// Metadata of the bus profiles, one table per DBC file: the generated header
// ${CMAKE_BINARY_DIR}/generated/can/flexarm_can_dbc.hpp (`tools/flexarm can codegen`) defines
// flexarm::can::dbc::fd::kProfile and flexarm::can::dbc::classic::kProfile with these types, plus
// a SignalSpec per signal. The bit layout itself is in the cantools-generated C codec.

#include <cstddef>
#include <cstdint>

namespace flexarm::can {

struct SignalSpec {
  const char* name;
  std::uint16_t start_bit;  // Intel (little-endian) start bit
  std::uint8_t length;      // bits
  bool is_signed;
  bool is_float;            // IEEE float32 (SIG_VALTYPE_ 1): scale 1, offset 0
  double scale;             // physical = raw * scale + offset
  double offset;
  double minimum;           // physical range of the DBC
  double maximum;
};

struct FrameSpec {
  std::uint32_t id;            // 11-bit
  const char* name;            // DBC message name
  std::uint8_t length;         // bytes
  bool fd;                     // CAN FD frame
  bool brs;                    // bit rate switch
  std::uint16_t cycle_ms;      // GenMsgCycleTime; 0 = event frame
  std::uint32_t period_ticks;  // cycle in control ticks; 0 = event frame
  std::uint32_t slot_ticks;    // sent in the ticks k with k mod period_ticks == slot_ticks
  std::uint16_t data_id;       // E2E data id folded into the CRC
  const char* sender;          // DBC node name
};

struct ProfileSpec {
  const char* name;            // "fd" or "classic"
  const char* dbc_file;        // file name under firmware/drivers/can/
  std::uint32_t tick_rate_hz;  // control rate: one SYNC per tick
  std::uint32_t nominal_bps;   // arbitration (nominal) bit rate
  std::uint32_t data_bps;      // CAN FD data-phase bit rate (= nominal for classical CAN)
  const FrameSpec* frames;
  std::size_t frame_count;
};

// The frame of a profile with this id, or nullptr.
constexpr const FrameSpec* find_frame(const ProfileSpec& p, std::uint32_t id) {
  for (std::size_t i = 0; i < p.frame_count; ++i)
    if (p.frames[i].id == id) return &p.frames[i];
  return nullptr;
}

// Index of the frame with this id in p.frames, or -1.
constexpr int frame_index(const ProfileSpec& p, std::uint32_t id) {
  for (std::size_t i = 0; i < p.frame_count; ++i)
    if (p.frames[i].id == id) return static_cast<int>(i);
  return -1;
}

inline constexpr std::size_t kMaxProfileFrames = 32;

}  // namespace flexarm::can
