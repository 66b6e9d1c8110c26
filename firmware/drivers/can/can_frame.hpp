#pragma once
// One CAN or CAN FD data frame as the transports carry it (no remote or error frames: the arm's
// bus uses neither).

#include <cstddef>
#include <cstdint>

namespace flexarm::can {

inline constexpr std::uint8_t kClassicMaxLen = 8;
inline constexpr std::uint8_t kFdMaxLen = 64;
inline constexpr std::uint32_t kMaxStandardId = 0x7FF;
inline constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFF;

struct CanFrame {
  std::uint32_t id = 0;        // 11-bit identifier (29-bit when extended)
  bool extended = false;       // 29-bit identifier
  bool fd = false;             // CAN FD frame (FDF)
  bool brs = false;            // CAN FD bit rate switch: data phase at the data bit rate
  bool esi = false;            // CAN FD error state indicator (set by an error-passive sender)
  std::uint8_t len = 0;        // data bytes: 0..8 classical; 0..8, 12, 16, 20, 24, 32, 48, 64 FD
  std::uint8_t data[kFdMaxLen] = {};
};

// The data lengths a CAN FD frame can have (its 4-bit DLC codes 0..15).
constexpr bool is_valid_fd_length(std::size_t len) {
  return len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 || len == 64;
}

// 4-bit DLC of a data length (FD lengths above 8 map to codes 9..15); len must be valid.
constexpr std::uint8_t dlc_of_length(std::size_t len) {
  if (len <= 8) return static_cast<std::uint8_t>(len);
  if (len <= 12) return 9;
  if (len <= 16) return 10;
  if (len <= 20) return 11;
  if (len <= 24) return 12;
  if (len <= 32) return 13;
  if (len <= 48) return 14;
  return 15;
}

// Smallest valid CAN FD length holding n bytes (n <= 64).
constexpr std::uint8_t fd_length_for(std::size_t n) {
  constexpr std::uint8_t kLen[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  return kLen[dlc_of_length(n)];
}

}  // namespace flexarm::can
