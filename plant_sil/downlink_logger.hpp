#pragma once
// The flight software's LCM downlink as the SIL plant records it: its run info, controller
// telemetry and timing batches, mode events and run control go to the run's event log as they arrive,
// over either control transport. Before the run only the firmware publishes on RUN_CONTROL
// (heartbeats), so a message there means it is up and waiting.

#include <csignal>
#include <cstdint>
#include <string>

#include "drivers/lcm/lcm_bus.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/run_identity.hpp"
#include "event_log.hpp"
#include "platform/clock.hpp"

namespace flexarm {

class DownlinkLogger {
 public:
  // id: the run's identity; messages of another run go to FLEXARM_FOREIGN, counted.
  DownlinkLogger(LcmBus& bus, EventLogWriter& log, const RunIdentity& id = RunIdentity{})
      : bus_(bus), log_(log), run_id_(id.run_id) {}
  // Subscribes (init time; may allocate).
  bool boot(std::string& err) {
    return bus_.subscribe("FLEXARM_(TELEMETRY|TIMING|RUN_INFO|MODE)", &DownlinkLogger::on_message, this, 256, err) &&
           bus_.subscribe(kChannelRunControl, &DownlinkLogger::on_control, this, 64, err);
  }
  bool firmware_heard() const { return firmware_heard_; }
  std::int64_t foreign_messages() const { return foreign_; }
  // Waits for the firmware's run info or heartbeats. False with err on timeout, signal or error.
  bool wait_for_firmware(double timeout_s, const volatile std::sig_atomic_t& stop, std::string& err) {
    const std::int64_t t_boot = monotonic_ns();
    while (!firmware_heard_) {
      if (stop) return (err = "interrupted before the firmware appeared"), false;
      if (monotonic_ns() - t_boot > static_cast<std::int64_t>(timeout_s * 1e9))
        return (err = "no firmware on the bus within " + std::to_string(timeout_s) + " s"), false;
      if (bus_.wait_and_handle(20000) < 0) return (err = "LCM transport error"), false;
    }
    return true;
  }
  // Logs what arrives for wait_ms more (the firmware's last telemetry batches at stop).
  void collect_tail(std::int64_t wait_ms) {
    for (const std::int64_t until = monotonic_ns() + wait_ms * 1000000; monotonic_ns() < until;)
      if (bus_.wait_and_handle((until - monotonic_ns()) / 1000 + 1) < 0) break;
  }

 private:
  // Every message of the run starts with its identity (lcm_messages.hpp kIdentityOffset).
  bool of_this_run(const std::uint8_t* data, std::uint32_t size) const {
    if (size < static_cast<std::uint32_t>(kIdentityOffset + 8)) return true;  // not ours to judge: logged as it came
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v = (v << 8) | data[kIdentityOffset + i];
    return static_cast<std::int64_t>(v) == run_id_;
  }
  static void on_message(const char* ch, const std::uint8_t* data, std::uint32_t size, void* self) {
    auto* d = static_cast<DownlinkLogger*>(self);
    const bool ours = d->of_this_run(data, size);
    if (!ours) ++d->foreign_;
    d->log_.write_raw(ours ? ch : kChannelForeign, data, size, wall_time_us());
  }
  static void on_control(const char* ch, const std::uint8_t* data, std::uint32_t size, void* self) {
    on_message(ch, data, size, self);
    auto* d = static_cast<DownlinkLogger*>(self);
    if (d->of_this_run(data, size)) d->firmware_heard_ = true;
  }

  LcmBus& bus_;
  EventLogWriter& log_;
  std::int64_t run_id_;
  std::int64_t foreign_ = 0;
  bool firmware_heard_ = false;
};

}  // namespace flexarm
