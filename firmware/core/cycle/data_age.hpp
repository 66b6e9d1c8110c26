#pragma once
// How old the parts of a tick's sample are, as the link that assembled it reports (a transport
// that assembles a sample from several frames may hold a part from an earlier tick).

#include <cstdint>

namespace flexarm {

struct DataAge {
  bool complete = true;             // every part is of this tick
  std::int64_t oldest_tick = 0;     // tick of the oldest part; -1 if a part never arrived
  bool peer_lost = false;           // a node the sample depends on stopped its heartbeat
};

}  // namespace flexarm
