#pragma once
// The plant's actuator mode changes as mode events in the run's log (channel FLEXARM_MODE,
// source PLANT), beside the flight software's: the fault timeline shows both sides.

#include <flexarm/mode_event_t.hpp>

#include "actuator_hold.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "event_log.hpp"
#include "platform/clock.hpp"

namespace flexarm {

inline void log_mode_event(EventLogWriter& log, std::int64_t k, const ActuatorHold& h) {
  mode_event_t m{};
  m.tick = k;
  m.source = mode_event_t::SOURCE_PLANT;
  m.from_mode = static_cast<int8_t>(h.changed_from());  // ActuatorState's order is MODE_*'s
  m.to_mode = static_cast<int8_t>(h.state());
  switch (h.state()) {
    case ActuatorState::kNormal: m.cause = mode_event_t::CAUSE_GOOD_DATA; break;
    case ActuatorState::kHold: m.cause = mode_event_t::CAUSE_MISSING_DATA; break;
    case ActuatorState::kSafe: m.cause = h.fc_lost() ? mode_event_t::CAUSE_LOST_NODE : mode_event_t::CAUSE_STALE_DATA; break;
  }
  m.plausibility = mode_event_t::PLAUS_GOOD;
  m.channel = -1;
  log.write(kChannelMode, m, wall_time_us());
}

}  // namespace flexarm
