#pragma once
// flexarm_replay's reading of a recorded run: a checked sequential reader over an LCM event
// log, and the first pass over it (the run infos, the recorded commands, the processed ticks).

#include <lcm/eventlog.h>

#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

namespace flexarm::replay {

// Sequential reader over the LCM C eventlog API. Every event header is checked before LCM
// reads it (LCM would skip junk looking for the next magic number, and trusts the lengths),
// so a truncated or corrupted event stops the reading with its byte offset.
class LogReader {
 public:
  LogReader() = default;
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;
  ~LogReader();

  bool open(const std::string& path, std::string& err);

  std::int64_t size() const { return size_; }
  std::int64_t events() const { return events_; }
  std::int64_t bad_offset() const { return bad_offset_; }
  const std::string& bad_reason() const { return bad_reason_; }
  bool truncated() const { return truncated_; }

  // The next event (free it with lcm_eventlog_free_event), or null at the end of the file
  // or at the first unreadable event (then bad_offset() >= 0, bad_reason() says why and
  // truncated() whether the file just ends inside that event, as a killed run's log does).
  lcm_eventlog_event_t* next();

 private:
  // The header of the event at start, and where the event ends; false (stopped) if bad.
  bool check_header(std::int64_t start, std::int64_t& end);
  // The next event's magic number at end, if the file goes on (LCM refuses an event not
  // followed by the next event's header); false (stopped) if absent.
  bool check_follower(std::int64_t end);
  // Stops the reading at offset; false.
  bool stop(std::int64_t offset, bool truncated, const std::string& why);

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

inline bool is_channel(const lcm_eventlog_event_t& ev, const char* name) { return std::strcmp(ev.channel, name) == 0; }

template <typename Msg>
bool decode_exact(const lcm_eventlog_event_t& ev, Msg& m) {
  return m.decode(ev.data, 0, ev.datalen) == ev.datalen;
}

struct RunInfo {
  std::string role, config_toml, gain_hash, avsc_gain, git_commit;
};

// The recorded commands: payloads (all of the same, fixed size) and their ticks.
struct RecordedCommands {
  std::vector<std::uint8_t> bytes;  // payload i at [i * size, (i + 1) * size)
  std::vector<std::int64_t> tick;
  std::unordered_multimap<std::int64_t, std::size_t> by_tick;
  std::size_t size = 0;
  std::int64_t undecodable = 0;
  const std::uint8_t* payload(std::size_t i) const { return bytes.data() + i * size; }
};

// What the first pass over the log found.
struct LogScan {
  std::vector<RunInfo> infos;
  RecordedCommands rec;
  // Cycles the firmware ran, from its controller telemetry (not from FLEXARM_TIMING: the
  // executive fills a timing record after the batch holding it may have been published).
  std::unordered_set<std::int64_t> telemetry_ticks;
  std::int64_t samples = 0;
  // The firmware's mode changes out of normal mode (FLEXARM_MODE), in log order.
  struct ModeChange {
    std::int64_t tick;
    int to_mode, cause;
  };
  std::vector<ModeChange> firmware_modes;
  std::int64_t events = 0;       // the complete events: the second pass reads these
  std::int64_t bad_offset = -1;  // >= 0: the truncated last event starts there
  std::string bad_reason;
};

// The first pass over the log at path: "" or the error (unreadable, not an LCM log, malformed).
std::string scan_log(const std::string& path, LogScan& scan);

// "" when the log has samples and commands to compare, each computed from its own logged sample,
// else why there is nothing to replay. Not so once the firmware went safe or recovering (safe
// or blended commands), held an implausible sample (a command from the last good one), or,
// over CAN, held at all (the flight computer computes each tick's command from held data).
std::string check_replayable(const std::string& path, const LogScan& scan, bool over_can);

}  // namespace flexarm::replay
