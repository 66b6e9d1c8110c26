#include "platform/progress.hpp"

#include <unistd.h>

#include <csignal>
#include <cstdio>

namespace flexarm {

ProgressReport::ProgressReport(const char* label, std::int64_t total_ticks, double rate_hz, int fd, bool quiet)
    : label_(label), total_(total_ticks), rate_hz_(rate_hz), fd_(fd), steps_(fd >= 0 ? 100 : 10) {
  if (total_ <= 0 || (fd_ < 0 && quiet)) return;
  if (fd_ >= 0) {
    std::signal(SIGPIPE, SIG_IGN);  // a reader that went away fails the write (EPIPE), not the process
    report(0);
    return;
  }
  tty_ = isatty(STDERR_FILENO) == 1;
  schedule(0);
}

void ProgressReport::schedule(std::int64_t done) {
  // The first tick count of the next step (1 % or 10 %) after `done`.
  const std::int64_t step = done * steps_ / total_ + 1;
  next_ = step > steps_ ? kNever : (step * total_ + steps_ - 1) / steps_;
}

void ProgressReport::report(std::int64_t done) {
  if (fd_ >= 0) {
    char line[64];
    const int n = std::snprintf(line, sizeof line, "progress %lld %lld\n", static_cast<long long>(done),
                                static_cast<long long>(total_));
    if (write(fd_, line, static_cast<std::size_t>(n)) != n) {
      next_ = kNever;
      return;
    }
  } else {
    const bool last = !tty_ || done >= total_;  // a terminal's line is rewritten until the end
    std::fprintf(stderr, "%s%s: %3lld %% (t = %.4g s)%s", tty_ ? "\r" : "", label_,
                 static_cast<long long>(100 * done / total_), static_cast<double>(done) / rate_hz_, last ? "\n" : "");
  }
  schedule(done);
}

}  // namespace flexarm
