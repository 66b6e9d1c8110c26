#pragma once
// [safety]: the one safe-state policy of the run (docs/sil.md, "Safety"), read by both
// processes: the flight software's mode manager and sample monitor, and the plant's actuators
// (LCM plant, CAN actuator nodes), which hold a missing command for the same hold_ticks.

#include <string>

#include "core/cycle/safety_policy.hpp"
#include "platform/config_reader.hpp"

namespace toml {
inline namespace v3 {
class table;
}
}  // namespace toml

namespace flexarm {

// Configuration key of each sensor group, in SensorGroup's order.
extern const char* const kSensorGroupKeys[kSensorGroups];

// The cycle's policy and limits (core/cycle/safety_policy.hpp), and what the hosts do with a
// restarted peer.
struct SafetyConfig : SafetyPolicy {
  // The peer came back with a new boot epoch (a restart): "stop" the run naming the cause, or
  // "resync" (the flight software starts again from the new peer's first sample, through the
  // safe state and a recovery; the actuators stay safe until its commands come).
  std::string on_peer_restart = "stop";
};

// Reads [safety]. hold_ticks is also accepted as [transport.can] hold_ticks (its first home):
// both set and different is an error naming both.
void read_safety_config(const toml::table& root, SafetyConfig& out, ConfigErrors& errors);

}  // namespace flexarm
