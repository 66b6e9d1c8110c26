#pragma once
// The spacecraft arm on LCM, as the SIL plant runs it (docs/sil.md): it publishes sample k on
// FLEXARM_SAMPLE and applies the flight software's command k over [t_k, t_k+1), with the tick
// semantics of docs/model.md §8:
//  - lockstep: publish sample k, wait for command k, advance;
//  - real time: paced to wall time (absolute deadlines); over [t_k, t_k+1) it applies the
//    latest command received by 0.9 of the period (the age is counted, not assumed); with no
//    command yet, or one older than the peer timeout, the safe actuator state.
// It is the run's logger: every message of the run goes to the event log as it arrives
// (truth, samples, commands, the firmware's telemetry and run info), so that no extra process
// wakes for each message. Same shape as CanArmNodes (can_arm_nodes.hpp), its CAN sibling.

#include <csignal>
#include <cstdint>
#include <string>
#include <vector>

#include <flexarm/actuator_cmd_t.hpp>
#include <flexarm/plant_truth_t.hpp>
#include <flexarm/sensor_sample_t.hpp>

#include "drivers/lcm/lcm_bus.hpp"
#include "event_log.hpp"
#include "plant.hpp"
#include "sensors.hpp"

namespace flexarm {

struct LcmPlantStats {
  std::int64_t samples_sent = 0;
  std::int64_t commands_received = 0;      // every command message (the bad ones also count as rejected)
  std::int64_t commands_rejected = 0;      // malformed, non-finite, duplicate or reordered
  std::int64_t stale_ticks = 0;            // real time: ticks that applied an older command
  std::int64_t max_command_age_ticks = 0;
  std::vector<double> rtt_us;              // lockstep: sample published -> command k received (preallocated)
};

class LcmPlantNode {
 public:
  LcmPlantNode(const Plant& plant, const SensorModel& sensors, double rate_hz, bool lockstep, LcmBus& bus,
               EventLogWriter& log);
  // Subscribes to the commands (init time; may allocate).
  bool boot(std::string& err);
  // Ticks 0 .. n_ticks - 1. Exit code: 0, 3 (firmware lost or interrupted), 2 (plant
  // diverged), 4 (transport error), with msg saying why.
  int run(PlantState& state, std::int64_t n_ticks, double timeout_s, const volatile std::sig_atomic_t& stop,
          bool quiet, std::string& msg);
  // Tells the firmware to stop (RUN_CONTROL STOP at tick).
  void send_stop(std::int64_t tick);
  const LcmPlantStats& stats() const { return stats_; }

  // The receive handler LCM calls with each command's bytes (subscribed by boot()); public so
  // that the fuzz harnesses (tests/fuzz) feed it bytes exactly as LCM would.
  static void on_command(const char* ch, const std::uint8_t* data, std::uint32_t size, void* self);

 private:
  bool publish_sample(const PlantState& state, std::int64_t k, std::int64_t& t_pub_ns);
  // The command to apply over [t_k, t_k+1); 0 or an exit code with msg.
  int command_for(std::int64_t k, std::int64_t t_start, double timeout_s, const volatile std::sig_atomic_t& stop,
                  ActuatorCommand& out, std::string& msg);

  const Plant& plant_;
  const SensorModel& sensors_;
  double rate_hz_;
  std::int64_t period_ns_;
  bool lockstep_;
  LcmBus& bus_;
  EventLogWriter& log_;
  LcmPlantStats stats_;
  actuator_cmd_t m_cmd_;
  sensor_sample_t m_sample_;
  plant_truth_t m_truth_;
  SensorSample sample_;
  ActuatorCommand latest_;           // newest accepted command
  std::int64_t latest_tick_ = -1;
  std::int64_t last_cmd_ns_ = 0;     // lockstep: when the last command arrived
};

}  // namespace flexarm
