#pragma once
// Progress of a run's tick loop (flexarm_sim, the SIL plant). Run by hand: one line per 10 % on
// stderr ("plant:  10 % (t = 2.0 s)"), rewritten in place with \r only when stderr is a
// terminal, so that a log file gets whole lines. With --progress-fd N (tools/flexarm gives it):
// instead "progress <done> <total>\n" lines on N, at 0 and then per 1 % of the ticks, for the
// front door to draw a bar or its own lines; then nothing of it on stderr. One comparison per
// tick; a write that fails (the reader gone) ends the reports, never the run.

#include <cstdint>
#include <limits>

namespace flexarm {

class ProgressReport {
 public:
  // fd >= 0: the machine lines on fd; else the human lines on stderr, none when quiet.
  ProgressReport(const char* label, std::int64_t total_ticks, double rate_hz, int fd, bool quiet);

  // `done` ticks are complete.
  void ticks_done(std::int64_t done) {
    if (done >= next_) report(done);
  }

 private:
  static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();
  void report(std::int64_t done);
  void schedule(std::int64_t done);

  const char* label_;
  std::int64_t total_;
  double rate_hz_;
  int fd_;
  int steps_;  // reports per run: 100 (machine lines) or 10 (human)
  bool tty_ = false;
  std::int64_t next_ = kNever;
};

}  // namespace flexarm
