#include "replay_report.hpp"

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>

namespace flexarm::replay {
namespace {

void note(const char* what, std::int64_t n) {
  if (n > 0) std::printf("replay: note: %" PRId64 " %s\n", n, what);
}

void print_notes(const ReplayResult& r) {
  const LogScan& s = r.scan;
  const ReplayTally& t = r.tally;
  std::printf("replay: %s: %s (git %s), %" PRId64 " samples, %zu commands\n", r.log_path.c_str(), r.info.role.c_str(),
              r.info.git_commit.c_str(), s.samples, s.rec.tick.size());
  if (s.bad_offset >= 0)
    std::printf("replay: note: the last event is truncated (byte %" PRId64
                ": %s, a killed run?): stopped there, replaying the %" PRId64 " complete events before it\n",
                s.bad_offset, s.bad_reason.c_str(), s.events);
  note("samples have no command: not processed by the firmware, skipped", t.skipped_samples);
  note("processed samples (per the telemetry) have no command in the log: stepped, not compared",
       t.stepped_without_command);
  note("repeated or reordered samples ignored (the firmware rejects them)", t.stale_samples);
  note("undecodable sample payloads ignored", t.undecodable_samples);
  note("undecodable command payloads ignored (not from the firmware)", s.rec.undecodable);
  note("repeated commands (same tick) compared too", t.repeated());
  note("recorded commands have no sample in the log: not checked", t.unverified);
}

void print_verdict(const ReplayResult& r) {
  const ReplayTally& t = r.tally;
  if (r.identical()) {
    std::printf("replay: %" PRId64 " commands reproduced bit for bit (ticks %" PRId64 "..%" PRId64 ")\n",
                t.compared_ticks, t.first_tick, t.last_tick);
    return;
  }
  std::printf("replay: MISMATCH: the command of tick %" PRId64 " differs from the recorded one (%" PRId64 " of %" PRId64
              " commands differ, ticks %" PRId64 "..%" PRId64 "; replayed ticks %" PRId64 "..%" PRId64 ")\n",
              t.first_mismatch, t.mismatching, t.compared_ticks, t.first_mismatch, t.last_mismatch, t.first_tick,
              t.last_tick);
  std::printf("replay: first differing tick %" PRId64 ":\n", t.first_mismatch);
  for (const FieldDiff& d : t.first_diff)
    std::printf("  %-13s recorded %s  replayed %s\n", d.name.c_str(), d.recorded.c_str(), d.replayed.c_str());
}

// A tick or byte offset, null when there is none (< 0).
nlohmann::ordered_json or_null(std::int64_t v) {
  if (v < 0) return nullptr;
  return v;
}

nlohmann::ordered_json result_json(const ReplayResult& r) {
  const LogScan& s = r.scan;
  const ReplayTally& t = r.tally;
  nlohmann::ordered_json fields = nlohmann::ordered_json::object();
  for (const FieldDiff& d : t.first_diff) fields[d.name] = {{"recorded", d.recorded_json}, {"replayed", d.replayed_json}};
  return {{"log", r.log_path},
          {"role", r.info.role},
          {"commands", t.compared_ticks},
          {"identical", r.identical()},
          {"first_mismatch_tick", or_null(t.first_mismatch)},
          {"fields", fields},
          {"mismatching_commands", t.mismatching},
          {"last_mismatch_tick", or_null(t.last_mismatch)},
          {"first_tick", t.first_tick},
          {"last_tick", t.last_tick},
          {"samples", s.samples},
          {"samples_skipped", t.skipped_samples},
          {"stepped_without_command", t.stepped_without_command},
          {"recorded_commands", s.rec.tick.size()},
          {"unverified_commands", t.unverified},
          {"undecodable_commands", s.rec.undecodable},
          {"repeated_commands", t.repeated()},
          {"truncated", s.bad_offset >= 0},
          {"unreadable_from_byte", or_null(s.bad_offset)}};
}

}  // namespace

void print_report(const ReplayResult& r, bool quiet) {
  if (!quiet) print_notes(r);
  print_verdict(r);
  std::fflush(stdout);
}

std::string write_json_report(const ReplayResult& r, const std::string& path) {
  // Bytes of the log path or role that are not UTF-8 become U+FFFD instead of an exception.
  const std::string text =
      result_json(r).dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return path + ": cannot write: " + std::strerror(errno);
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !written) return path + ": write failed";
  return "";
}

}  // namespace flexarm::replay
