// flexarm_replay: feeds the sensor samples of a recorded run (an LCM event log written by
// flexarm_sim or by the SIL plant) into the firmware's controller step and checks that it
// reproduces the recorded commands bit for bit (the encoded actuator_cmd_t payloads are
// compared byte for byte). Behind `tools/flexarm replay LOG [--json OUT]`.
//
// Configuration: the run info of the firmware (role "firmware ...") or of the sim
// ("sim ..."): its config_toml read as the firmware reads it, then the role's
// controller= / switching= / avsc= overrides applied as the firmware and sim apply their
// command-line options. The compiled-in AVSC gain must be the one the run used.
//
// Pairing: the firmware answers every sample it processes with one command of the same
// tick. Replayed are the samples (in log order, from a fresh ControllerState) whose tick
// has a recorded command, or a controller telemetry record (a processed cycle whose command
// message did not reach the log); a real-time firmware skips some samples, and those have
// neither. Two passes over the log: the first collects the run info, the recorded commands
// and the processed ticks, the second streams the samples through the controller.
//
// A run over the arm's CAN bus (role transport=can) logs the command the actuator nodes
// decoded: the replayed command goes through the same codec (pack_command, CommandAssembler:
// float32 in the FD profile, scaled integers in the classical one) before the comparison. Its
// samples are those the frames carried, so a fault-free CAN run replays bit for bit; a run
// with injected faults ([transport.can.faults]) is refused, its flight computer having held
// data the log does not show.
//
// A log whose tail is unreadable (a killed run: the last event truncated) is replayed up to
// the last complete event, with a note. Exit codes: 0 identical, 1 a command differs,
// 2 bad arguments, unreadable or malformed log, no run info, no samples or commands, or a
// configuration / gain this binary cannot reproduce.

#include <lcm/eventlog.h>
#include <sys/stat.h>

#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <flexarm/actuator_cmd_t.hpp>
#include <flexarm/ctrl_telemetry_batch_t.hpp>
#include <flexarm/run_info_t.hpp>
#include <flexarm/sensor_sample_t.hpp>
#include <memory>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "drivers/can/can_messages.hpp"
#include "platform/command_line.hpp"
#include "platform/config_reader.hpp"
#include "config/controller_config.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/run_info.hpp"
#include "config/transport_config.hpp"

namespace {

constexpr int kExitIdentical = 0;
constexpr int kExitMismatch = 1;
constexpr int kExitBadInput = 2;

int fail(const std::string& msg) {
  std::fprintf(stderr, "flexarm replay: error: %s\n", msg.c_str());
  return kExitBadInput;
}

void usage(FILE* out) {
  std::fprintf(out,
               "usage: flexarm_replay LOG [--json OUT] [--quiet]\n"
               "  Replays the sensor samples of LOG (sim.lcmlog or run.lcmlog) through the controller\n"
               "  step and compares every command with the recorded one, byte for byte.\n"
               "  Exit 0: identical; 1: a command differs (first tick and fields reported);\n"
               "  2: bad arguments, unreadable or malformed log, no run info, no samples.\n");
}

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | std::uint32_t{p[3]};
}

// Sequential reader over the LCM C eventlog API. Every event header is checked before LCM
// reads it (LCM would skip junk looking for the next magic number, and trusts the lengths),
// so a truncated or corrupted event stops the reading with its byte offset.
class LogReader {
 public:
  ~LogReader() {
    if (log_) lcm_eventlog_destroy(log_);
  }

  bool open(const std::string& path, std::string& err) {
    struct stat st;
    if (::stat(path.c_str(), &st) != 0) {
      err = path + ": " + std::strerror(errno);
      return false;
    }
    if (!S_ISREG(st.st_mode)) {
      err = path + ": not a regular file";
      return false;
    }
    size_ = static_cast<std::int64_t>(st.st_size);
    log_ = lcm_eventlog_create(path.c_str(), "r");
    if (!log_) {
      err = path + ": cannot open: " + std::strerror(errno);
      return false;
    }
    return true;
  }

