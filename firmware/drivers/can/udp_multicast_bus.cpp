#include "drivers/can/udp_multicast_bus.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>

namespace flexarm::can {
namespace {

// --- msgpack writer -------------------------------------------------------------------------

class Writer {
 public:
  Writer(std::uint8_t* out, std::size_t cap) : p_(out), cap_(cap) {}
  bool ok() const { return ok_; }
  std::size_t size() const { return n_; }

  void byte(std::uint8_t b) {
    if (n_ >= cap_) {
      ok_ = false;
      return;
    }
    p_[n_++] = b;
  }
  void be(std::uint64_t v, int bytes) {
    for (int i = bytes - 1; i >= 0; --i) byte(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void str(const char* s, std::size_t len) {
    if (len < 32) {
      byte(static_cast<std::uint8_t>(0xA0u | len));
    } else if (len < 256) {
      byte(0xD9);
      byte(static_cast<std::uint8_t>(len));
    } else {
      ok_ = false;
      return;
    }
    for (std::size_t i = 0; i < len; ++i) byte(static_cast<std::uint8_t>(s[i]));
  }
  void key(const char* s) { str(s, std::strlen(s)); }
  void boolean(bool b) { byte(b ? 0xC3 : 0xC2); }
  void nil() { byte(0xC0); }
  void uint(std::uint64_t v) {  // msgpack-python's choice: the smallest encoding
    if (v < 128) {
      byte(static_cast<std::uint8_t>(v));
    } else if (v <= 0xFF) {
      byte(0xCC);
      be(v, 1);
    } else if (v <= 0xFFFF) {
      byte(0xCD);
      be(v, 2);
    } else if (v <= 0xFFFFFFFFu) {
      byte(0xCE);
      be(v, 4);
    } else {
      byte(0xCF);
      be(v, 8);
    }
  }
  void float64(double d) {
    std::uint64_t bits;
    std::memcpy(&bits, &d, sizeof bits);
    byte(0xCB);
    be(bits, 8);
  }
  void bin(const std::uint8_t* d, std::size_t len) {
    byte(0xC4);  // len <= 64 here
    byte(static_cast<std::uint8_t>(len));
    for (std::size_t i = 0; i < len; ++i) byte(d[i]);
  }

 private:
  std::uint8_t* p_;
  std::size_t cap_;
  std::size_t n_ = 0;
  bool ok_ = true;
};

// --- msgpack reader -------------------------------------------------------------------------

enum class Kind { kNil, kBool, kUint, kNegInt, kFloat, kStr, kBin, kArray, kMap, kExt };

struct Item {
  Kind kind = Kind::kNil;
  bool b = false;
  std::uint64_t u = 0;         // kUint value; kNegInt: the value as two's complement
  const std::uint8_t* p = nullptr;  // kStr / kBin / kExt payload
  std::uint64_t len = 0;       // kStr / kBin / kExt bytes; kArray items; kMap pairs
};

bool valid_utf8(const std::uint8_t* s, std::uint64_t n) {
  std::uint64_t i = 0;
  while (i < n) {
    const std::uint8_t c = s[i];
    std::uint64_t extra;
    std::uint32_t cp;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0u) == 0xC0u) {
      extra = 1;
      cp = c & 0x1Fu;
    } else if ((c & 0xF0u) == 0xE0u) {
      extra = 2;
      cp = c & 0x0Fu;
    } else if ((c & 0xF8u) == 0xF0u) {
      extra = 3;
      cp = c & 0x07u;
    } else {
      return false;
    }
    if (n - i <= extra) return false;
    for (std::uint64_t k = 1; k <= extra; ++k) {
      if ((s[i + k] & 0xC0u) != 0x80u) return false;
      cp = (cp << 6) | (s[i + k] & 0x3Fu);
    }
    if ((extra == 1 && cp < 0x80) || (extra == 2 && cp < 0x800) || (extra == 3 && cp < 0x10000) || cp > 0x10FFFF ||
        (cp >= 0xD800 && cp <= 0xDFFF))
      return false;
    i += extra + 1;
  }
  return true;
}

class Reader {
 public:
  Reader(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
  std::size_t remaining() const { return n_ - pos_; }

  // Reads the header of the next item (a str/bin/ext payload is consumed too).
  DatagramError next(Item& it) {
    std::uint8_t t;
    if (!u8(t)) return DatagramError::kTruncated;
    if (t <= 0x7F) return set_uint(it, t);
    if (t >= 0xE0) {
      it.kind = Kind::kNegInt;
      it.u = static_cast<std::uint64_t>(static_cast<std::int64_t>(static_cast<std::int8_t>(t)));
      return DatagramError::kNone;
    }
    if (t >= 0x80 && t <= 0x8F) return container(it, Kind::kMap, t & 0x0Fu);
    if (t >= 0x90 && t <= 0x9F) return container(it, Kind::kArray, t & 0x0Fu);
    if (t >= 0xA0 && t <= 0xBF) return payload(it, Kind::kStr, t & 0x1Fu);
    std::uint64_t v = 0;
    switch (t) {
      case 0xC0: it.kind = Kind::kNil; return DatagramError::kNone;
      case 0xC1: return DatagramError::kInvalidMsgpack;
      case 0xC2: case 0xC3:
        it.kind = Kind::kBool;
        it.b = t == 0xC3;
        return DatagramError::kNone;
      case 0xC4: case 0xC5: case 0xC6:
        if (!be(v, 1 << (t - 0xC4))) return DatagramError::kTruncated;
        return payload(it, Kind::kBin, v);
      case 0xC7: case 0xC8: case 0xC9:
        if (!be(v, 1 << (t - 0xC7))) return DatagramError::kTruncated;
        return payload(it, Kind::kExt, v + 1);  // type byte + data
      case 0xCA: case 0xCB:
        if (!be(v, t == 0xCA ? 4 : 8)) return DatagramError::kTruncated;
        it.kind = Kind::kFloat;
        return DatagramError::kNone;
      case 0xCC: case 0xCD: case 0xCE: case 0xCF:
        if (!be(v, 1 << (t - 0xCC))) return DatagramError::kTruncated;
        return set_uint(it, v);
      case 0xD0: case 0xD1: case 0xD2: case 0xD3: {
        const int bytes = 1 << (t - 0xD0);
        if (!be(v, bytes)) return DatagramError::kTruncated;
        if (bytes < 8 && (v >> (8 * bytes - 1)) != 0) v |= ~std::uint64_t{0} << (8 * bytes);  // sign-extend
        if ((v >> 63) == 0) return set_uint(it, v);
        it.kind = Kind::kNegInt;
        it.u = v;
        return DatagramError::kNone;
      }
      case 0xD4: case 0xD5: case 0xD6: case 0xD7: case 0xD8:
        return payload(it, Kind::kExt, 1 + (std::uint64_t{1} << (t - 0xD4)));
      case 0xD9: case 0xDA: case 0xDB:
        if (!be(v, 1 << (t - 0xD9))) return DatagramError::kTruncated;
        return payload(it, Kind::kStr, v);
      case 0xDC: case 0xDD:
        if (!be(v, t == 0xDC ? 2 : 4)) return DatagramError::kTruncated;
        return container(it, Kind::kArray, v);
      case 0xDE: case 0xDF:
        if (!be(v, t == 0xDE ? 2 : 4)) return DatagramError::kTruncated;
        return container(it, Kind::kMap, v);
      default: return DatagramError::kInvalidMsgpack;  // unreachable: every byte is covered above
    }
  }

  // Skips one complete value (nested containers included) without recursion.
  DatagramError skip() {
    std::uint64_t pending = 1;
    while (pending > 0) {
      if (pending > remaining()) return DatagramError::kTruncated;  // every item takes >= 1 byte
      Item it;
      const DatagramError e = next(it);
      if (e != DatagramError::kNone) return e;
      --pending;
      if (it.kind == Kind::kArray) pending += it.len;
      if (it.kind == Kind::kMap) pending += 2 * it.len;
    }
    return DatagramError::kNone;
  }

 private:
  bool u8(std::uint8_t& b) {
    if (pos_ >= n_) return false;
    b = p_[pos_++];
    return true;
  }
  bool be(std::uint64_t& v, int bytes) {
    if (remaining() < static_cast<std::size_t>(bytes)) return false;
    v = 0;
    for (int i = 0; i < bytes; ++i) v = (v << 8) | p_[pos_++];
    return true;
  }
  static DatagramError set_uint(Item& it, std::uint64_t v) {
    it.kind = Kind::kUint;
    it.u = v;
    return DatagramError::kNone;
  }
  DatagramError payload(Item& it, Kind k, std::uint64_t len) {
    if (len > remaining()) return DatagramError::kTruncated;
    it.kind = k;
    it.p = p_ + pos_;
    it.len = len;
    pos_ += static_cast<std::size_t>(len);
    if (k == Kind::kStr && !valid_utf8(it.p, len)) return DatagramError::kInvalidMsgpack;
    return DatagramError::kNone;
  }
  static DatagramError container(Item& it, Kind k, std::uint64_t len) {
    it.kind = k;
    it.len = len;
    return DatagramError::kNone;
  }

  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t pos_ = 0;
};

// The keyword arguments of can.Message that a datagram may carry ("check" is passed by
// python-can itself, so a datagram carrying it fails there too).
enum Key : int {
  kTimestamp, kArbitrationId, kIsExtendedId, kIsRemoteFrame, kIsErrorFrame, kChannel, kDlc, kData, kIsFd,
  kBitrateSwitch, kErrorStateIndicator, kIsRx, kKeyCount
};
constexpr const char* kKeyNames[kKeyCount] = {
    "timestamp", "arbitration_id", "is_extended_id", "is_remote_frame", "is_error_frame", "channel",
    "dlc",       "data",           "is_fd",          "bitrate_switch",  "error_state_indicator", "is_rx"};

int find_key(const Item& k) {
  for (int i = 0; i < kKeyCount; ++i) {
    const std::size_t len = std::strlen(kKeyNames[i]);
    if (k.len == len && std::memcmp(k.p, kKeyNames[i], len) == 0) return i;
  }
  return -1;
}

// The can.Message arguments a datagram gives, with python-can's defaults for absent keys.
struct MessageArgs {
  std::uint64_t id = 0;
  bool extended = true, remote = false, error = false, fd = false, brs = false, esi = false;
  bool have_dlc = false;
  std::uint64_t dlc = 0;
  const std::uint8_t* data = nullptr;
  std::uint64_t data_len = 0;
};

// One value of a known key (not timestamp or channel, which are skipped) into a.
DatagramError read_arg(int key, const Item& v, MessageArgs& a) {
  switch (key) {
    case kArbitrationId:
      if (v.kind == Kind::kNegInt) return DatagramError::kIdOutOfRange;
      if (v.kind != Kind::kUint) return DatagramError::kBadType;
      a.id = v.u;
      return DatagramError::kNone;
    case kDlc:
      if (v.kind == Kind::kNil) return DatagramError::kNone;
      if (v.kind == Kind::kNegInt) return DatagramError::kDlcMismatch;
      if (v.kind != Kind::kUint) return DatagramError::kBadType;
      a.have_dlc = true;
      a.dlc = v.u;
      return DatagramError::kNone;
    case kData:
      if (v.kind == Kind::kNil) return DatagramError::kNone;
      if (v.kind != Kind::kBin) return DatagramError::kBadType;
      a.data = v.p;
      a.data_len = v.len;
      return DatagramError::kNone;
    default: break;  // the flags
  }
  if (v.kind != Kind::kBool) return DatagramError::kBadType;
  bool* flag = key == kIsExtendedId ? &a.extended
               : key == kIsRemoteFrame ? &a.remote
               : key == kIsErrorFrame ? &a.error
               : key == kIsFd ? &a.fd
               : key == kBitrateSwitch ? &a.brs
               : key == kErrorStateIndicator ? &a.esi
                                             : nullptr;  // is_rx: accepted, not used
  if (flag != nullptr) *flag = v.b;
  return DatagramError::kNone;
}

// The map's pairs (their count already checked against the bytes left) into a.
DatagramError read_args(Reader& r, std::uint64_t pairs, MessageArgs& a) {
  unsigned seen = 0;
  DatagramError e = DatagramError::kNone;
  for (std::uint64_t i = 0; i < pairs; ++i) {
    Item k;
    if ((e = r.next(k)) != DatagramError::kNone) return e;
    if (k.kind != Kind::kStr) return DatagramError::kKeyNotString;
    const int key = find_key(k);
    if (key < 0) return DatagramError::kUnknownKey;
    if ((seen & (1u << key)) != 0) return DatagramError::kDuplicateKey;
    seen |= 1u << key;
    if (key == kTimestamp || key == kChannel) {  // python-can replaces the timestamp; the channel is not used
      if ((e = r.skip()) != DatagramError::kNone) return e;
      continue;
    }
    Item v;
    if ((e = r.next(v)) != DatagramError::kNone) return e;
    if ((e = read_arg(key, v, a)) != DatagramError::kNone) return e;
  }
  return DatagramError::kNone;
}

// can.Message._check, in its order, then what the arm's bus does not carry. Settles
// data_len (remote frames) and dlc (absent: the data's length).
DatagramError check_args(MessageArgs& a) {
  if (a.remote && a.error) return DatagramError::kRemoteFrame;
  if (a.remote && a.fd) return DatagramError::kRemoteFrame;
  if (a.id > (a.extended ? kMaxExtendedId : kMaxStandardId)) return DatagramError::kIdOutOfRange;
  if (a.remote) a.data_len = 0;  // python-can drops the data of remote frames
  if (!a.have_dlc) a.dlc = a.data_len;
  if (a.dlc > (a.fd ? kFdMaxLen : kClassicMaxLen)) return DatagramError::kTooLong;
  if (!a.remote && a.dlc != a.data_len) return DatagramError::kDlcMismatch;
  if (!a.fd && (a.brs || a.esi)) return DatagramError::kFlagsWithoutFd;
  // Valid for python-can; not carried by the arm's bus.
  if (a.remote) return DatagramError::kRemoteFrame;
  if (a.error) return DatagramError::kErrorFrame;
  if (a.fd && !is_valid_fd_length(a.data_len)) return DatagramError::kInvalidFdLength;
  return DatagramError::kNone;
}

double realtime_s() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

}  // namespace

const char* to_string(DatagramError e) {
  switch (e) {
    case DatagramError::kNone: return "none";
    case DatagramError::kTruncated: return "truncated";
    case DatagramError::kInvalidMsgpack: return "invalid_msgpack";
    case DatagramError::kNotAMap: return "not_a_map";
    case DatagramError::kTrailingBytes: return "trailing_bytes";
    case DatagramError::kKeyNotString: return "key_not_string";
    case DatagramError::kUnknownKey: return "unknown_key";
    case DatagramError::kDuplicateKey: return "duplicate_key";
    case DatagramError::kBadType: return "bad_type";
    case DatagramError::kIdOutOfRange: return "id_out_of_range";
    case DatagramError::kDlcMismatch: return "dlc_mismatch";
    case DatagramError::kTooLong: return "too_long";
    case DatagramError::kFlagsWithoutFd: return "flags_without_fd";
    case DatagramError::kRemoteFrame: return "remote_frame";
    case DatagramError::kErrorFrame: return "error_frame";
    case DatagramError::kInvalidFdLength: return "invalid_fd_length";
    case DatagramError::kOversize: return "oversize";
  }
  return "?";
}

std::size_t encode_datagram(const CanFrame& f, double timestamp_s, const char* channel, std::uint8_t* out,
                            std::size_t cap) {
  if (f.len > (f.fd ? kFdMaxLen : kClassicMaxLen)) return 0;
  if (f.id > (f.extended ? kMaxExtendedId : kMaxStandardId)) return 0;
  Writer w(out, cap);
  w.byte(0x8B);  // map of 11, in python-can's order
  w.key("timestamp");
  w.float64(timestamp_s);
  w.key("arbitration_id");
  w.uint(f.id);
  w.key("is_extended_id");
  w.boolean(f.extended);
  w.key("is_remote_frame");
  w.boolean(false);
  w.key("is_error_frame");
  w.boolean(false);
  w.key("channel");
  if (channel == nullptr) {
    w.nil();
  } else {
    w.str(channel, std::strlen(channel));
  }
  w.key("dlc");
  w.uint(f.len);
  w.key("data");
  w.bin(f.data, f.len);
  w.key("is_fd");
  w.boolean(f.fd);
  w.key("bitrate_switch");
  w.boolean(f.fd && f.brs);
  w.key("error_state_indicator");
  w.boolean(f.fd && f.esi);
  return w.ok() ? w.size() : 0;
}

DatagramError decode_datagram(const std::uint8_t* in, std::size_t n, CanFrame& f) {
  Reader r(in, n);
  Item top;
  DatagramError e = r.next(top);
  if (e != DatagramError::kNone) return e;
  if (top.kind != Kind::kMap) return DatagramError::kNotAMap;
  if (top.len > r.remaining()) return DatagramError::kTruncated;
  MessageArgs a;
  if ((e = read_args(r, top.len, a)) != DatagramError::kNone) return e;
  if (r.remaining() != 0) return DatagramError::kTrailingBytes;
  if ((e = check_args(a)) != DatagramError::kNone) return e;
  f.id = static_cast<std::uint32_t>(a.id);
  f.extended = a.extended;
  f.fd = a.fd;
  f.brs = a.brs;
  f.esi = a.esi;
  f.len = static_cast<std::uint8_t>(a.data_len);
  if (a.data_len > 0) std::memcpy(f.data, a.data, static_cast<std::size_t>(a.data_len));
  return DatagramError::kNone;
}

// --- the socket ---------------------------------------------------------------------------------

bool UdpMulticastCanBus::open(const UdpMulticastConfig& cfg, std::string& error) {
  reset();
  cfg_ = cfg;
  counters_ = {};
  pacer_ = BusPacer(cfg.rates, Stuffing::kWorstCase);
  in_addr group{};
  if (inet_pton(AF_INET, cfg.group.c_str(), &group) != 1 || !IN_MULTICAST(ntohl(group.s_addr)))
    return fail_open("the group is not an IPv4 multicast address (224.0.0.0/4)", 0, error);
  group_be_ = group.s_addr;
  in_addr iface{};
  iface.s_addr = htonl(INADDR_ANY);
  if (!cfg.interface_address.empty() && inet_pton(AF_INET, cfg.interface_address.c_str(), &iface) != 1)
    return fail_open("interface_address is not an IPv4 address", 0, error);
  if (cfg.ttl < 0 || cfg.ttl > 255) return fail_open("ttl outside 0..255", 0, error);
  if (cfg.channel_name.size() > 63) return fail_open("channel_name longer than 63 bytes", 0, error);

  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) return fail_open("socket(AF_INET, SOCK_DGRAM)", errno, error);
  const int one = 1;
  if (setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0)
    return fail_open("SO_REUSEADDR", errno, error);
  if (setsockopt(fd_, SOL_SOCKET, SO_REUSEPORT, &one, sizeof one) != 0)
    return fail_open("SO_REUSEPORT", errno, error);
  if (cfg.receive_buffer_bytes > 0 &&
      setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &cfg.receive_buffer_bytes, sizeof cfg.receive_buffer_bytes) != 0)
    return fail_open("SO_RCVBUF", errno, error);
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_port = htons(cfg.port);
  local.sin_addr.s_addr = htonl(INADDR_ANY);
  if (bind(fd_, reinterpret_cast<const sockaddr*>(&local), sizeof local) != 0)
    return fail_open("bind", errno, error);
  ip_mreq mreq{};
  mreq.imr_multiaddr = group;
  mreq.imr_interface = iface;
  if (setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0)
    return fail_open("IP_ADD_MEMBERSHIP (no multicast route? run inside a namespace with "
                     "`ip route add 224.0.0.0/4 dev lo`)", errno, error);
  const int ttl = cfg.ttl;
  if (setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl) != 0)
    return fail_open("IP_MULTICAST_TTL", errno, error);
  const int loop = cfg.loopback ? 1 : 0;
  if (setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop) != 0)
    return fail_open("IP_MULTICAST_LOOP", errno, error);
  if (!cfg.interface_address.empty() && setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_IF, &iface, sizeof iface) != 0)
    return fail_open("IP_MULTICAST_IF", errno, error);
  last_error_[0] = '\0';
  return true;
}

