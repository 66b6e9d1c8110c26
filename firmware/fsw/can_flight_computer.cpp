#include "fsw/can_flight_computer.hpp"

namespace flexarm {

ExecutiveExit CanFlightComputer::run(const CanFcOptions& opts) {
  apply(opts);
  ExecutiveOptions e;
  e.realtime = opts.realtime;
  e.peer_timeout_s = opts.peer_timeout_s;
  e.first_tick = link_.start_tick() < 0 ? 0 : link_.start_tick();
  e.first_deadline_periods = 1.0;  // SYNC 0 one period after START
  e.collect_periods = opts.collect_phase;
  e.faults = opts.faults;
  return exec_.run(e);
}

CanFcStats CanFlightComputer::stats() const {
  CanFcStats s;
  static_cast<ExecutiveStats&>(s) = exec_.stats();
  static_cast<CanLinkStats&>(s) = link_.stats();
  static_cast<ModeStats&>(s) = exec_.mode_stats();
  s.monitor = exec_.monitor_stats();
  return s;
}

}  // namespace flexarm
