// Fuzz harness: the arm's CAN bus traffic as the flight computer and the actuator nodes receive
// it: the generated codec behind the E2E checks, the frame assemblers and the flight
// computer's real CanLink (docs/can.md).
//
// Input: byte 0 selects the profile (bit 0: classical, else FD); then frames, each
//   id (2 bytes, little endian, 11 bits) | flags (bit 0 FD, bit 1 BRS, bit 2 ESI) | len | data
// (a frame the bus could not carry, e.g. 9 bytes classical, is dropped as the backends drop it;
// a truncated last frame is ignored). tests/fuzz/make_corpus.py writes real runs' frames so.
//
// A SYNC frame (its id and a decodable SYNC) delimits the ticks: the flight computer runs
// begin_tick(k) (its own SYNC goes to the bus, discarded), collect() over the frames up to the
// next SYNC (its scripted bus ends the tick with a bus error there; the tick's input is the
// link's sample and age), and send() of a command, with k counted from the first SYNC's tick as the flight computer counts. Every frame
// also reaches the actuator nodes' CommandAssembler, which begins a tick on each SYNC that
// passes E2E, as CanArmNodes does.
//
// Properties: a sample the link calls complete is of tick k, at t_k = k / rate, and passes
// validate_sample unless a value is not finite (NaN and Inf travel in FD frames); a complete
// command is of its SYNC's tick; the assemblers never accept more frames than were delivered.
// Accepted: at least one complete valid sample at the flight computer and one complete command
// at the nodes.

#include <cmath>
#include <cstring>

#include "drivers/can/can_bus.hpp"
#include "drivers/can/can_messages.hpp"
#include "fsw/can_link.hpp"
#include "fsw/sample_validation.hpp"
#include "fuzz_target.hpp"
#include "platform/clock.hpp"

namespace flexarm::fuzz {
namespace {

constexpr std::size_t kMaxFrames = 4096;
constexpr std::int64_t kMaxTick = std::int64_t{1} << 40;  // far beyond any run, no overflow of tick arithmetic

// The frames of the input; parse() drops those no backend would deliver.
struct Script {
  can::Profile profile = can::Profile::kFd;
  can::CanFrame frames[kMaxFrames];
  std::size_t n = 0;

  void parse(const std::uint8_t* d, std::size_t size) {
    n = 0;
    if (size == 0) return;
    profile = (d[0] & 1u) != 0 ? can::Profile::kClassic : can::Profile::kFd;
    std::size_t i = 1;
    while (i + 4 <= size && n < kMaxFrames) {
      can::CanFrame f;
      f.id = static_cast<std::uint32_t>(d[i] | (d[i + 1] << 8)) & can::kMaxStandardId;
      const std::uint8_t flags = d[i + 2];
      const std::size_t len = d[i + 3];
      i += 4;
      if (i + len > size) break;
      f.fd = (flags & 1u) != 0;
      f.brs = f.fd && (flags & 2u) != 0;
      f.esi = f.fd && (flags & 4u) != 0;
      const bool carried = f.fd ? can::is_valid_fd_length(len) : len <= can::kClassicMaxLen;
      if (carried) {
        f.len = static_cast<std::uint8_t>(len);
        for (std::size_t b = 0; b < len; ++b) f.data[b] = d[i + b];
        frames[n++] = f;
      }
      i += len;
    }
  }
  bool is_sync(std::size_t i, std::int64_t& tick) const {
    return frames[i].id == can::dbc::kSyncId && can::unpack_sync(profile, frames[i], tick);
  }
};

// The flight computer's bus: delivers the script's frames up to `end`, then a bus error (the
// end of the tick). Applies the receive filter as the backends do; every frame it passes over
// also goes to the nodes' side.
class ScriptBus final : public can::CanBus {
 public:
  ScriptBus(const Script& s, can::CommandAssembler& nodes, can::E2eRx& nodes_other)
      : s_(s), nodes_(nodes), nodes_other_(nodes_other) {}
  std::size_t end = 0;
  std::size_t pos = 0;
  std::size_t delivered = 0;
  std::size_t node_commands_completed = 0;
  bool nodes_bad_tick = false;

