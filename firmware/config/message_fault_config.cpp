#include "config/message_fault_config.hpp"

#include <toml++/toml.h>

namespace flexarm {

void read_message_faults(const toml::table& root, TransportConfig& transport, MessageFaultConfig& c,
                         ConfigErrors& errors) {
  TableReader r(root["faults"].as_table(), "faults", errors);
  c.drop_rate = r.number("drop_rate", c.drop_rate, 0.0, 1.0);
  c.corrupt_rate = r.number("corrupt_rate", c.corrupt_rate, 0.0, 1.0);
  c.delay_rate = r.number("delay_rate", c.delay_rate, 0.0, 1.0);
  c.duplicate_rate = r.number("duplicate_rate", c.duplicate_rate, 0.0, 1.0);
  c.reorder_rate = r.number("reorder_rate", c.reorder_rate, 0.0, 1.0);
  c.seed = static_cast<std::uint64_t>(r.integer("seed", static_cast<long>(c.seed), 0, 0x7FFFFFFFL));
  r.elsewhere("sensor");   // [[faults.sensor]]: the plant's sensor model
  r.elsewhere("process");  // [[faults.process]]
  r.elsewhere("flood");    // [[faults.flood]]: flood_fault_config.hpp
  r.finish();
  if (const std::string why = check(c); !why.empty()) errors.add("faults", why);
  apply_message_faults_to_can(c, transport, errors);
}

void apply_message_faults_to_can(const MessageFaultConfig& c, TransportConfig& transport, ConfigErrors& errors) {
  if (!c.any() || transport.kind != "can") return;
  can::FaultConfig& bus = transport.can.faults;
  if (bus.drop_rate > 0.0 || bus.corrupt_rate > 0.0 || bus.delay_rate > 0.0 || bus.duplicate_rate > 0.0)
    return errors.add("faults", "set the bus fault rates in [faults] or in [transport.can.faults], not both");
  if (c.reorder_rate > 0.0)
    return errors.add("faults.reorder_rate", "not on CAN: a frame out of order is a delayed one (use delay_rate)");
  bus.drop_rate = c.drop_rate;
  bus.corrupt_rate = c.corrupt_rate;
  bus.delay_rate = c.delay_rate;
  bus.duplicate_rate = c.duplicate_rate;
  bus.seed = c.seed;
}

}  // namespace flexarm
