#include "replay_log.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <flexarm/actuator_cmd_t.hpp>
#include <flexarm/ctrl_telemetry_batch_t.hpp>
#include <flexarm/mode_event_t.hpp>
#include <flexarm/run_info_t.hpp>

#include "drivers/lcm/lcm_messages.hpp"

namespace flexarm::replay {
namespace {

constexpr std::uint32_t kMagic = 0xEDA1DA01u;
constexpr std::int64_t kHeader = 28;  // magic, eventnum, timestamp, channel length, data length

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | std::uint32_t{p[3]};
}

template <typename Batch>
constexpr int batch_capacity(const Batch& b) {
  return static_cast<int>(sizeof b.records / sizeof b.records[0]);
}

void scan_command(const lcm_eventlog_event_t& ev, RecordedCommands& rec) {
  actuator_cmd_t m;
  if (!decode_exact(ev, m) || static_cast<std::size_t>(ev.datalen) != rec.size) {
    ++rec.undecodable;  // not a command of the firmware (an injected bad message)
    return;
  }
  const auto* p = static_cast<const std::uint8_t*>(ev.data);
  rec.by_tick.emplace(m.tick, rec.tick.size());
  rec.tick.push_back(m.tick);
  rec.bytes.insert(rec.bytes.end(), p, p + rec.size);
}

void scan_event(const lcm_eventlog_event_t& ev, LogScan& scan) {
  static ctrl_telemetry_batch_t m_tm;  // large: static storage, not the stack
  if (is_channel(ev, kChannelSample)) {
    ++scan.samples;
  } else if (is_channel(ev, kChannelCommand)) {
    scan_command(ev, scan.rec);
  } else if (is_channel(ev, kChannelTelemetry)) {
    if (decode_exact(ev, m_tm))
      for (int i = 0; i < m_tm.count && i < batch_capacity(m_tm); ++i) scan.telemetry_ticks.insert(m_tm.records[i].tick);
  } else if (is_channel(ev, kChannelMode)) {
    mode_event_t e{};
    if (decode_exact(ev, e) && e.source == mode_event_t::SOURCE_FIRMWARE && e.to_mode != mode_event_t::MODE_NORMAL)
      scan.firmware_modes.push_back({e.tick, e.to_mode, e.cause});
  } else if (is_channel(ev, kChannelRunInfo)) {
    run_info_t info;
    if (decode_exact(ev, info)) scan.infos.push_back({info.role, info.config_toml, info.gain_hash, info.avsc_gain, info.git_commit});
  }
}

}  // namespace

LogReader::~LogReader() {
  if (log_) lcm_eventlog_destroy(log_);
}

bool LogReader::open(const std::string& path, std::string& err) {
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

lcm_eventlog_event_t* LogReader::next() {
  if (bad_offset_ >= 0) return nullptr;
  const std::int64_t start = static_cast<std::int64_t>(ftello(log_->f));
  if (start == size_) return nullptr;
  std::int64_t end = 0;
  if (!check_header(start, end) || !check_follower(end)) return nullptr;
  if (fseeko(log_->f, static_cast<off_t>(start), SEEK_SET) != 0) {
    stop(start, false, "seek failed");
    return nullptr;
  }
  lcm_eventlog_event_t* ev = lcm_eventlog_read_next_event(log_);
  if (!ev) {
    stop(start, false, "LCM could not read the event");
    return nullptr;
  }
  if (static_cast<std::int64_t>(ftello(log_->f)) != end) {
    lcm_eventlog_free_event(ev);
    stop(start, false, "LCM read a different extent than the event header gives");
    return nullptr;
  }
  ++events_;
  return ev;
}

bool LogReader::check_header(std::int64_t start, std::int64_t& end) {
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
  end = start + kHeader + channellen + datalen;
  if (end > size_)
    return stop(start, true,
                "the event is cut off after " + std::to_string(left) + " of its " + std::to_string(end - start) +
                    " bytes");
  return true;
}

bool LogReader::check_follower(std::int64_t end) {
  if (end + 4 > size_) return true;  // the last event: nothing follows
  unsigned char m[4];
  if (fseeko(log_->f, static_cast<off_t>(end), SEEK_SET) != 0 || std::fread(m, 1, 4, log_->f) != 4)
    return stop(end, false, "read error");
  if (be32(m) != kMagic) return stop(end, false, "no LCM event header (magic number) there");
  return true;
}

bool LogReader::stop(std::int64_t offset, bool truncated, const std::string& why) {
  bad_offset_ = offset;
  truncated_ = truncated;
  bad_reason_ = why;
  return false;
}

std::string scan_log(const std::string& path, LogScan& scan) {
  LogReader reader;
  std::string err;
  if (!reader.open(path, err)) return err;
  if (reader.size() == 0) return path + ": empty file, not an LCM event log";
  scan.rec.size = static_cast<std::size_t>(actuator_cmd_t().getEncodedSize());
  while (EventPtr ev{reader.next()}) scan_event(*ev, scan);
  scan.events = reader.events();
  scan.bad_offset = reader.bad_offset();
  scan.bad_reason = reader.bad_reason();
  if (scan.events == 0) return path + ": not an LCM event log (byte 0: " + scan.bad_reason + ")";
  if (scan.bad_offset >= 0 && !reader.truncated())
    return path + ": malformed LCM event log: byte " + std::to_string(scan.bad_offset) + " of " +
           std::to_string(reader.size()) + ": " + scan.bad_reason + " (after " + std::to_string(scan.events) +
           " readable events)";
  return "";
}

std::string check_replayable(const std::string& path, const LogScan& scan, bool over_can) {
  if (scan.samples == 0) return path + ": no sensor samples (FLEXARM_SAMPLE) in the log: nothing to replay";
  if (scan.rec.tick.empty()) return path + ": no decodable commands (FLEXARM_COMMAND) in the log: nothing to compare";
  for (const LogScan::ModeChange& c : scan.firmware_modes) {
    // A hold on a missing LCM sample sends no command: every command still answers its own sample.
    if (c.to_mode == mode_event_t::MODE_HOLD && c.cause == mode_event_t::CAUSE_MISSING_DATA && !over_can) continue;
    static const char* const kModes[] = {"normal", "hold", "safe", "recovering"};
    static const char* const kCauses[] = {"none", "good data", "missing data", "stale data", "implausible data",
                                          "a lost node", "a bad output", "a peer restart", "its own restart"};
    return path + ": the firmware went " + (c.to_mode >= 0 && c.to_mode < 4 ? kModes[c.to_mode] : "?") +
           " at tick " + std::to_string(c.tick) + " (on " + (c.cause >= 0 && c.cause < 9 ? kCauses[c.cause] : "?") +
           "): its commands from there were computed from held data or were the safe state, which the logged "
           "samples do not show; refusing to replay (" + std::to_string(scan.firmware_modes.size()) +
           " mode change(s) out of normal in the log)";
  }
  return "";
}

}  // namespace flexarm::replay