  std::int64_t size() const { return size_; }
  std::int64_t events() const { return events_; }
  std::int64_t bad_offset() const { return bad_offset_; }
  const std::string& bad_reason() const { return bad_reason_; }

  // The next event (free it with lcm_eventlog_free_event), or null at the end of the file
  // or at the first unreadable event (then bad_offset() >= 0, bad_reason() says why and
  // truncated() whether the file just ends inside that event, as a killed run's log does).
  lcm_eventlog_event_t* next() {
    if (bad_offset_ >= 0) return nullptr;
    const std::int64_t start = static_cast<std::int64_t>(ftello(log_->f));
    if (start == size_) return nullptr;
    constexpr std::int64_t kHeader = 28;  // magic, eventnum, timestamp, channel length, data length
    unsigned char h[kHeader];
    const std::int64_t left = size_ - start;
    const std::size_t n = static_cast<std::size_t>(left < kHeader ? left : kHeader);
    if (std::fread(h, 1, n, log_->f) != n) return stop(start, false, "read error");
    if (n >= 4 && be32(h) != kMagic) return stop(start, false, "no LCM event header (magic number) there");
    if (n < static_cast<std::size_t>(kHeader))
      return stop(start, true, "the event header is cut off after " + std::to_string(left) + " of 28 bytes");
    const std::int64_t channellen = static_cast<std::int32_t>(be32(h + 20));
    const std::int64_t datalen = static_cast<std::int32_t>(be32(h + 24));
    if (channellen <= 0 || channellen >= 1000 || datalen < 0)
      return stop(start, false,
                  "corrupted event header (channel length " + std::to_string(channellen) + ", data length " +
                      std::to_string(datalen) + ")");
    const std::int64_t end = start + kHeader + channellen + datalen;
    if (end > size_)
      return stop(start, true,
                  "the event is cut off after " + std::to_string(left) + " of its " +
                      std::to_string(end - start) + " bytes");
    if (end + 4 <= size_) {  // LCM refuses an event not followed by the next event's header
      unsigned char m[4];
      if (fseeko(log_->f, static_cast<off_t>(end), SEEK_SET) != 0 || std::fread(m, 1, 4, log_->f) != 4)
        return stop(end, false, "read error");
      if (be32(m) != kMagic) return stop(end, false, "no LCM event header (magic number) there");
    }
    if (fseeko(log_->f, static_cast<off_t>(start), SEEK_SET) != 0) return stop(start, false, "seek failed");
    lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(log_);
    if (!ev) return stop(start, false, "LCM could not read the event");
    if (static_cast<std::int64_t>(ftello(log_->f)) != end) {
      lcm_eventlog_free_event(ev);
      return stop(start, false, "LCM read a different extent than the event header gives");
    }
    ++events_;
    return ev;
  }

  bool truncated() const { return truncated_; }

 private:
  static constexpr std::uint32_t kMagic = 0xEDA1DA01u;

  lcm_eventlog_event_t* stop(std::int64_t offset, bool truncated, const std::string& why) {
    bad_offset_ = offset;
    truncated_ = truncated;
    bad_reason_ = why;
    return nullptr;
  }

  lcm_eventlog_t* log_ = nullptr;
  std::int64_t size_ = 0;
  std::int64_t events_ = 0;
  std::int64_t bad_offset_ = -1;
  bool truncated_ = false;
  std::string bad_reason_;
};

struct EventDeleter {
  void operator()(lcm_eventlog_event_t* ev) const { lcm_eventlog_free_event(ev); }
};
using EventPtr = std::unique_ptr<lcm_eventlog_event_t, EventDeleter>;

bool is_channel(const lcm_eventlog_event_t& ev, const char* name) { return std::strcmp(ev.channel, name) == 0; }