bool UdpMulticastCanBus::send(const CanFrame& frame) {
  if (!check_open_for_send()) return false;
  const char* channel = cfg_.channel_name.empty() ? nullptr : cfg_.channel_name.c_str();
  const std::size_t n = encode_datagram(frame, realtime_s(), channel, tx_, sizeof tx_);
  if (n == 0) return send_failed("frame not encodable (length or id out of range)", 0);
  if (cfg_.pace) {
    const BusPacer::Slot slot = pacer_.reserve(format_of(frame), monotonic_ns());
    timespec until{};
    until.tv_sec = static_cast<time_t>(slot.end_ns / 1'000'000'000);
    until.tv_nsec = static_cast<long>(slot.end_ns % 1'000'000'000);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &until, nullptr) == EINTR) {
    }
  }
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(cfg_.port);
  to.sin_addr.s_addr = group_be_;
  ssize_t sent_bytes;
  do {
    sent_bytes = ::sendto(fd_, tx_, n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  } while (sent_bytes < 0 && errno == EINTR);
  if (sent_bytes != static_cast<ssize_t>(n)) return send_failed("sendto", sent_bytes < 0 ? errno : 0);
  count_sent();
  return true;
}

PosixCanBus::ReadResult UdpMulticastCanBus::read_frame(CanFrame& frame) {
  iovec iov{rx_, sizeof rx_};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT | MSG_TRUNC);
  if (n < 0) {
    if (errno == EINTR) return ReadResult::kRetry;
    return errno == EAGAIN || errno == EWOULDBLOCK ? ReadResult::kWouldBlock : ReadResult::kError;
  }
  ++counters_.datagrams;
  DatagramError e = DatagramError::kNone;
  if (static_cast<std::size_t>(n) > kMaxDatagramSize || (msg.msg_flags & MSG_TRUNC) != 0) {
    e = DatagramError::kOversize;
  } else {
    e = decode_datagram(rx_, static_cast<std::size_t>(n), frame);
  }
  if (e != DatagramError::kNone) {
    ++counters_.by_error[static_cast<int>(e)];
    last_reject_ = e;
    return ReadResult::kRejected;
  }
  return ReadResult::kFrame;
}

}  // namespace flexarm::can
