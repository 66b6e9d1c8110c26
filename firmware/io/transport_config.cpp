#include "io/transport_config.hpp"

#include <toml++/toml.h>

#include "app/executive.hpp"

namespace flexarm {

void read_transport_config(const toml::table& root, TransportConfig& t, ConfigErrors& errors) {
  TableReader r(root["transport"].as_table(), "transport", errors);
  t.kind = r.choice("kind", t.kind, {"lcm", "can"});
  t.lcm_url = r.text("lcm_url", t.lcm_url);
  t.peer_timeout_s = r.number("peer_timeout_s", t.peer_timeout_s, 0.01, 3600.0);
  t.telemetry_batch = static_cast<int>(r.integer("telemetry_batch", t.telemetry_batch, 1, kMaxTelemetryBatch));
  TableReader rt(r.subtable("realtime"), "transport.realtime", errors);
  t.firmware_rt.cpu = static_cast<int>(rt.integer("firmware_cpu", t.firmware_rt.cpu, -1, 1023));
  t.plant_rt.cpu = static_cast<int>(rt.integer("plant_cpu", t.plant_rt.cpu, -1, 1023));
  const int prio = static_cast<int>(rt.integer("fifo_priority", 0, 0, 99));
  const bool lock = rt.boolean("lock_memory", false);
  const int stack_kb = static_cast<int>(rt.integer("prefault_stack_kb", 0, 0, 1024));
  for (RealtimeSetup* s : {&t.firmware_rt, &t.plant_rt}) {
    s->fifo_priority = prio;
    s->lock_memory = lock;
    s->prefault_stack_kb = stack_kb;
  }
  t.firmware_phase = rt.number("firmware_phase", t.firmware_phase, 0.0, 0.8);
  rt.finish();
  r.finish();
}

}  // namespace flexarm