template <typename Msg>
bool decode_exact(const lcm_eventlog_event_t& ev, Msg& m) {
  return m.decode(ev.data, 0, ev.datalen) == ev.datalen;
}

template <typename Batch>
constexpr int batch_capacity(const Batch& b) {
  return static_cast<int>(sizeof b.records / sizeof b.records[0]);
}

// "firmware clock=lockstep controller=ntsmc ..." -> first word, key=value pairs.
struct Role {
  std::string kind;
  std::vector<std::pair<std::string, std::string>> kv;
  const std::string* get(const std::string& key) const {
    for (const auto& p : kv)
      if (p.first == key) return &p.second;
    return nullptr;
  }
};

Role parse_role(const std::string& role) {
  Role r;
  std::size_t i = 0;
  bool first = true;
  while (i < role.size()) {
    while (i < role.size() && role[i] == ' ') ++i;
    std::size_t j = i;
    while (j < role.size() && role[j] != ' ') ++j;
    if (j > i) {
      const std::string word = role.substr(i, j - i);
      if (first) {
        r.kind = word;
        first = false;
      } else {
        const std::size_t eq = word.find('=');
        if (eq != std::string::npos) r.kv.emplace_back(word.substr(0, eq), word.substr(eq + 1));
      }
    }
    i = j;
  }
  return r;
}

