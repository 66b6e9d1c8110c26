#pragma once
// The firmware's executive: one rate group at the control rate. Each cycle takes the
// latest sensor sample, validates it, runs the controller step, publishes the command,
// the controller telemetry and the cycle's timing (F Prime rate-group style: cycle slips,
// deadline misses, worst execution time). Two clocks:
//  - lockstep: the cycle is driven by the plant's samples (deterministic);
//  - real time: absolute deadlines on CLOCK_MONOTONIC (clock_nanosleep TIMER_ABSTIME);
//    overrun policy "skip": missed deadlines are counted as slips and not run late.
// After boot() nothing allocates, locks or throws.

#include <flexarm/actuator_cmd_t.hpp>
#include <flexarm/run_control_t.hpp>
#include <flexarm/sensor_sample_t.hpp>

#include "fsw/telemetry_link.hpp"
#include "platform/clock.hpp"
#include "platform/timing_histogram.hpp"
#include "core/control/composite_controller.hpp"
#include "drivers/lcm/lcm_bus.hpp"

namespace flexarm {

struct ExecutiveOptions {
  bool realtime = false;
  double peer_timeout_s = 2.0;    // no sample for this long: stop with an error
  double phase = 0.25;            // real time: cycle start after the sample's arrival, in periods
  // Test hook for the overload test: busy-wait this long in every `inject_every`-th cycle.
  double inject_load_us = 0.0;
  int inject_every = 0;
  std::int64_t last_tick = -1;    // stop after this tick (-1: run until the plant says stop)
};

struct ExecutiveStats {
  std::int64_t cycles = 0;
  std::int64_t samples_received = 0;
  std::int64_t rejected_samples = 0;
  std::int64_t lost_samples = 0;
  std::int64_t commands_sent = 0;
  std::int64_t publish_failures = 0;
  std::int64_t cycle_slips = 0;
  std::int64_t deadline_misses = 0;
  std::int64_t cycles_without_sample = 0;
  std::int64_t superseded_samples = 0;  // accepted, then replaced by a newer one before a cycle used it
  double max_exec_us = 0.0;
  std::int64_t last_tick = -1;
  TimingHistogram exec_us;          // per cycle, fixed buffers
  TimingHistogram wake_latency_us;  // real time only
};

enum class ExecutiveExit { kStopped, kPeerTimeout, kBusError };

class FirmwareExecutive {
 public:
  // telemetry_batch: cycles per telemetry/timing message, 1..kMaxTelemetryBatch.
  FirmwareExecutive(const ControllerParams& params, const AvscGain& gain, LcmBus& bus, int telemetry_batch);
  bool boot(std::string& err);  // subscribes; may allocate
  // Publishes heartbeats until the first sample arrives (or the peer timeout passes).
  bool wait_for_plant(double timeout_s);
  ExecutiveExit run(const ExecutiveOptions& opts);
  // Publishes the telemetry and timing records not yet sent (at stop).
  void flush_telemetry() { telemetry_.flush(); }
  const ExecutiveStats& stats() const { return stats_; }
  std::int64_t publish_failures() const { return stats_.publish_failures + telemetry_.publish_failures(); }

  // Lockstep step: waits up to timeout_us for messages, runs one cycle if a new valid
  // sample arrived. Returns true if a cycle ran.
  bool lockstep_step(std::int64_t timeout_us);
  bool stop_requested() const { return stop_; }
  const SensorSample& current_sample() const { return current_; }

  // One cycle on a sample already received (exposed for tests and benchmarks).
  void cycle(const SensorSample& s, std::int64_t start_ns, double latency_us, double period_us);
  void set_injected_load(double us, int every) {
    inject_load_us_ = us;
    inject_every_ = every;
  }

 private:
  static void on_sample(const char*, const std::uint8_t* data, std::uint32_t size, void* self);
  static void on_control(const char*, const std::uint8_t* data, std::uint32_t size, void* self);
  void accept(const SensorSample& in);
  ExecutiveExit run_lockstep(const ExecutiveOptions& opts);
  ExecutiveExit run_realtime(const ExecutiveOptions& opts);

  CompositeController controller_;
  ControllerState state_;
  LcmBus& bus_;
  ExecutiveStats stats_;
  // Decode buffer of the receive handler, and the newest accepted sample.
  SensorSample incoming_;
  SensorSample current_;
  bool current_new_ = false;
  bool stop_ = false;
  std::int64_t last_cycle_start_ns_ = 0;
  bool bus_error_ = false;
  double inject_load_us_ = 0.0;
  int inject_every_ = 0;
  sensor_sample_t m_sample_;
  actuator_cmd_t m_cmd_;
  TelemetryLink telemetry_;
  run_control_t m_control_;
  ActuatorCommand cmd_;
  ControllerTelemetry tm_;
};

}  // namespace flexarm
