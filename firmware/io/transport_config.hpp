#pragma once
// [transport] section, read by both SIL processes (each uses its own part; the keys of the
// other are validated too, so that a typo is an error in either process).

#include <string>

#include "app/realtime_setup.hpp"
#include "config/config_reader.hpp"

namespace flexarm {

struct TransportConfig {
  std::string kind = "lcm";
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  double peer_timeout_s = 2.0;
  int telemetry_batch = 10;      // control cycles per telemetry / timing message
  RealtimeSetup firmware_rt;     // [transport.realtime] firmware_cpu, fifo_priority, ...
  RealtimeSetup plant_rt;        // plant_cpu, fifo_priority, ...
  double firmware_phase = 0.25;  // real time: firmware cycle start after the sample, in periods
};

void read_transport_config(const toml::table& root, TransportConfig& out, ConfigErrors& errors);

}  // namespace flexarm
