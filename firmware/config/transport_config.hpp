#pragma once
// [transport] section, read by both SIL processes (each uses its own part; the keys of the
// other are validated too, so that a typo is an error in either process).

#include <cstdint>
#include <string>

#include "drivers/can/can_messages.hpp"
#include "drivers/can/fault_injector.hpp"
#include "drivers/can/udp_multicast_bus.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "platform/config_reader.hpp"
#include "platform/realtime_setup.hpp"

namespace flexarm {

// [transport.can] and [transport.can.faults]: the arm's CAN bus (docs/can.md).
struct CanTransportConfig {
  can::Profile profile = can::Profile::kFd;
  std::string backend = "udp_multicast";  // or "socketcan"
  std::string group = can::kDefaultGroup;  // udp_multicast IPv4 group
  int port = can::kDefaultPort;
  std::string interface = "vcan0";        // socketcan interface
  bool pace = false;                      // pace frames to the bit rate (worst-case stuffing)
  double heartbeat_timeout_s = 0.35;      // a node silent this long is lost (3.5 heartbeat periods)
  std::int64_t heartbeat_timeout_ticks = 0;  // heartbeat_timeout_s at the run's rate (set_can_ticks)
  double collect_phase = 0.6;             // real time: the flight computer computes this fraction of a period after SYNC
  can::FaultConfig faults;                // seeded bus faults, applied by every sender
  double outage_start_s = 0.0;            // [transport.can.faults] outage window of outage_node
  double outage_duration_s = 0.0;
  double error_start_s = 0.0;             // [transport.can.faults] transmit-error window of error_node (bus-off)
  double error_duration_s = 0.0;
};

// A peer silent this long is lost: [transport] peer_timeout_s's default, and that of every
// component that takes one.
inline constexpr double kDefaultPeerTimeoutS = 2.0;

struct TransportConfig {
  std::string kind = "lcm";
  std::string lcm_url = kDefaultLcmUrl;
  double peer_timeout_s = kDefaultPeerTimeoutS;
  int telemetry_batch = kMaxTelemetryBatch;  // control cycles per telemetry / timing message
  RealtimeSetup firmware_rt;     // [transport.realtime] firmware_cpu, fifo_priority, ...
  RealtimeSetup plant_rt;        // plant_cpu, fifo_priority, ...
  double firmware_phase = 0.25;  // real time: firmware cycle start after the sample, in periods
  CanTransportConfig can;
};

void read_transport_config(const toml::table& root, TransportConfig& out, ConfigErrors& errors);

// Converts every time of [transport.can] to ticks of the control rate, once, for both processes:
// the heartbeat timeout and the outage and error windows (rounded to the nearest tick), and the
// bus-off recovery time (128 x 11 recessive bits at the profile's nominal bit rate, rounded up).
void set_can_ticks(CanTransportConfig& c, double rate_hz);

// The CAN profile runs at the tick rate its DBC was designed for: adds an error otherwise.
void check_can_rate(const CanTransportConfig& c, double rate_hz, ConfigErrors& errors);

}  // namespace flexarm
