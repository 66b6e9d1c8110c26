// python-can's udp_multicast datagram (firmware/drivers/can/udp_multicast_bus.*): the encoder writes
// python-can's bytes, the decoder accepts what python-can sends and rejects (with a reason)
// what it rejects, without crashing on garbage; and the socket backend, where a multicast route
// exists (tests/py/test_can_interop.py runs these inside a private network namespace).

#include <arpa/inet.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <random>
#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "drivers/can/udp_multicast_bus.hpp"

namespace flexarm::can {
namespace {

using Bytes = std::vector<std::uint8_t>;

// python-can 4.6.1 pack_message(Message(timestamp=12.5, arbitration_id=0x182, is_extended_id=False,
// is_fd=True, bitrate_switch=True, data=bytes(range(12)))), msgpack 1.2.4.
const Bytes kPythonCanFd12 = {
    0x8B, 0xA9, 0x74, 0x69, 0x6D, 0x65, 0x73, 0x74, 0x61, 0x6D, 0x70, 0xCB, 0x40, 0x29, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0xAE, 0x61, 0x72, 0x62, 0x69, 0x74, 0x72, 0x61, 0x74, 0x69, 0x6F, 0x6E, 0x5F, 0x69, 0x64, 0xCD, 0x01, 0x82,
    0xAE, 0x69, 0x73, 0x5F, 0x65, 0x78, 0x74, 0x65, 0x6E, 0x64, 0x65, 0x64, 0x5F, 0x69, 0x64, 0xC2, 0xAF, 0x69, 0x73,
    0x5F, 0x72, 0x65, 0x6D, 0x6F, 0x74, 0x65, 0x5F, 0x66, 0x72, 0x61, 0x6D, 0x65, 0xC2, 0xAE, 0x69, 0x73, 0x5F, 0x65,
    0x72, 0x72, 0x6F, 0x72, 0x5F, 0x66, 0x72, 0x61, 0x6D, 0x65, 0xC2, 0xA7, 0x63, 0x68, 0x61, 0x6E, 0x6E, 0x65, 0x6C,
    0xC0, 0xA3, 0x64, 0x6C, 0x63, 0x0C, 0xA4, 0x64, 0x61, 0x74, 0x61, 0xC4, 0x0C, 0x00, 0x01, 0x02, 0x03, 0x04, 0x05,
    0x06, 0x07, 0x08, 0x09, 0x0A, 0x0B, 0xA5, 0x69, 0x73, 0x5F, 0x66, 0x64, 0xC3, 0xAE, 0x62, 0x69, 0x74, 0x72, 0x61,
    0x74, 0x65, 0x5F, 0x73, 0x77, 0x69, 0x74, 0x63, 0x68, 0xC3, 0xB5, 0x65, 0x72, 0x72, 0x6F, 0x72, 0x5F, 0x73, 0x74,
    0x61, 0x74, 0x65, 0x5F, 0x69, 0x6E, 0x64, 0x69, 0x63, 0x61, 0x74, 0x6F, 0x72, 0xC2};

// A small msgpack writer for hand-made (and malformed) datagrams.
struct Mp {
  Bytes b;
  Mp& map(std::size_t n) { return n < 16 ? raw(0x80 | n) : raw(0xDE).be(n, 2); }
  Mp& str(const std::string& s) {
    raw(0xA0 | s.size());
    for (char c : s) raw(static_cast<std::uint8_t>(c));
    return *this;
  }
  Mp& uint(std::uint64_t v) { return v < 128 ? raw(v) : raw(0xCF).be(v, 8); }
  Mp& neg(std::int8_t v) { return raw(static_cast<std::uint8_t>(v)); }
  Mp& boolean(bool v) { return raw(v ? 0xC3 : 0xC2); }
  Mp& nil() { return raw(0xC0); }
  Mp& f64(double d) {
    std::uint64_t u;
    std::memcpy(&u, &d, 8);
    return raw(0xCB).be(u, 8);
  }
  Mp& bin(const Bytes& d) {
    raw(0xC4).raw(d.size());
    b.insert(b.end(), d.begin(), d.end());
    return *this;
  }
  Mp& raw(std::uint64_t v) {
    b.push_back(static_cast<std::uint8_t>(v));
    return *this;
  }
  Mp& be(std::uint64_t v, int n) {
    for (int i = n - 1; i >= 0; --i) raw((v >> (8 * i)) & 0xFF);
    return *this;
  }
};

// The python-can map of a frame, keys in python-can's order, with a replaceable part.
Mp frame_map(std::uint32_t id, const Bytes& data, bool fd, bool ext = false) {
  Mp m;
  m.map(11).str("timestamp").f64(1.0).str("arbitration_id").uint(id).str("is_extended_id").boolean(ext);
  m.str("is_remote_frame").boolean(false).str("is_error_frame").boolean(false).str("channel").nil();
  m.str("dlc").uint(data.size()).str("data").bin(data).str("is_fd").boolean(fd);
  m.str("bitrate_switch").boolean(fd).str("error_state_indicator").boolean(false);
  return m;
}

DatagramError decode(const Bytes& b, CanFrame& f) { return decode_datagram(b.data(), b.size(), f); }
DatagramError decode(const Bytes& b) {
  CanFrame f;
  return decode(b, f);
}

TEST(CanUdpCodec, EncoderWritesPythonCansBytes) {
  CanFrame f;
  f.id = 0x182;
  f.fd = true;
  f.brs = true;
  f.len = 12;
  for (int i = 0; i < 12; ++i) f.data[i] = static_cast<std::uint8_t>(i);
  std::uint8_t out[kMaxEncodedFrameSize];
  const std::size_t n = encode_datagram(f, 12.5, nullptr, out, sizeof out);
  ASSERT_EQ(n, kPythonCanFd12.size());
  EXPECT_EQ(Bytes(out, out + n), kPythonCanFd12);
  EXPECT_EQ(encode_datagram(f, 12.5, nullptr, out, n - 1), 0u);  // too small a buffer
}

TEST(CanUdpCodec, DecodesPythonCansBytes) {
  CanFrame f;
  ASSERT_EQ(decode(kPythonCanFd12, f), DatagramError::kNone);
  EXPECT_EQ(f.id, 0x182u);
  EXPECT_FALSE(f.extended);
  EXPECT_TRUE(f.fd);
  EXPECT_TRUE(f.brs);
  EXPECT_FALSE(f.esi);
  ASSERT_EQ(f.len, 12);
  for (int i = 0; i < 12; ++i) EXPECT_EQ(f.data[i], i);
}

TEST(CanUdpCodec, RoundTripOfEveryLengthAndFlag) {
  std::uint8_t out[kMaxEncodedFrameSize];
  for (int fd = 0; fd < 2; ++fd) {
    for (std::uint8_t len = 0; len <= (fd ? 64 : 8); ++len) {
      if (fd && !is_valid_fd_length(len)) continue;
      for (int ext = 0; ext < 2; ++ext) {
        CanFrame f;
        f.id = ext ? 0x1ABCDEF0u : 0x7FFu;
        f.extended = ext != 0;
        f.fd = fd != 0;
        f.brs = fd != 0;
        f.esi = fd != 0 && len == 64;
        f.len = len;
        for (int i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(200 + i);
        const std::size_t n = encode_datagram(f, 3.25, ext ? "vcan-sil" : nullptr, out, sizeof out);
        ASSERT_GT(n, 0u);
        CanFrame g;
        ASSERT_EQ(decode_datagram(out, n, g), DatagramError::kNone) << int(len);
        EXPECT_EQ(g.id, f.id);
        EXPECT_EQ(g.extended, f.extended);
        EXPECT_EQ(g.fd, f.fd);
        EXPECT_EQ(g.brs, f.brs);
        EXPECT_EQ(g.esi, f.esi);
        ASSERT_EQ(g.len, f.len);
        EXPECT_EQ(std::memcmp(g.data, f.data, len), 0);
      }
    }
  }
  CanFrame bad;
  bad.len = 9;  // classical frame of 9 bytes: not encodable
  EXPECT_EQ(encode_datagram(bad, 0, nullptr, out, sizeof out), 0u);
  bad.len = 8;
  bad.id = 0x800;  // standard id out of range
  EXPECT_EQ(encode_datagram(bad, 0, nullptr, out, sizeof out), 0u);
}

TEST(CanUdpCodec, AcceptsWhatPythonCanAccepts) {
  CanFrame f;
  // Keys in another order, timestamp of any type (python-can replaces it), channel str or int.
  Mp a;
  a.map(5).str("data").bin({1, 2}).str("is_extended_id").boolean(false).str("arbitration_id").uint(0x80);
  a.str("timestamp").str("whenever").str("channel").uint(3);
  ASSERT_EQ(decode(a.b, f), DatagramError::kNone);
  EXPECT_EQ(f.id, 0x80u);
  EXPECT_EQ(f.len, 2);
  EXPECT_FALSE(f.fd);
  // Missing keys take can.Message's defaults: extended id, no data.
  Mp b;
  b.map(1).str("arbitration_id").uint(0x12345);
  ASSERT_EQ(decode(b.b, f), DatagramError::kNone);
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.id, 0x12345u);
  EXPECT_EQ(f.len, 0);
  // dlc nil: the length of the data; is_rx is a Message argument too; a nested timestamp is skipped.
  Mp c;
  c.map(5).str("arbitration_id").uint(5).str("is_extended_id").boolean(false).str("dlc").nil();
  c.str("data").bin({9, 9, 9}).str("is_rx").boolean(true);
  ASSERT_EQ(decode(c.b, f), DatagramError::kNone);
  EXPECT_EQ(f.len, 3);
  Mp d;
  d.map(2).str("timestamp").raw(0x92).map(1).str("x").uint(1).raw(0x91).nil().str("arbitration_id").uint(1);
  EXPECT_EQ(decode(d.b, f), DatagramError::kNone);
  // An empty map is can.Message(): extended id 0, no data.
  EXPECT_EQ(decode(Mp().map(0).b, f), DatagramError::kNone);
}

TEST(CanUdpCodec, RejectsWhatPythonCanRejects) {
  const Bytes d8 = {1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_EQ(decode(Bytes{}), DatagramError::kTruncated);
  EXPECT_EQ(decode(Bytes{0x01, 0x02, 0x03}), DatagramError::kNotAMap);  // garbage: an int and trailing bytes
  EXPECT_EQ(decode(Bytes{0xC1}), DatagramError::kInvalidMsgpack);
  EXPECT_EQ(decode(Mp().raw(0x93).uint(1).uint(2).uint(3).b), DatagramError::kNotAMap);
  // Unknown keys, data as str, dlc mismatch, ids out of range, flags on classical frames.
  Mp unknown = frame_map(0x80, d8, false);
  unknown.b[0] = 0x8C;
  unknown.str("priority").uint(1);
  EXPECT_EQ(decode(unknown.b), DatagramError::kUnknownKey);
  Mp check;
  check.map(1).str("check").boolean(true);
  EXPECT_EQ(decode(check.b), DatagramError::kUnknownKey);
  Mp as_str;
  as_str.map(3).str("arbitration_id").uint(0x80).str("is_extended_id").boolean(false).str("data").str("abcdefgh");
  EXPECT_EQ(decode(as_str.b), DatagramError::kBadType);
  Mp dlc;
  dlc.map(4).str("arbitration_id").uint(0x80).str("is_extended_id").boolean(false).str("dlc").uint(7).str("data").bin(d8);
  EXPECT_EQ(decode(dlc.b), DatagramError::kDlcMismatch);
  Mp neg_dlc;
  neg_dlc.map(2).str("dlc").neg(-1).str("data").bin({});
  EXPECT_EQ(decode(neg_dlc.b), DatagramError::kDlcMismatch);
  EXPECT_EQ(decode(frame_map(0x800, d8, false).b), DatagramError::kIdOutOfRange);
  EXPECT_EQ(decode(frame_map(0x20000000, d8, false, true).b), DatagramError::kIdOutOfRange);
  Mp neg_id;
  neg_id.map(1).str("arbitration_id").neg(-5);
  EXPECT_EQ(decode(neg_id.b), DatagramError::kIdOutOfRange);
  EXPECT_EQ(decode(frame_map(0x80, Bytes(9, 0), false).b), DatagramError::kTooLong);
  EXPECT_EQ(decode(frame_map(0x80, Bytes(65, 0), true).b), DatagramError::kTooLong);
  Mp brs;
  brs.map(3).str("arbitration_id").uint(1).str("is_fd").boolean(false).str("bitrate_switch").boolean(true);
  EXPECT_EQ(decode(brs.b), DatagramError::kFlagsWithoutFd);
  Mp key_int;
  key_int.map(1).uint(1).uint(2);
  EXPECT_EQ(decode(key_int.b), DatagramError::kKeyNotString);
  Bytes bad_utf8 = Mp().map(1).b;
  bad_utf8.insert(bad_utf8.end(), {0xA2, 0xC3, 0x28, 0x01});  // key "\xC3(" is not UTF-8
  EXPECT_EQ(decode(bad_utf8), DatagramError::kInvalidMsgpack);
  Bytes trailing = frame_map(0x80, d8, false).b;
  trailing.push_back(0x00);
  EXPECT_EQ(decode(trailing), DatagramError::kTrailingBytes);
  Mp remote_error;
  remote_error.map(2).str("is_remote_frame").boolean(true).str("is_error_frame").boolean(true);
  EXPECT_EQ(decode(remote_error.b), DatagramError::kRemoteFrame);
}

TEST(CanUdpCodec, RejectsWhatTheArmsBusNeverCarries) {
  // Valid for python-can, refused here (documented in docs/can.md).
  Mp remote;
  remote.map(3).str("arbitration_id").uint(0x80).str("is_remote_frame").boolean(true).str("dlc").uint(2);
  EXPECT_EQ(decode(remote.b), DatagramError::kRemoteFrame);
  Mp error;
  error.map(1).str("is_error_frame").boolean(true);
  EXPECT_EQ(decode(error.b), DatagramError::kErrorFrame);
  EXPECT_EQ(decode(frame_map(0x80, Bytes(13, 0), true).b), DatagramError::kInvalidFdLength);
  Mp dup;
  dup.map(2).str("arbitration_id").uint(1).str("arbitration_id").uint(2);
  EXPECT_EQ(decode(dup.b), DatagramError::kDuplicateKey);
  Mp int_flag;
  int_flag.map(1).str("is_fd").uint(1);
  EXPECT_EQ(decode(int_flag.b), DatagramError::kBadType);
  Mp float_id;
  float_id.map(1).str("arbitration_id").f64(5.0);
  EXPECT_EQ(decode(float_id.b), DatagramError::kBadType);
  Mp list_data;
  list_data.map(1).str("data").raw(0x92).uint(1).uint(2);
  EXPECT_EQ(decode(list_data.b), DatagramError::kBadType);
}

TEST(CanUdpCodec, EveryTruncationIsRejected) {
  for (std::size_t n = 0; n < kPythonCanFd12.size(); ++n) {
    CanFrame f;
    EXPECT_NE(decode_datagram(kPythonCanFd12.data(), n, f), DatagramError::kNone) << n;
  }
}

TEST(CanUdpCodec, GarbageNeverCrashesAndDecodedFramesAreValid) {
  std::mt19937 rng(20240611);
  std::uniform_int_distribution<int> byte(0, 255);
  std::size_t accepted = 0;
  for (int trial = 0; trial < 200000; ++trial) {
    Bytes b;
    if (trial % 2 == 0) {  // random bytes
      b.resize(static_cast<std::size_t>(byte(rng)) % 80);
      for (auto& x : b) x = static_cast<std::uint8_t>(byte(rng));
    } else {  // a valid datagram with a few bytes changed, inserted or dropped
      b = kPythonCanFd12;
      const int edits = 1 + byte(rng) % 4;
      for (int e = 0; e < edits && !b.empty(); ++e) {
        const std::size_t at = static_cast<std::size_t>(byte(rng)) % b.size();
        switch (byte(rng) % 3) {
          case 0: b[at] = static_cast<std::uint8_t>(byte(rng)); break;
          case 1: b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), static_cast<std::uint8_t>(byte(rng))); break;
          default: b.erase(b.begin() + static_cast<std::ptrdiff_t>(at)); break;
        }
      }
    }
    CanFrame f;
    if (decode(b, f) == DatagramError::kNone) {
      ++accepted;
      ASSERT_LE(f.len, f.fd ? 64 : 8);
      ASSERT_LE(f.id, f.extended ? kMaxExtendedId : kMaxStandardId);
      if (f.fd) {
        ASSERT_TRUE(is_valid_fd_length(f.len));
      }
    }
  }
  EXPECT_GT(accepted, 0u);  // some single-byte edits (e.g. in the data) stay valid
}

TEST(CanUdpCodec, ErrorNames) {
  EXPECT_STREQ(to_string(DatagramError::kUnknownKey), "unknown_key");
  EXPECT_STREQ(to_string(DatagramError::kDlcMismatch), "dlc_mismatch");
  EXPECT_STREQ(to_string(DatagramError::kOversize), "oversize");
  for (int i = 0; i < kDatagramErrorCount; ++i) EXPECT_STRNE(to_string(static_cast<DatagramError>(i)), "?");
}

// --- the socket ------------------------------------------------------------------------------

constexpr std::uint16_t kTestPort = 43201;

UdpMulticastConfig test_config() {
  UdpMulticastConfig c;
  c.port = kTestPort;
  return c;
}

// Only inside a private network namespace whose sole interface is lo (as tests/py/test_can_interop.py
// sets up with `unshare -n`): nothing these tests send can then leave the namespace.
std::string socket_problem() {
  struct if_nameindex* ifs = if_nameindex();
  std::string others;
  for (struct if_nameindex* i = ifs; i != nullptr && i->if_index != 0; ++i)
    if (std::strcmp(i->if_name, "lo") != 0) others += std::string(" ") + i->if_name;
  if (ifs != nullptr) if_freenameindex(ifs);
  if (!others.empty()) return "not a private network namespace: interfaces" + others;
  UdpMulticastCanBus probe;
  std::string err;
  if (!probe.open(test_config(), err)) return err;
  CanFrame f;
  f.id = 0x7EF;
  if (!probe.send(f)) return probe.last_error();
  return "";
}

#define SKIP_WITHOUT_MULTICAST()                                                                           \
  do {                                                                                                     \
    const std::string why = socket_problem();                                                              \
    if (!why.empty()) {                                                                                    \
      GTEST_SKIP() << "no IPv4 multicast here (" << why                                                    \
                   << "); tests/py/test_can_interop.py runs these inside `unshare -n` with lo multicast";   \
    }                                                                                                      \
  } while (0)

TEST(UdpMulticastBusSocket, FramesReachTheOtherMembersAndTheSender) {
  SKIP_WITHOUT_MULTICAST();
  UdpMulticastCanBus a, b;
  std::string err;
  ASSERT_TRUE(a.open(test_config(), err)) << err;
  ASSERT_TRUE(b.open(test_config(), err)) << err;
  CanFrame f;
  f.id = 0x182;
  f.fd = true;
  f.brs = true;
  f.len = 12;
  for (int i = 0; i < 12; ++i) f.data[i] = static_cast<std::uint8_t>(i * 3);
  ASSERT_TRUE(a.send(f)) << a.last_error();
  CanFrame g;
  ASSERT_EQ(b.recv(g, 1'000'000), RecvStatus::kFrame) << b.last_error();
  EXPECT_EQ(g.id, f.id);
  EXPECT_TRUE(g.fd && g.brs);
  ASSERT_EQ(g.len, 12);
  EXPECT_EQ(std::memcmp(g.data, f.data, 12), 0);
  ASSERT_EQ(a.recv(g, 1'000'000), RecvStatus::kFrame);  // multicast loopback: the sender hears itself
  a.ignore_id(0x182);
  ASSERT_TRUE(a.send(f));
  EXPECT_EQ(a.recv(g, 100'000), RecvStatus::kTimeout);  // own id filtered
  EXPECT_EQ(a.stats().filtered, 1u);
  EXPECT_EQ(b.recv(g, 1'000'000), RecvStatus::kFrame);
  EXPECT_EQ(a.stats().frames_sent, 2u);
  EXPECT_EQ(b.stats().frames_received, 2u);
}

TEST(UdpMulticastBusSocket, TimeoutIsHonoured) {
  SKIP_WITHOUT_MULTICAST();
  UdpMulticastCanBus a;
  std::string err;
  ASSERT_TRUE(a.open(test_config(), err)) << err;
  CanFrame g;
  while (a.recv(g, 0) == RecvStatus::kFrame) {
  }
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(a.recv(g, 20'000), RecvStatus::kTimeout);
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(dt, 0.019);
  EXPECT_LT(dt, 0.5);
  EXPECT_EQ(a.recv(g, 0), RecvStatus::kTimeout);
}

TEST(UdpMulticastBusSocket, MalformedDatagramsAreRejectedAndCounted) {
  SKIP_WITHOUT_MULTICAST();
  UdpMulticastCanBus rx;
  std::string err;
  ASSERT_TRUE(rx.open(test_config(), err)) << err;
  const int raw = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(raw, 0);
  const int ttl = 0;  // never beyond this host
  ASSERT_EQ(setsockopt(raw, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl), 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(kTestPort);
  inet_pton(AF_INET, kDefaultGroup, &to.sin_addr);
  auto send_raw = [&](const Bytes& b) {
    ASSERT_EQ(::sendto(raw, b.data(), b.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to),
              static_cast<ssize_t>(b.size()));
  };
  Mp unknown = frame_map(0x80, {1}, false);
  unknown.b[0] = 0x8C;
  unknown.str("x").uint(1);
  send_raw({0xDE, 0xAD, 0xBE, 0xEF});
  send_raw(unknown.b);
  send_raw(Mp().map(2).str("arbitration_id").uint(1).str("data").str("text").b);
  send_raw(Bytes(5000, 0x80));  // larger than python-can's buffer
  send_raw(kPythonCanFd12);
  CanFrame g;
  ASSERT_EQ(rx.recv(g, 1'000'000), RecvStatus::kFrame);
  EXPECT_EQ(g.id, 0x182u);
  EXPECT_EQ(rx.counters().datagrams, 5u);
  EXPECT_EQ(rx.stats().rejected, 4u);
  EXPECT_EQ(rx.counters().rejected(DatagramError::kNotAMap) + rx.counters().rejected(DatagramError::kTruncated), 1u);
  EXPECT_EQ(rx.counters().rejected(DatagramError::kUnknownKey), 1u);
  EXPECT_EQ(rx.counters().rejected(DatagramError::kBadType), 1u);
  EXPECT_EQ(rx.counters().rejected(DatagramError::kOversize), 1u);
  ::close(raw);
}

// A flood of garbage: recv() returns at its deadline (checked after every rejected read) and,
// whatever the timeout, after PosixCanBus::kMaxDiscardedPerRecv rejected reads; the frame after
// the flood is returned behind what is left of it.
TEST(UdpMulticastBusSocket, AFloodOfGarbageEndsRecvAtItsBound) {
  SKIP_WITHOUT_MULTICAST();
  UdpMulticastCanBus rx;
  std::string err;
  ASSERT_TRUE(rx.open(test_config(), err)) << err;
  const int raw = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(raw, 0);
  const int ttl = 0;  // never beyond this host
  ASSERT_EQ(setsockopt(raw, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl), 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(kTestPort);
  inet_pton(AF_INET, kDefaultGroup, &to.sin_addr);
  std::atomic<bool> done{false};
  std::atomic<long> sent{0};
  std::thread flooder([&] {
    const std::uint8_t junk[] = {0x81, 0xA4, 'j', 'u', 'n', 'k'};
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(400);
    while (!done && std::chrono::steady_clock::now() < until)
      if (::sendto(raw, junk, sizeof junk, 0, reinterpret_cast<sockaddr*>(&to), sizeof to) > 0) ++sent;
  });
  while (sent < 2000) std::this_thread::yield();
  CanFrame g;
  const auto t0 = std::chrono::steady_clock::now();
  const RecvStatus r = rx.recv(g, 20'000);
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r, RecvStatus::kTimeout);
  EXPECT_LT(dt, 0.1);
  const std::uint64_t before = rx.stats().rejected;
  EXPECT_EQ(rx.recv(g, -1), RecvStatus::kTimeout);  // "forever", yet bounded by the count
  EXPECT_LE(rx.stats().rejected - before, static_cast<std::uint64_t>(PosixCanBus::kMaxDiscardedPerRecv));
  EXPECT_GT(rx.stats().rejected, 0u);
  done = true;
  flooder.join();
  ASSERT_EQ(::sendto(raw, kPythonCanFd12.data(), kPythonCanFd12.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to),
            static_cast<ssize_t>(kPythonCanFd12.size()));
  bool got = false;
  for (int i = 0; i < 10000 && !got; ++i) got = rx.recv(g, 100'000) == RecvStatus::kFrame;
  EXPECT_TRUE(got);
  ::close(raw);
}

TEST(UdpMulticastBusSocket, PacedSendTakesTheFramesBusTime) {
  SKIP_WITHOUT_MULTICAST();
  UdpMulticastConfig c = test_config();
  c.pace = true;
  c.rates = BitRates{1'000'000, 1'000'000};
  UdpMulticastCanBus a;
  std::string err;
  ASSERT_TRUE(a.open(c, err)) << err;
  CanFrame f;
  f.id = 0x100;
  f.len = 8;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(a.send(f));
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(dt, 20 * 135e-6);  // 20 classical 8-byte frames, worst case 135 us each at 1 Mbit/s
  EXPECT_EQ(a.pacer().frames(), 20u);
}

TEST(UdpMulticastBusSocket, OpenRejectsABadGroup) {
  UdpMulticastConfig c = test_config();
  c.group = "10.0.0.1";
  UdpMulticastCanBus a;
  std::string err;
  EXPECT_FALSE(a.open(c, err));
  EXPECT_NE(err.find("multicast"), std::string::npos) << err;
  EXPECT_FALSE(a.is_open());
  CanFrame f;
  EXPECT_FALSE(a.send(f));
  EXPECT_EQ(a.recv(f, 0), RecvStatus::kError);
}

}  // namespace
}  // namespace flexarm::can
