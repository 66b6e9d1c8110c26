#pragma once
// [faults]: the one fault table of a run (docs/sil.md "Faults"), read by both processes. Its
// scalar keys are the message faults of the control transport, LCM or CAN alike:
//   drop_rate, corrupt_rate, delay_rate, duplicate_rate, reorder_rate (per message or frame), seed;
// its arrays are [[faults.sensor]] (plant_sil/plant_config.cpp) and [[faults.process]]
// (process_fault_config.hpp), read by their own readers. Over CAN the rates are the bus
// faults of [transport.can.faults] (which stays for its outage window): both setting a rate is
// an error, and reorder is refused there (a frame out of order is a delayed one: delay_rate).

#include "config/transport_config.hpp"
#include "drivers/lcm/message_faults.hpp"
#include "platform/config_reader.hpp"

namespace flexarm {

// Reads [faults]' scalar keys into out (and, for a CAN run, into transport.can.faults).
void read_message_faults(const toml::table& root, TransportConfig& transport, MessageFaultConfig& out,
                         ConfigErrors& errors);
// For a CAN run, the rates into transport.can.faults (again once the command line has set the
// transport's kind).
void apply_message_faults_to_can(const MessageFaultConfig& c, TransportConfig& transport, ConfigErrors& errors);

}  // namespace flexarm