  bool is_open() const override { return true; }
  bool send(const can::CanFrame&) override { return true; }
  can::RecvStatus recv(can::CanFrame& frame, std::int64_t) override {
    while (pos < end) {
      const can::CanFrame& f = s_.frames[pos++];
      to_nodes(f);
      if (ignored_.contains(f.id)) {
        ++stats_.filtered;
        continue;
      }
      frame = f;
      ++delivered;
      ++stats_.frames_received;
      return can::RecvStatus::kFrame;
    }
    return can::RecvStatus::kError;
  }
  void ignore_id(std::uint32_t id) override { ignored_.insert(id); }
  int fileno() const override { return -1; }
  const can::CanBusStats& stats() const override { return stats_; }
  const char* last_error() const override { return "end of the scripted tick"; }

 private:
  // CanArmNodes::handle: command frames to the assembler, SYNC (E2E-checked) begins a tick.
  void to_nodes(const can::CanFrame& f) {
    const can::RxResult r = nodes_.accept(f);
    if (r != can::RxResult::kNotMine) {
      if (r == can::RxResult::kAccepted && nodes_.complete()) {
        ++node_commands_completed;
        if (nodes_.command().tick != nodes_tick_) nodes_bad_tick = true;
      }
      return;
    }
    std::int64_t tick = 0;
    if (nodes_other_.check(f, nodes_tick_ < 0 ? 0 : nodes_tick_) == can::E2eVerdict::kOk &&
        can::unpack_sync(s_.profile, f, tick) && tick >= 0 && tick < kMaxTick) {
      nodes_.begin_tick(tick);
      nodes_tick_ = tick;
    }
  }
  const Script& s_;
  can::CommandAssembler& nodes_;
  can::E2eRx& nodes_other_;
  std::int64_t nodes_tick_ = -1;
  can::StandardIdSet ignored_;
  can::CanBusStats stats_{};
};

}  // namespace

bool fuzz_one(const std::uint8_t* data, std::size_t size) {
  static Script script;  // large: not on the stack
  script.parse(data, size);
  const can::Profile p = script.profile;
  const double rate_hz = can::profile_spec(p).tick_rate_hz;

  can::CommandAssembler nodes(p, rate_hz);
  can::E2eRx nodes_other(p);
  ScriptBus bus(script, nodes, nodes_other);
  CanLink link(bus, p, rate_hz);
  link.boot();

  // Tick boundaries: the SYNC frames; the flight computer's k counts from the first.
  std::int64_t k = -1;
  std::size_t first = 0;
  for (; first < script.n; ++first) {
    std::int64_t t = 0;
    if (script.is_sync(first, t)) {
      k = t >= 0 && t < kMaxTick ? t : 0;
      break;
    }
  }
  if (k < 0) k = 0;
  std::size_t samples_ok = 0;
  std::int64_t last_tick = -1;
  std::size_t next = first;  // the SYNC that begins the tick
  do {
    std::size_t end = next + 1;
    std::int64_t t = 0;
    while (end < script.n && !script.is_sync(end, t)) ++end;
    bus.end = end > script.n ? script.n : end;
    link.begin_tick(k, /*safe=*/false);
    const ControlLink::Collected c = link.collect(k, monotonic_ns() + 1000000000, /*lockstep=*/true);
    const bool has_data = c.status == ControlLink::Status::kData;
    const DataAge age = has_data ? c.input.age : link.data_age(k);
    if (has_data) FUZZ_CHECK(c.input.tick == k && std::memcmp(&c.input.sample, &link.sample(), sizeof(SensorSample)) == 0);
    if (age.complete) {
      const SensorSample& s = link.sample();
      FUZZ_CHECK(s.tick == k);
      const SampleVerdict v = validate_sample(s, last_tick, rate_hz);
      FUZZ_CHECK(v == SampleVerdict::kAccept || v == SampleVerdict::kNonFinite);
      if (v == SampleVerdict::kAccept) {
        ++samples_ok;
        last_tick = k;
      }
    }
    FUZZ_CHECK(age.oldest_tick <= k);
    ActuatorCommand cmd;
    cmd.tick = k;
    cmd.t_s = static_cast<double>(k) / rate_hz;
    link.send(cmd);
    FUZZ_CHECK(link.assembler().counters().accepted <= bus.delivered);
    next = end;
    ++k;
  } while (next < script.n);
  // What the flight computer left unread still reaches the nodes.
  bus.end = script.n;
  can::CanFrame rest;
  while (bus.recv(rest, 0) == can::RecvStatus::kFrame) {
  }
  FUZZ_CHECK(!bus.nodes_bad_tick);
  FUZZ_CHECK(nodes.counters().accepted <= script.n);
  return samples_ok > 0 && bus.node_commands_completed > 0;
}

}  // namespace flexarm::fuzz
