#include "replay_compare.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <flexarm/sensor_sample_t.hpp>

#include "can_round_trip.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/message_crc.hpp"

namespace flexarm::replay {
namespace {

std::string fmt_double(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// JSON has no NaN or infinities: those as strings.
nlohmann::ordered_json json_double(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Equal payloads but for the identity and the CRC over it (who sent it: the replay is not the
// flight computer).
bool same_computation(const std::uint8_t* a, const std::uint8_t* b, std::size_t n) {
  const std::size_t end = kIdentityOffset + kIdentityBytes;
  if (n < end + kCrcBytes) return std::memcmp(a, b, n) == 0;
  return std::memcmp(a, b, kIdentityOffset) == 0 && std::memcmp(a + end, b + end, n - end - kCrcBytes) == 0;
}

using TickRange = std::pair<std::unordered_multimap<std::int64_t, std::size_t>::const_iterator,
                            std::unordered_multimap<std::int64_t, std::size_t>::const_iterator>;

class Replayer {
 public:
  Replayer(const LogScan& scan, const ReplayConfig& cfg, ReplayTally& t)
      : scan_(scan),
        rec_(scan.rec),
        over_can_(cfg.over_can),
        controller_(cfg.params, cfg.gain),
        can_(cfg.profile, cfg.params.scenario.rate_hz),
        encoded_(scan.rec.size),
        checked_(scan.rec.tick.size(), false),
        t_(t) {}

  // One FLEXARM_SAMPLE event: "" or the error.
  std::string sample(const lcm_eventlog_event_t& ev) {
    if (!decode_exact(ev, m_sample_)) {
      ++t_.undecodable_samples;
      return "";
    }
    const std::int64_t tick = m_sample_.tick;
    const TickRange range = rec_.by_tick.equal_range(tick);
    const bool recorded = range.first != range.second;
    if (!recorded && scan_.telemetry_ticks.count(tick) == 0) {
      ++t_.skipped_samples;  // the firmware did not process this sample
      return "";
    }
    if (tick <= last_stepped_) {
      ++t_.stale_samples;  // a repeated or reordered sample: the firmware rejects it
      return "";
    }
    if (std::string why = replay(tick); !why.empty()) return why;
    if (recorded) {
      compare(tick, range);
    } else {
      ++t_.stepped_without_command;  // processed (telemetry says so) but its command is not in the log
    }
    return "";
  }

  std::int64_t unverified() const {
    std::int64_t n = 0;
    for (bool c : checked_) n += c ? 0 : 1;
    return n;
  }

 private:
  // Steps the controller with the decoded sample; the replayed command into encoded_.
  std::string replay(std::int64_t tick) {
    from_lcm(m_sample_, sample_);
    controller_.step(state_, sample_, cmd_, tm_);
    last_stepped_ = tick;
    if (over_can_ && !can_.round_trip(tick, cmd_))
      return "the CAN codec refused the replayed command of tick " + std::to_string(tick);
    to_lcm(cmd_, m_rep_);
    if (m_rep_.encode(encoded_.data(), 0, static_cast<int>(encoded_.size())) != static_cast<int>(encoded_.size()))
      return "encoding the replayed command of tick " + std::to_string(tick) + " failed";
    return "";
  }

  void compare(std::int64_t tick, const TickRange& range) {
    ++t_.compared_ticks;
    if (t_.first_tick < 0) t_.first_tick = tick;
    t_.last_tick = tick;
    bool differs = false;
    for (auto it = range.first; it != range.second; ++it) {
      ++t_.compared_payloads;
      checked_[it->second] = true;
      const std::uint8_t* p = rec_.payload(it->second);
      if (same_computation(p, encoded_.data(), rec_.size)) continue;
      if (!differs && t_.first_mismatch < 0) record_first_diff(p);
      differs = true;
    }
    if (differs) {
      ++t_.mismatching;
      if (t_.first_mismatch < 0) t_.first_mismatch = tick;
      t_.last_mismatch = tick;
    }
  }

  void record_first_diff(const std::uint8_t* recorded) {
    m_rec_.decode(recorded, 0, static_cast<int>(rec_.size));
    t_.first_diff = diff_commands(m_rec_, m_rep_);
    if (t_.first_diff.empty()) t_.first_diff.push_back({"payload", "(bytes differ)", "", nullptr, nullptr});
  }

  const LogScan& scan_;
  const RecordedCommands& rec_;
  const bool over_can_;
  const CompositeController controller_;
  CommandRoundTrip can_;
  ControllerState state_;
  SensorSample sample_;
  ActuatorCommand cmd_;
  ControllerTelemetry tm_;
  sensor_sample_t m_sample_;
  actuator_cmd_t m_rep_, m_rec_;
  std::vector<std::uint8_t> encoded_;
  std::vector<bool> checked_;  // per recorded command: compared
  std::int64_t last_stepped_ = -1;
  ReplayTally& t_;
};

}  // namespace

std::vector<FieldDiff> diff_commands(const actuator_cmd_t& rec, const actuator_cmd_t& rep) {
  std::vector<FieldDiff> d;
  auto dbl = [&](const std::string& name, double a, double b) {
    if (!same_bits(a, b)) d.push_back({name, fmt_double(a), fmt_double(b), json_double(a), json_double(b)});
  };
  auto integer = [&](const std::string& name, std::int64_t a, std::int64_t b) {
    if (a != b) d.push_back({name, std::to_string(a), std::to_string(b), a, b});
  };
  integer("tick", rec.tick, rep.tick);
  dbl("t_s", rec.t_s, rep.t_s);
  for (int i = 0; i < 3; ++i) dbl("tau_Nm[" + std::to_string(i) + "]", rec.tau_Nm[i], rep.tau_Nm[i]);
  for (int i = 0; i < 2; ++i) dbl("fm_N[" + std::to_string(i) + "]", rec.fm_N[i], rep.fm_N[i]);
  dbl("uj_N", rec.uj_N, rep.uj_N);
  integer("mode", rec.mode, rep.mode);
  integer("status_flags", rec.status_flags, rep.status_flags);
  return d;
}

std::string replay_samples(const std::string& log_path, const LogScan& scan, const ReplayConfig& cfg, ReplayTally& t) {
  LogReader reader;
  std::string err;
  if (!reader.open(log_path, err)) return err;
  Replayer replayer(scan, cfg, t);
  while (reader.events() < scan.events) {
    EventPtr ev{reader.next()};
    if (!ev) return log_path + ": changed while it was being replayed";
    if (!is_channel(*ev, kChannelSample)) continue;
    if (std::string why = replayer.sample(*ev); !why.empty()) return why;
  }
  t.unverified = replayer.unverified();
  if (t.compared_ticks == 0)
    return log_path + ": none of the " + std::to_string(scan.rec.tick.size()) +
           " recorded commands has its sample in the log: nothing to compare";
  return "";
}

}  // namespace flexarm::replay
