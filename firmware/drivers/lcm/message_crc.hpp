#pragma once
// The E2E check of the control messages (sensor_sample_t, actuator_cmd_t): their last field is
// a CRC-32 (zlib's) of the encoded message before it, big-endian. The sender writes it into the
// encoded bytes, the receiver checks it before it decodes; LCM itself checks nothing but the
// type hash, so without it a flipped bit in a value would be applied. No allocation.

#include <zlib.h>

#include <cstdint>

namespace flexarm {

constexpr int kCrcBytes = 4;

inline std::uint32_t message_crc(const std::uint8_t* data, int size) {
  return static_cast<std::uint32_t>(crc32(0L, data, static_cast<uInt>(size - kCrcBytes)));
}

// Writes the CRC of data[0, size - 4) into its last 4 bytes.
inline void write_message_crc(std::uint8_t* data, int size) {
  const std::uint32_t c = message_crc(data, size);
  for (int i = 0; i < kCrcBytes; ++i) data[size - kCrcBytes + i] = static_cast<std::uint8_t>(c >> (24 - 8 * i));
}

inline bool message_crc_ok(const std::uint8_t* data, int size) {
  if (size <= kCrcBytes) return false;
  const std::uint32_t c = message_crc(data, size);
  for (int i = 0; i < kCrcBytes; ++i)
    if (data[size - kCrcBytes + i] != static_cast<std::uint8_t>(c >> (24 - 8 * i))) return false;
  return true;
}

}  // namespace flexarm
