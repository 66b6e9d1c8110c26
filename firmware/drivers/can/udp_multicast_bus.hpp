#pragma once
// python-can's udp_multicast interface, spoken natively: one UDP datagram per CAN frame to an
// IPv4 multicast group (239.74.163.2:43113 by default), its payload one msgpack map with the
// keys of python-can's pack_message (python-can 4.0-4.6):
//   timestamp (float64)  arbitration_id (uint)  is_extended_id  is_remote_frame  is_error_frame
//   (bool)  channel (nil or str)  dlc (uint: the byte count, also for FD)  data (bin)  is_fd
//   bitrate_switch  error_state_indicator (bool)
// so that an unmodified can.Bus(interface="udp_multicast", channel="239.74.163.2"),
// `python -m can.logger` and `cantools monitor` share the bus with the C++ firmware and plant.
//
// The encoder writes exactly the bytes msgpack-python writes for python-can (same key order,
// smallest integer encodings, float64 timestamp, bin8 data). The decoder is hand-written,
// bounded and allocation-free (msgpack-c's unpacker allocates zones; the control loop must not
// allocate): it accepts every datagram python-can sends and rejects, with a reason, what
// python-can's recv() rejects (garbage, unknown keys, data as str, dlc != len(data), ids out
// of range, trailing bytes), plus a few things python-can accepts but the arm's bus never
// carries (remote and error frames, FD lengths that are not DLC codes, duplicate keys,
// non-bool flags, non-bin data): docs/can.md.

#include <cstddef>
#include <cstdint>
#include <string>

#include "drivers/can/bus_timing.hpp"
#include "drivers/can/can_bus.hpp"
#include "drivers/can/can_frame.hpp"
#include "drivers/can/posix_can_bus.hpp"

namespace flexarm::can {

inline constexpr const char* kDefaultGroup = "239.74.163.2";
inline constexpr std::uint16_t kDefaultPort = 43113;
// python-can's receive buffer: larger datagrams are cut there (and then rejected).
inline constexpr std::size_t kMaxDatagramSize = 4096;
// Encoded size of a 64-byte FD frame with a channel name of up to 63 bytes fits in this.
inline constexpr std::size_t kMaxEncodedFrameSize = 320;

enum class DatagramError : std::uint8_t {
  kNone = 0,
  kTruncated,         // the datagram ends inside a msgpack item (also: empty datagram)
  kInvalidMsgpack,    // reserved byte 0xC1, or a str that is not UTF-8
  kNotAMap,           // the top-level item is not a map
  kTrailingBytes,     // bytes after the map
  kKeyNotString,      // a map key that is not a str
  kUnknownKey,        // a key that is not an argument of can.Message
  kDuplicateKey,      // a key twice (python-can keeps the last; rejected here)
  kBadType,           // a known key with a value of the wrong type (e.g. data as str, is_fd as int)
  kIdOutOfRange,      // negative id, standard id > 0x7FF or extended id > 0x1FFFFFFF
  kDlcMismatch,       // dlc != len(data), or a negative dlc
  kTooLong,           // more than 8 data bytes (classical) or 64 (FD)
  kFlagsWithoutFd,    // bitrate_switch or error_state_indicator on a classical frame
  kRemoteFrame,       // remote frames: valid for python-can, never used on the arm's bus
  kErrorFrame,        // error frames: likewise
  kInvalidFdLength,   // FD length that is no DLC code (e.g. 13): python-can accepts it, no controller sends it
  kOversize,          // datagram larger than kMaxDatagramSize (set by the socket layer)
};
inline constexpr int kDatagramErrorCount = 17;
const char* to_string(DatagramError e);

// Writes frame f as python-can's datagram; returns its size, or 0 if cap is too small or f is
// invalid (length beyond 8/64, id out of range). channel: nullptr for nil.
std::size_t encode_datagram(const CanFrame& f, double timestamp_s, const char* channel, std::uint8_t* out,
                            std::size_t cap);
// Reads one datagram into f; kNone on success (f untouched otherwise is not guaranteed).
DatagramError decode_datagram(const std::uint8_t* in, std::size_t n, CanFrame& f);

struct UdpMulticastConfig {
  std::string group = kDefaultGroup;  // IPv4 multicast group (224.0.0.0/4)
  std::uint16_t port = kDefaultPort;
  // IP_MULTICAST_TTL. 0 (default): datagrams never leave this host (or network namespace);
  // python-can uses 1. Loopback delivery to the other members on this host works with 0.
  int ttl = 0;
  bool loopback = true;             // IP_MULTICAST_LOOP: members on this host receive our frames
  std::string interface_address;    // IPv4 address of the interface to send and join on; empty: default
  std::string channel_name;         // the "channel" value sent; empty: nil (as python-can sends)
  int receive_buffer_bytes = 0;     // SO_RCVBUF; 0: the system default
  // Pace send() to the bit rate: each frame leaves when the (locally modelled) bus has carried
  // the previous ones, worst-case stuffing, and arrives at the end of its frame time.
  bool pace = false;
  BitRates rates{};
};

struct UdpMulticastCounters {
  std::uint64_t datagrams = 0;                            // datagrams read from the socket
  std::uint64_t by_error[kDatagramErrorCount] = {};       // rejected datagrams per reason (index 0 unused)
  std::uint64_t rejected(DatagramError e) const { return by_error[static_cast<int>(e)]; }
};

class UdpMulticastCanBus final : public PosixCanBus {
 public:
  UdpMulticastCanBus() : PosixCanBus("udp_multicast", "recvmsg") {}

  // Opens the socket: SO_REUSEADDR/SO_REUSEPORT, bound to port, member of group (as python-can).
  bool open(const UdpMulticastConfig& cfg, std::string& error);

  bool send(const CanFrame& frame) override;

  const UdpMulticastCounters& counters() const { return counters_; }
  DatagramError last_reject() const { return last_reject_; }
  const BusPacer& pacer() const { return pacer_; }

 private:
  ReadResult read_frame(CanFrame& frame) override;

  UdpMulticastConfig cfg_{};
  std::uint32_t group_be_ = 0;  // network byte order
  UdpMulticastCounters counters_{};
  DatagramError last_reject_ = DatagramError::kNone;
  BusPacer pacer_{};
  std::uint8_t rx_[kMaxDatagramSize + 1] = {};
  std::uint8_t tx_[kMaxEncodedFrameSize] = {};
};

}  // namespace flexarm::can
