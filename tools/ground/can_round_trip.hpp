#pragma once
// The actuator command as the arm's actuator nodes decode it: the flight computer's packing
// (can::pack_command, float32 in the FD profile, scaled integers in the classical one) and the
// nodes' CommandAssembler, the same code the SIL runs over CAN. A CAN run's log records the
// command the nodes applied (FLEXARM_COMMAND), so a replayed command, on the host
// (flexarm_replay) or from the Cortex-M7 image (flexarm_pil_can_commands), is passed through
// this before it is compared with it.
//
// Stateful, as on the bus: one E2E transmitter and one assembler for the whole run, so the
// commands must come in tick order, one per stepped tick, from the first (their E2E counters
// roll as the flight computer's did).

#include <cstddef>
#include <cstdint>

#include "core/interfaces.hpp"
#include "drivers/can/can_messages.hpp"

namespace flexarm::replay {

class CommandRoundTrip {
 public:
  CommandRoundTrip(can::Profile p, double rate_hz) : profile_(p), tx_(p), rx_(p, rate_hz) {}

  // cmd becomes the command the nodes assemble from its frames; false (cmd unchanged) if the
  // assembler does not complete it.
  bool round_trip(std::int64_t tick, ActuatorCommand& cmd) {
    const std::size_t n = can::pack_command(profile_, cmd, tx_, frames_, can::kMaxCommandFrames);
    rx_.begin_tick(tick);
    for (std::size_t i = 0; i < n; ++i) rx_.accept(frames_[i]);
    if (!rx_.complete()) return false;
    cmd = rx_.command();
    return true;
  }

 private:
  can::Profile profile_;
  can::E2eTx tx_;
  can::CommandAssembler rx_;
  can::CanFrame frames_[can::kMaxCommandFrames];
};

}  // namespace flexarm::replay
