#include "config/transport_config.hpp"

#include <toml++/toml.h>

#include <cmath>

#include "drivers/lcm/lcm_messages.hpp"

namespace flexarm {
namespace {

void read_can_config(TableReader& transport, CanTransportConfig& c, ConfigErrors& errors) {
  TableReader r(transport.subtable("can"), "transport.can", errors);
  const std::string profile = r.choice("profile", can::to_string(c.profile), {"fd", "classic"});
  can::parse_profile(profile.c_str(), c.profile);
  c.backend = r.choice("backend", c.backend, {"udp_multicast", "socketcan"});
  c.group = r.text("group", c.group);
  c.port = static_cast<int>(r.integer("port", c.port, 1, 65535));
  c.interface = r.text("interface", c.interface);
  c.pace = r.boolean("pace", c.pace);
  r.integer("hold_ticks", 10, 0, 1000);  // checked here, used as [safety] hold_ticks (safety_config.hpp)
  c.heartbeat_timeout_s = r.number("heartbeat_timeout_s", c.heartbeat_timeout_s, 0.15, 60.0);
  c.collect_phase = r.number("collect_phase", c.collect_phase, 0.1, 0.9);
  TableReader f(r.subtable("faults"), "transport.can.faults", errors);
  c.faults.drop_rate = f.number("drop_rate", c.faults.drop_rate, 0.0, 1.0);
  c.faults.corrupt_rate = f.number("corrupt_rate", c.faults.corrupt_rate, 0.0, 1.0);
  c.faults.delay_rate = f.number("delay_rate", c.faults.delay_rate, 0.0, 1.0);
  c.faults.duplicate_rate = f.number("duplicate_rate", c.faults.duplicate_rate, 0.0, 1.0);
  c.faults.seed = static_cast<std::uint64_t>(f.integer("seed", static_cast<long>(c.faults.seed), 0, 0x7FFFFFFFL));
  const std::string node = f.choice("outage_node", "none", {"none", "fc", "jd1", "jd2", "jd3", "base", "sgu", "piezo", "grip"});
  static const char* const kNodes[] = {"none", "fc", "jd1", "jd2", "jd3", "base", "sgu", "piezo", "grip"};
  for (std::uint32_t i = 0; i < 9; ++i)
    if (node == kNodes[i]) c.faults.outage_node = i;
  c.outage_start_s = f.number("outage_start_s", c.outage_start_s, 0.0, 1e6);
  c.outage_duration_s = f.number("outage_duration_s", c.outage_duration_s, 0.0, 1e6);
  const std::string enode = f.choice("error_node", "none", {"none", "fc", "jd1", "jd2", "jd3", "base", "sgu", "piezo", "grip"});
  for (std::uint32_t i = 0; i < 9; ++i)
    if (enode == kNodes[i]) c.faults.error_node = i;
  if (c.faults.error_node == 1) {
    // Over CAN the flight computer's SYNC is also the lockstep clock: a bus-off producer of it
    // stops every tick, so the case is refused rather than half modelled (docs/can.md, "Bus-off").
    errors.add("transport.can.faults.error_node",
               "\"fc\" is not supported: the flight computer's bus-off would silence SYNC, the clock of the "
               "run (use outage_node = \"fc\" for a silent flight computer); choose jd1, jd2, jd3, base, sgu, "
               "piezo or grip");
    c.faults.error_node = 0;
  }
  c.error_start_s = f.number("error_start_s", c.error_start_s, 0.0, 1e6);
  c.error_duration_s = f.number("error_duration_s", c.error_duration_s, 0.0, 1e6);
  std::string why;
  if (!can::validate(c.faults, why)) errors.add("transport.can.faults", why);
  f.finish();
  r.finish();
}

}  // namespace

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
  read_can_config(r, t.can, errors);
  r.finish();
}

void set_can_ticks(CanTransportConfig& c, double rate_hz) {
  c.heartbeat_timeout_ticks = std::llround(c.heartbeat_timeout_s * rate_hz);
  c.faults.outage_start_tick = std::llround(c.outage_start_s * rate_hz);
  c.faults.outage_ticks = std::llround(c.outage_duration_s * rate_hz);
  c.faults.error_start_tick = std::llround(c.error_start_s * rate_hz);
  c.faults.error_ticks = std::llround(c.error_duration_s * rate_hz);
  c.faults.bus_off_recovery_ticks = can::bus_off_recovery_ticks(can::profile_spec(c.profile).nominal_bps, rate_hz);
}

void check_can_rate(const CanTransportConfig& c, double rate_hz, ConfigErrors& errors) {
  const double want = can::profile_spec(c.profile).tick_rate_hz;
  if (std::fabs(rate_hz - want) > 1e-9)
    errors.add("transport.can.profile", std::string("the ") + can::to_string(c.profile) + " profile's frame schedule is for " +
                                            std::to_string(static_cast<int>(want)) + " Hz, but [scenario] rate_hz is " +
                                            std::to_string(rate_hz) + " (set rate_hz = " +
                                            std::to_string(static_cast<int>(want)) + ")");
}

}  // namespace flexarm