std::string fmt_double(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string json_double(double v) {
  if (std::isnan(v)) return "\"nan\"";
  if (std::isinf(v)) return v > 0 ? "\"inf\"" : "\"-inf\"";
  return fmt_double(v);
}

// One differing field of a command: name, recorded and replayed value as text and JSON.
struct FieldDiff {
  std::string name, recorded, replayed, recorded_json, replayed_json;
};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

std::vector<FieldDiff> diff_commands(const flexarm::actuator_cmd_t& rec, const flexarm::actuator_cmd_t& rep) {
  std::vector<FieldDiff> d;
  auto dbl = [&](const std::string& name, double a, double b) {
    if (!same_bits(a, b)) d.push_back({name, fmt_double(a), fmt_double(b), json_double(a), json_double(b)});
  };
  auto integer = [&](const std::string& name, std::int64_t a, std::int64_t b) {
    if (a != b) {
      const std::string sa = std::to_string(a), sb = std::to_string(b);
      d.push_back({name, sa, sb, sa, sb});
    }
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

struct RunInfo {
  std::string role, config_toml, gain_hash, git_commit;
};

// The recorded commands: payloads (all of the same, fixed size) and their ticks.
struct RecordedCommands {
  std::vector<std::uint8_t> bytes;  // payload i at [i * size, (i + 1) * size)
  std::vector<std::int64_t> tick;
  std::vector<bool> checked;
  std::unordered_multimap<std::int64_t, std::size_t> by_tick;
  std::size_t size = 0;
  std::int64_t undecodable = 0;
  const std::uint8_t* payload(std::size_t i) const { return bytes.data() + i * size; }
};

}  // namespace

int main(int argc, char** argv) {
  std::string log_path, json_path;
  bool quiet = false;
  flexarm::CommandLine cl;
  cl.text("--json", &json_path, "a file");
  cl.toggle("--quiet", &quiet);
  std::vector<std::string> logs;
  cl.positional(&logs, 1, "LOG");
  switch (cl.parse(argc, argv)) {
    case flexarm::CommandLine::Result::kHelp: usage(stdout); return 0;
    case flexarm::CommandLine::Result::kError: usage(stderr); return fail(cl.error());
    case flexarm::CommandLine::Result::kOk: break;
  }
  if (!logs.empty()) log_path = logs[0];
  if (log_path.empty()) {
    usage(stderr);
    return fail("LOG is required");
  }

  // ---- pass 1: run info, recorded commands, processed ticks -------------------------------
  std::vector<RunInfo> infos;
  RecordedCommands rec;
  // Cycles the firmware ran, from its controller telemetry (not from FLEXARM_TIMING: the
  // executive fills a timing record after the batch holding it may have been published).
  std::unordered_set<std::int64_t> telemetry_ticks;
  std::int64_t n_samples = 0, n_undecodable_samples = 0;
  std::int64_t events = 0, bad_offset = -1;
  std::string bad_reason;
  {
    LogReader reader;
    std::string err;
    if (!reader.open(log_path, err)) return fail(err);
    if (reader.size() == 0) return fail(log_path + ": empty file, not an LCM event log");
    flexarm::actuator_cmd_t m_cmd;
    rec.size = static_cast<std::size_t>(m_cmd.getEncodedSize());
    static flexarm::ctrl_telemetry_batch_t m_tm;  // large: static storage, not the stack
    while (EventPtr ev{reader.next()}) {
      if (is_channel(*ev, flexarm::kChannelSample)) {
        ++n_samples;
      } else if (is_channel(*ev, flexarm::kChannelCommand)) {
        if (!decode_exact(*ev, m_cmd) || static_cast<std::size_t>(ev->datalen) != rec.size) {
          ++rec.undecodable;  // not a command of the firmware (an injected bad message)
          continue;
        }
        const auto* p = static_cast<const std::uint8_t*>(ev->data);
        rec.by_tick.emplace(m_cmd.tick, rec.tick.size());
        rec.tick.push_back(m_cmd.tick);
        rec.bytes.insert(rec.bytes.end(), p, p + rec.size);
      } else if (is_channel(*ev, flexarm::kChannelTelemetry)) {
        if (decode_exact(*ev, m_tm))
          for (int i = 0; i < m_tm.count && i < batch_capacity(m_tm); ++i) telemetry_ticks.insert(m_tm.records[i].tick);
      } else if (is_channel(*ev, flexarm::kChannelRunInfo)) {
        flexarm::run_info_t info;
        if (decode_exact(*ev, info)) infos.push_back({info.role, info.config_toml, info.gain_hash, info.git_commit});
      }
    }
    events = reader.events();
    bad_offset = reader.bad_offset();
    bad_reason = reader.bad_reason();
    if (events == 0) return fail(log_path + ": not an LCM event log (byte 0: " + bad_reason + ")");
    if (bad_offset >= 0 && !reader.truncated())
      return fail(log_path + ": malformed LCM event log: byte " + std::to_string(bad_offset) + " of " +
                  std::to_string(reader.size()) + ": " + bad_reason + " (after " + std::to_string(events) +
                  " readable events)");
  }
  rec.checked.assign(rec.tick.size(), false);
  std::string truncation_note;
  if (bad_offset >= 0) {
    truncation_note = "the last event is truncated (byte " + std::to_string(bad_offset) + ": " + bad_reason +
                      ", a killed run?): stopped there, replaying the " + std::to_string(events) +
                      " complete events before it";
  }

  // ---- configuration from the run info -----------------------------------------------------
  const RunInfo* info = nullptr;
  for (const RunInfo& ri : infos)
    if (!info && parse_role(ri.role).kind == "firmware") info = &ri;
  for (const RunInfo& ri : infos)
    if (!info && parse_role(ri.role).kind == "sim") info = &ri;
  if (!info) {
    bool plant = false;
    for (const RunInfo& ri : infos) plant = plant || parse_role(ri.role).kind == "plant";
    if (plant)
      return fail(log_path + ": the log has the plant's run info but not the firmware's (FLEXARM_RUN_INFO with role "
                             "\"firmware ...\"; the firmware publishes it once at boot, and it is lost when the plant "
                             "subscribes later): the firmware's configuration (controller=, switching=, avsc=) is "
                             "unknown, nothing to replay with");
    return fail(log_path + ": no run info of the firmware or the sim (FLEXARM_RUN_INFO with role \"firmware ...\" or "
                           "\"sim ...\"): the controller configuration of the run is unknown");
  }
  const Role role = parse_role(info->role);

  flexarm::ControllerParams params;
  const std::string* transport_kind = role.get("transport");
  const bool over_can = transport_kind != nullptr && *transport_kind == "can";
  flexarm::TransportConfig transport;
  {
    flexarm::ConfigErrors errors;
    flexarm::ConfigDocument doc;
    if (!doc.load_string(info->config_toml, errors))
      return fail("the run info's configuration does not parse:\n" + errors.joined());
    flexarm::read_controller_config(doc.root(), params, errors);
    flexarm::read_transport_config(doc.root(), transport, errors);
    if (!errors.ok()) return fail("the run info's configuration is invalid:\n" + errors.joined());
    flexarm::check_compiled_gain(params, errors);
    if (!errors.ok())
      return fail("the log was made with a different AVSC gain than this build's:\n" + errors.joined() +
                  "\n(rebuild with -DFLEXARM_GAINS_CONFIG=<the run's configuration> to replay it)");
  }
  const std::string compiled_hash = flexarm::hex16(flexarm::compiled_avsc_design_hash());
  if (info->gain_hash != compiled_hash)
    return fail("the log was made by a " + role.kind + " with a different AVSC gain (run info gain_hash \"" +
                info->gain_hash + "\", this build " + compiled_hash +
                "): rebuild with -DFLEXARM_GAINS_CONFIG=<the run's configuration> to replay it");
  // The role's overrides, exactly as the firmware's and the sim's command-line options.
  for (const char* key : {"controller", "switching", "avsc"}) {
    if (const std::string* v = role.get(key))
      if (!flexarm::apply_controller_override(params, key, *v))
        return fail("run info role \"" + info->role + "\": bad " + key + " '" + *v + "'");
  }
  if (const std::string* v = role.get("regularized")) {
    const std::string have = params.ntsmc.regularized ? "true" : "false";
    if (*v != have)
      return fail("run info role \"" + info->role + "\" says regularized=" + *v + " but its configuration gives " +
                  have + ": the run info is inconsistent");
  }

  flexarm::can::Profile profile = transport.can.profile;
  if (over_can) {
    const std::string* p = role.get("profile");
    if (p == nullptr || !flexarm::can::parse_profile(p->c_str(), profile))
      return fail("run info role \"" + info->role + "\": a CAN run without a valid profile=");
    flexarm::set_outage_ticks(transport.can, params.scenario.rate_hz);
    if (transport.can.faults.any())
      return fail("the run injected CAN bus faults ([transport.can.faults]): its flight computer held data that "
                  "the log does not show, so its commands cannot be replayed from the logged samples");
  }
  if (n_samples == 0) return fail(log_path + ": no sensor samples (FLEXARM_SAMPLE) in the log: nothing to replay");
  if (rec.tick.empty())
    return fail(log_path + ": no decodable commands (FLEXARM_COMMAND) in the log: nothing to compare");

  // ---- pass 2: the samples through the controller -------------------------------------------
  const flexarm::CompositeController controller(params, flexarm::compiled_avsc_gain());
  flexarm::ControllerState state;
  flexarm::SensorSample sample;
  flexarm::ActuatorCommand cmd;
  flexarm::ControllerTelemetry tm;
  flexarm::sensor_sample_t m_sample;
  flexarm::actuator_cmd_t m_rep, m_rec;
  std::vector<std::uint8_t> encoded(rec.size);
  // CAN runs: the command as the actuator nodes decode it.
  flexarm::can::E2eTx can_tx(profile);
  flexarm::can::CommandAssembler can_rx(profile, params.scenario.rate_hz);
  flexarm::can::CanFrame can_frames[flexarm::can::kMaxCommandFrames];
  std::int64_t compared_ticks = 0, compared_payloads = 0, first_tick = -1, last_tick = -1;
  std::int64_t stepped = 0, stepped_without_command = 0, skipped_samples = 0, stale_samples = 0;
  std::int64_t mismatching = 0, first_mismatch = -1, last_mismatch = -1, last_stepped = -1;
  std::vector<FieldDiff> first_diff;
  {
    LogReader reader;
    std::string err;
    if (!reader.open(log_path, err)) return fail(err);
    while (reader.events() < events) {
      EventPtr ev{reader.next()};
      if (!ev) return fail(log_path + ": changed while it was being replayed");
      if (!is_channel(*ev, flexarm::kChannelSample)) continue;
      if (!decode_exact(*ev, m_sample)) {
        ++n_undecodable_samples;
        continue;
      }
      const std::int64_t tick = m_sample.tick;
      const auto range = rec.by_tick.equal_range(tick);
      if (range.first == range.second && telemetry_ticks.count(tick) == 0) {
        ++skipped_samples;  // the firmware did not process this sample
        continue;
      }
      if (tick <= last_stepped) {
        ++stale_samples;  // a repeated or reordered sample: the firmware rejects it
        continue;
      }
      flexarm::from_lcm(m_sample, sample);
      controller.step(state, sample, cmd, tm);
      last_stepped = tick;
      ++stepped;
      if (over_can) {
        const std::size_t n = flexarm::can::pack_command(profile, cmd, can_tx, can_frames, flexarm::can::kMaxCommandFrames);
        can_rx.begin_tick(tick);
        for (std::size_t i = 0; i < n; ++i) can_rx.accept(can_frames[i]);
        if (!can_rx.complete()) return fail("the CAN codec refused the replayed command of tick " + std::to_string(tick));
        cmd = can_rx.command();
      }
      flexarm::to_lcm(cmd, m_rep);
      if (m_rep.encode(encoded.data(), 0, static_cast<int>(encoded.size())) != static_cast<int>(encoded.size()))
        return fail("encoding the replayed command of tick " + std::to_string(tick) + " failed");
      if (range.first == range.second) {
        ++stepped_without_command;  // processed (telemetry says so) but its command is not in the log
        continue;
      }
      ++compared_ticks;
      if (first_tick < 0) first_tick = tick;
      last_tick = tick;
      bool differs = false;
      for (auto it = range.first; it != range.second; ++it) {
        ++compared_payloads;
        rec.checked[it->second] = true;
        const std::uint8_t* p = rec.payload(it->second);
        if (std::memcmp(p, encoded.data(), rec.size) == 0) continue;
        if (!differs && first_mismatch < 0) {
          m_rec.decode(p, 0, static_cast<int>(rec.size));
          first_diff = diff_commands(m_rec, m_rep);
          if (first_diff.empty()) first_diff.push_back({"payload", "(bytes differ)", "", "null", "null"});
        }
        differs = true;
      }
      if (differs) {
        ++mismatching;
        if (first_mismatch < 0) first_mismatch = tick;
        last_mismatch = tick;
      }
    }
  }
  std::int64_t unverified = 0;  // recorded commands whose sample is not in the log
  for (bool c : rec.checked) unverified += c ? 0 : 1;
  const std::int64_t duplicates = compared_payloads - compared_ticks;

  if (compared_ticks == 0)
    return fail(log_path + ": none of the " + std::to_string(rec.tick.size()) +
                " recorded commands has its sample in the log: nothing to compare");

  // ---- report ---------------------------------------------------------------------------------
  const bool identical = mismatching == 0;
  if (!quiet) {
    std::printf("replay: %s: %s (git %s), %" PRId64 " samples, %zu commands\n", log_path.c_str(), info->role.c_str(),
                info->git_commit.c_str(), n_samples, rec.tick.size());
    if (!truncation_note.empty()) std::printf("replay: note: %s\n", truncation_note.c_str());
    if (skipped_samples > 0)
      std::printf("replay: note: %" PRId64 " samples have no command: not processed by the firmware, skipped\n",
                  skipped_samples);
    if (stepped_without_command > 0)
      std::printf("replay: note: %" PRId64
                  " processed samples (per the telemetry) have no command in the log: stepped, not compared\n",
                  stepped_without_command);
    if (stale_samples > 0)
      std::printf("replay: note: %" PRId64 " repeated or reordered samples ignored (the firmware rejects them)\n",
                  stale_samples);
    if (n_undecodable_samples > 0)
      std::printf("replay: note: %" PRId64 " undecodable sample payloads ignored\n", n_undecodable_samples);
    if (rec.undecodable > 0)
      std::printf("replay: note: %" PRId64 " undecodable command payloads ignored (not from the firmware)\n",
                  rec.undecodable);
    if (duplicates > 0)
      std::printf("replay: note: %" PRId64 " repeated commands (same tick) compared too\n", duplicates);
    if (unverified > 0)
      std::printf("replay: note: %" PRId64 " recorded commands have no sample in the log: not checked\n", unverified);
  }
  if (identical) {
    std::printf("replay: %" PRId64 " commands reproduced bit for bit (ticks %" PRId64 "..%" PRId64 ")\n",
                compared_ticks, first_tick, last_tick);
  } else {
    std::printf("replay: MISMATCH: the command of tick %" PRId64 " differs from the recorded one (%" PRId64 " of %" PRId64
                " commands differ, ticks %" PRId64 "..%" PRId64 "; replayed ticks %" PRId64 "..%" PRId64 ")\n",
                first_mismatch, mismatching, compared_ticks, first_mismatch, last_mismatch, first_tick, last_tick);
    std::printf("replay: first differing tick %" PRId64 ":\n", first_mismatch);
    for (const FieldDiff& d : first_diff)
      std::printf("  %-13s recorded %s  replayed %s\n", d.name.c_str(), d.recorded.c_str(), d.replayed.c_str());
  }
  std::fflush(stdout);

  if (!json_path.empty()) {
    FILE* f = std::fopen(json_path.c_str(), "w");
    if (!f) return fail(json_path + ": cannot write: " + std::strerror(errno));
    std::string fields = "{";
    for (std::size_t i = 0; i < first_diff.size(); ++i) {
      if (i) fields += ", ";
      fields += json_string(first_diff[i].name) + ": {\"recorded\": " + first_diff[i].recorded_json +
                ", \"replayed\": " + first_diff[i].replayed_json + "}";
    }
    fields += "}";
    std::fprintf(f,
                 "{\"log\": %s, \"role\": %s, \"commands\": %" PRId64 ", \"identical\": %s, "
                 "\"first_mismatch_tick\": %s, \"fields\": %s, \"mismatching_commands\": %" PRId64
                 ", \"last_mismatch_tick\": %s, \"first_tick\": %" PRId64 ", \"last_tick\": %" PRId64
                 ", \"samples\": %" PRId64 ", \"samples_skipped\": %" PRId64 ", \"stepped_without_command\": %" PRId64
                 ", \"recorded_commands\": %zu, \"unverified_commands\": %" PRId64 ", \"undecodable_commands\": %" PRId64
                 ", \"repeated_commands\": %" PRId64 ", \"truncated\": %s, \"unreadable_from_byte\": %s}\n",
                 json_string(log_path).c_str(), json_string(info->role).c_str(), compared_ticks,
                 identical ? "true" : "false", first_mismatch < 0 ? "null" : std::to_string(first_mismatch).c_str(),
                 fields.c_str(), mismatching, last_mismatch < 0 ? "null" : std::to_string(last_mismatch).c_str(),
                 first_tick, last_tick, n_samples, skipped_samples, stepped_without_command, rec.tick.size(), unverified,
                 rec.undecodable, duplicates, bad_offset >= 0 ? "true" : "false",
                 bad_offset < 0 ? "null" : std::to_string(bad_offset).c_str());
    if (std::fclose(f) != 0) return fail(json_path + ": write failed");
  }
  return identical ? kExitIdentical : kExitMismatch;
}
