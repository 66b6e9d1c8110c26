#pragma once
// The in-process run, one source for flexarm_sim (its event log) and the Python module
// flexarm_native (the payloads in memory): the configuration and the AVSC gain, the run info,
// the tick loop and the messages it logs per tick (truth, sample, command, telemetry batches),
// stamped with simulated time. Only the sink differs: EventLogWriter or PayloadBuffers.

#include <flexarm/ctrl_telemetry_batch_t.hpp>
#include <flexarm/mode_event_t.hpp>
#include <flexarm/run_info_t.hpp>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "closed_loop.hpp"
#include "truth_message.hpp"
#include "config/controller_config.hpp"
#include "config/gain_table.hpp"
#include "config/safety_config.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "platform/exit_codes.hpp"
#include "platform/progress.hpp"
#include "platform/signals.hpp"

namespace flexarm {

struct SimRequest {
  std::string config_text;                // the TOML document ("": the built-in defaults)
  std::string config_name;                // its name in messages (flexarm_sim: the --config file)
  std::string gain_path;                  // a gain table file (flexarm_sim --gain), or
  std::optional<std::string> gain_table;  // its text (flexarm_native); neither: the compiled-in gain
  std::string controller, switching, avsc;  // overrides of the configuration ("": none)
};

struct SimSetup {
  PlantConfig plant;
  ControllerParams ctrl;
  SafetyConfig safety;  // [safety]: the flight cycle's policy and limits, as in the firmware
  ResolvedGain gain;
  std::string config_text;  // the exact text loaded, for the run info
};

// The plant's, the controller's and the safety configuration with the overrides; "" when valid,
// else the message (flexarm_sim prints it and exits kExitBadConfiguration).
std::string configure_sim(const SimRequest& r, SimSetup& s);

// The run info message of a run of s (logged first, at time 0).
run_info_t sim_run_info(const SimSetup& s, const std::string& git_commit, const std::string& tool_versions);

// Ticks of a run of duration_s.
long long sim_ticks(const SimSetup& s, double duration_s);

// Telemetry batches of a run of n_ticks (the last may be partial).
inline long long sim_telemetry_batches(long long n_ticks) {
  return (n_ticks + kMaxTelemetryBatch - 1) / kMaxTelemetryBatch;
}

struct SimStop {
  int code = kExitOk;
  std::string why;
};

// Runs n ticks into sink, stamped with simulated time; why it stopped early, if it did. Sink:
// write(channel, msg, utime), flush() -> false on a failure, error(). Allocation-free when
// the sink is (PayloadBuffers, reserved).
template <typename Sink>
SimStop run_sim_loop(ClosedLoop& loop, const ControllerParams& ctrl, const ScenarioParams& sc, long long n_ticks,
                     ProgressReport& progress, Sink& sink) {
  sensor_sample_t m_sample{};  // identity 0: the in-process harness is no run of the SIL
  actuator_cmd_t m_cmd{};
  ctrl_telemetry_batch_t m_tm{};  // batched as the firmware does by default (full batches)
  m_tm.count = 0;
  plant_truth_t m_truth;
  mode_event_t m_mode{};
  for (long long k = 0; k < n_ticks; ++k) {
    loop.step();
    const CycleOutput& out = loop.output();
    const std::int64_t utime = std::llround(sc.tick_time(k) * 1e6);
    to_truth_message(loop.plant(), loop.state_at_sample(), k, sc.tick_time(k), m_truth);
    to_lcm(loop.sample(), m_sample);
    to_lcm(loop.command(), m_cmd);
    // Controller records exist for the ticks that ran it (as the firmware downlinks them).
    if (out.controller_ran) to_lcm(ctrl, loop.telemetry(), m_tm.records[m_tm.count++]);
    sink.write(kChannelTruth, m_truth, utime);
    sink.write(kChannelSample, m_sample, utime);
    sink.write(kChannelCommand, m_cmd, utime);
    for (int i = 0; i < out.event_count; ++i) {
      to_lcm(out.events[i], m_mode);
      sink.write(kChannelMode, m_mode, utime);
    }
    if (m_tm.count == kMaxTelemetryBatch || (k + 1 == n_ticks && m_tm.count > 0)) {
      sink.write(kChannelTelemetry, m_tm, utime);
      m_tm.count = 0;
    }
    if (!loop.state().q.allFinite())
      return {kExitPlantDiverged, "plant state became non-finite at tick " + std::to_string(k)};
    if (k % 1000 == 0 && !sink.flush()) return {kExitIo, sink.error()};
    if (stop_signalled()) {
      if (m_tm.count > 0) sink.write(kChannelTelemetry, m_tm, utime);  // the last, partial batch
      return {kExitInterrupted, std::string("interrupted by ") + stop_signal_name() + " after tick " +
                                    std::to_string(k) + "; the log holds ticks 0.." + std::to_string(k)};
    }
    progress.ticks_done(k + 1);
  }
  return {};
}

// The loop's channels (run_sim_loop's order) and their payloads in memory, each channel's
// encoded messages concatenated: the bytes flexarm_sim logs. Reserved once for a run; a write
// beyond the reservation fails (error()) rather than allocate in the loop.
class PayloadBuffers {
 public:
  static constexpr std::array<const char*, 5> kChannels = {kChannelTruth, kChannelSample, kChannelCommand,
                                                           kChannelTelemetry, kChannelMode};

  void reserve(long long n_ticks);
  const std::vector<std::uint8_t>& payloads(std::size_t channel) const { return buf_[channel]; }

  template <typename Msg>
  void write(const char* channel, const Msg& msg, std::int64_t /*utime*/) {
    const std::size_t i = index_of(channel);
    const int n = msg.getEncodedSize();
    if (!error_.empty()) return;
    if (i == kChannels.size()) {
      error_ = std::string(channel) + " is not a channel of the loop";
      return;
    }
    std::vector<std::uint8_t>& b = buf_[i];
    const std::size_t at = b.size();
    if (at + static_cast<std::size_t>(n) > b.capacity()) {
      error_ = std::string("the payloads of ") + channel + " exceed their reservation";
      return;
    }
    b.resize(at + static_cast<std::size_t>(n));
    if (msg.encode(b.data() + at, 0, n) != n) error_ = std::string("cannot encode a message for ") + channel;
  }
  bool flush() const { return error_.empty(); }
  const std::string& error() const { return error_; }

 private:
  static std::size_t index_of(const char* channel) {  // kChannels.size(): not a loop channel
    std::size_t i = 0;
    while (i < kChannels.size() && std::strcmp(channel, kChannels[i]) != 0) ++i;
    return i;
  }
  std::array<std::vector<std::uint8_t>, kChannels.size()> buf_;
  std::string error_;
};

}  // namespace flexarm
