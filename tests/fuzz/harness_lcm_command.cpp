// Fuzz harness: the bytes of an LCM message as the plant and the firmware receive them on
// the control channels. The same bytes go to the real receive handlers
//  - LcmPlantNode::on_command (the plant: FLEXARM_COMMAND, actuator_cmd_t, logged, checked);
//  - LcmLink::on_control (the firmware: FLEXARM_RUN_CONTROL, run_control_t, STOP);
// each on a fresh node / link. Properties: every command is counted once, as received and
// as accepted or rejected; an accepted command is finite and a second copy of it is rejected
// (duplicate); the firmware stops exactly on a well-formed STOP with seq >= 0.
// Accepted: the plant applied the command, or the firmware decoded a run control message.

#include <cmath>
#include <cstdint>
#include <cstring>

#include <flexarm/actuator_cmd_t.hpp>
#include <flexarm/run_control_t.hpp>

#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/message_crc.hpp"
#include "event_log.hpp"
#include "fsw/lcm_link.hpp"
#include "fuzz_target.hpp"
#include "lcm_plant_node.hpp"
#include "plant.hpp"
#include "plant_config.hpp"
#include "sensors.hpp"

namespace flexarm::fuzz {
namespace {

struct PlantSide {
  PlantConfig cfg;  // the built-in defaults (the paper scenario)
  Plant plant{cfg.params};
  SensorModel sensors{cfg.sensors};
  LcmBus bus;                       // never opened: the handler only decodes, logs and counts
  EventLogWriter log{"/dev/null"};  // the run's log, as the plant writes it
};

bool plant_accepts(const std::uint8_t* raw, std::uint32_t n) {
  static PlantSide side;
  {  // as they are: only a valid CRC passes
    LcmPlantNode as_is(side.plant, side.sensors, side.cfg.scenario.rate_hz, /*lockstep=*/true, 10, side.bus, side.log);
    as_is.assume_published(INT64_MAX / 2);
    LcmPlantNode::on_command(kChannelCommand, raw, n, &as_is);
    FUZZ_CHECK(as_is.stats().commands_rejected == 1 || message_crc_ok(raw, static_cast<int>(n)));
  }
  // Sealed with a valid CRC, so that the fuzzer gets past it to the decoder and the checks.
  static std::uint8_t data[1 << 16];
  std::memcpy(data, raw, n);
  if (n > static_cast<std::uint32_t>(kCrcBytes)) write_message_crc(data, static_cast<int>(n));
  LcmPlantNode node(side.plant, side.sensors, side.cfg.scenario.rate_hz, /*lockstep=*/true, 10, side.bus, side.log);
  node.assume_published(INT64_MAX / 2);  // any tick may be answered
  LcmPlantNode::on_command(kChannelCommand, data, n, &node);
  const LcmPlantStats first = node.stats();
  FUZZ_CHECK(first.commands_received == 1);
  FUZZ_CHECK(first.commands_rejected == 0 || first.commands_rejected == 1);
  if (first.commands_rejected == 1) return false;

  actuator_cmd_t m{};
  FUZZ_CHECK(m.decode(data, 0, static_cast<int>(n)) == static_cast<int>(n));
  bool finite = std::isfinite(m.uj_N);
  for (double v : m.tau_Nm) finite = finite && std::isfinite(v);
  for (double v : m.fm_N) finite = finite && std::isfinite(v);
  FUZZ_CHECK(finite);
  // The same message twice. Lockstep: a copy (an answer to a retransmitted sample), counted,
  // not a second command.
  LcmPlantNode::on_command(kChannelCommand, data, n, &node);
  FUZZ_CHECK(node.stats().commands_received == 1 && node.stats().duplicate_commands == 1 &&
             node.stats().commands_rejected == 0);
  // Real time: a duplicate, rejected.
  LcmPlantNode rt(side.plant, side.sensors, side.cfg.scenario.rate_hz, /*lockstep=*/false, 10, side.bus, side.log);
  rt.assume_published(INT64_MAX / 2);
  LcmPlantNode::on_command(kChannelCommand, data, n, &rt);
  LcmPlantNode::on_command(kChannelCommand, data, n, &rt);
  FUZZ_CHECK(rt.stats().commands_received == 2 && rt.stats().commands_rejected == 1 && rt.stats().duplicate_commands == 0);
  return true;
}

bool firmware_decodes_run_control(const std::uint8_t* data, std::uint32_t n) {
  static LcmBus bus;  // never opened
  LcmLink link(bus, 1000.0);
  LcmLink::on_control(kChannelRunControl, data, n, &link);
  run_control_t m{};
  const bool decoded = m.decode(data, 0, static_cast<int>(n)) == static_cast<int>(n);
  // A STOP is obeyed only from this run (identity 0 here) and not from ourselves.
  FUZZ_CHECK(link.stop_requested() ==
             (decoded && m.command == run_control_t::CMD_STOP && m.seq >= 0 && m.run_id == 0));
  FUZZ_CHECK(link.stats().samples_received == 0 && link.stats().rejected_samples == 0);
  return decoded;
}

}  // namespace

bool fuzz_one(const std::uint8_t* data, std::size_t size) {
  if (size > (1u << 16)) return false;
  const auto n = static_cast<std::uint32_t>(size);
  const bool command = plant_accepts(data, n);
  const bool control = firmware_decodes_run_control(data, n);
  return command || control;
}

}  // namespace flexarm::fuzz
