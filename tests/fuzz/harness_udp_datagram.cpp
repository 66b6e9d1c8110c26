// Fuzz harness: one datagram of the udp_multicast CAN bus (python-can's msgpack wire format)
// as UdpMulticastCanBus::recv() takes it off the socket: oversize datagrams are refused as the
// socket layer refuses them, the rest goes to decode_datagram().
// Properties: every verdict has a name; an accepted frame is a valid CAN frame (id range,
// length, FD lengths, flags only on FD); it re-encodes to a datagram that decodes to the very
// same frame, and the encoding of that frame is a fixed point.

#include <cstring>

#include "drivers/can/udp_multicast_bus.hpp"
#include "fuzz_target.hpp"

namespace flexarm::fuzz {
namespace {

bool same_frame(const can::CanFrame& a, const can::CanFrame& b) {
  return a.id == b.id && a.extended == b.extended && a.fd == b.fd && a.brs == b.brs && a.esi == b.esi &&
         a.len == b.len && std::memcmp(a.data, b.data, a.len) == 0;
}

}  // namespace

bool fuzz_one(const std::uint8_t* data, std::size_t size) {
  can::CanFrame f;
  const can::DatagramError e =
      size > can::kMaxDatagramSize ? can::DatagramError::kOversize : can::decode_datagram(data, size, f);
  FUZZ_CHECK(static_cast<int>(e) < can::kDatagramErrorCount);
  FUZZ_CHECK(can::to_string(e) != nullptr);
  if (e != can::DatagramError::kNone) return false;

  FUZZ_CHECK(f.id <= (f.extended ? can::kMaxExtendedId : can::kMaxStandardId));
  FUZZ_CHECK(f.len <= (f.fd ? can::kFdMaxLen : can::kClassicMaxLen));
  FUZZ_CHECK(!f.fd || can::is_valid_fd_length(f.len));
  FUZZ_CHECK(f.fd || (!f.brs && !f.esi));

  std::uint8_t out[can::kMaxEncodedFrameSize];
  const std::size_t n = can::encode_datagram(f, 0.0, nullptr, out, sizeof out);
  FUZZ_CHECK(n > 0);
  can::CanFrame g;
  FUZZ_CHECK(can::decode_datagram(out, n, g) == can::DatagramError::kNone);
  FUZZ_CHECK(same_frame(f, g));
  std::uint8_t out2[can::kMaxEncodedFrameSize];
  FUZZ_CHECK(can::encode_datagram(g, 0.0, nullptr, out2, sizeof out2) == n);
  FUZZ_CHECK(std::memcmp(out, out2, n) == 0);
  return true;
}

}  // namespace flexarm::fuzz
