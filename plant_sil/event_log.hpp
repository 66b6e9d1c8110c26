#pragma once
// LCM event-log writer (the format of lcm-logger, readable by lcm-logplayer and Python's
// lcm.EventLog). Used by the in-process harness and by the SIL plant, which records every
// message of the run itself so that no extra logger process wakes for each message.

#include <lcm/eventlog.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace flexarm {

class EventLogWriter {
 public:
  explicit EventLogWriter(const std::string& path) : log_(lcm_eventlog_create(path.c_str(), "w")), buf_(1 << 16) {}
  ~EventLogWriter() { close(); }
  EventLogWriter(const EventLogWriter&) = delete;
  EventLogWriter& operator=(const EventLogWriter&) = delete;

  bool ok() const { return log_ != nullptr && ok_; }

  void write_raw(const char* channel, const void* data, std::uint32_t size, std::int64_t utime) {
    if (!log_) return;
    lcm_eventlog_event_t ev;
    ev.eventnum = 0;
    ev.timestamp = utime;
    ev.channellen = static_cast<int32_t>(std::strlen(channel));
    ev.datalen = static_cast<int32_t>(size);
    ev.channel = const_cast<char*>(channel);
    ev.data = const_cast<void*>(data);
    if (lcm_eventlog_write_event(log_, &ev) != 0) ok_ = false;
  }

  template <typename Msg>
  void write(const char* channel, const Msg& msg, std::int64_t utime) {
    const int n = msg.getEncodedSize();
    if (static_cast<size_t>(n) > buf_.size()) buf_.resize(static_cast<size_t>(n));  // run info only
    if (msg.encode(buf_.data(), 0, n) != n) {
      ok_ = false;
      return;
    }
    write_raw(channel, buf_.data(), static_cast<std::uint32_t>(n), utime);
  }

  void flush() {
    if (log_) std::fflush(log_->f);
  }
  void close() {
    if (log_) lcm_eventlog_destroy(log_);
    log_ = nullptr;
  }

 private:
  lcm_eventlog_t* log_;
  std::vector<std::uint8_t> buf_;
  bool ok_ = true;
};

}  // namespace flexarm
