#pragma once
// LCM event-log writer (the format of lcm-logger, readable by lcm-logplayer and Python's
// lcm.EventLog). Used by the in-process harness and by the SIL plant, which records every
// message of the run itself so that no extra logger process wakes for each message.

#include <lcm/eventlog.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace flexarm {

// Every write is checked: the first failure (a short write, a failed flush or close: a full
// disk, an I/O error) is kept with errno, ok() turns false and stays false, and error() names
// the file and the cause. The writers' callers look at flush()'s and close()'s result at
// tick boundaries and end the run with kExitIo (platform/exit_codes.hpp): never a silently
// short log.
class EventLogWriter {
 public:
  explicit EventLogWriter(const std::string& path)
      : path_(path), log_(lcm_eventlog_create(path.c_str(), "w")), buf_(1 << 16) {
    if (log_ == nullptr) fail_with(errno, "cannot create");
  }
  ~EventLogWriter() { close(); }
  EventLogWriter(const EventLogWriter&) = delete;
  EventLogWriter& operator=(const EventLogWriter&) = delete;

  bool ok() const { return error_errno_ < 0; }
  const std::string& path() const { return path_; }
  // "<path>: <what> (<strerror>)" after a failure, else "".
  std::string error() const {
    if (ok()) return "";
    return path_ + ": " + what_ + (error_errno_ > 0 ? std::string(" (") + std::strerror(error_errno_) + ")" : "");
  }

  void write_raw(const char* channel, const void* data, std::uint32_t size, std::int64_t utime) {
    if (!log_ || !ok()) return;
    lcm_eventlog_event_t ev;
    ev.eventnum = 0;
    ev.timestamp = utime;
    ev.channellen = static_cast<int32_t>(std::strlen(channel));
    ev.datalen = static_cast<int32_t>(size);
    ev.channel = const_cast<char*>(channel);
    ev.data = const_cast<void*>(data);
    errno = 0;
    if (lcm_eventlog_write_event(log_, &ev) != 0) fail_with(errno, "write failed, the log is incomplete");
  }

  template <typename Msg>
  void write(const char* channel, const Msg& msg, std::int64_t utime) {
    const int n = msg.getEncodedSize();
    if (static_cast<size_t>(n) > buf_.size()) buf_.resize(static_cast<size_t>(n));  // run info only
    if (msg.encode(buf_.data(), 0, n) != n) {
      fail_with(0, std::string("cannot encode a message for ") + channel);
      return;
    }
    write_raw(channel, buf_.data(), static_cast<std::uint32_t>(n), utime);
  }

  // Pushes the buffered events to the file. False (error() says why) if this or any earlier
  // write failed.
  bool flush() {
    if (log_ && ok() && (std::fflush(log_->f) != 0 || std::ferror(log_->f)))
      fail_with(errno, "write failed, the log is incomplete");
    return ok();
  }
  // Flushes and closes (once; later calls return the same verdict). The flush is where a
  // full disk shows (lcm_eventlog_destroy's own fflush and fclose report nothing).
  bool close() {
    if (!log_) return ok();
    flush();
    lcm_eventlog_destroy(log_);
    log_ = nullptr;
    return ok();
  }

 private:
  void fail_with(int err, const std::string& what) {
    if (!ok()) return;  // the first failure is the cause
    error_errno_ = err;
    what_ = what;
  }

  std::string path_;
  lcm_eventlog_t* log_;
  std::vector<std::uint8_t> buf_;
  int error_errno_ = -1;  // -1: no failure; 0: a failure without errno
  std::string what_;
};

}  // namespace flexarm
