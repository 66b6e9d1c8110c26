#pragma once
// [[faults.flood]]: a flood of one channel during a run (docs/sil.md, "Floods"). The flood is
// sent by a flooder the supervisor starts beside the processes (tools/flexarm_py/supervisor/flood.py);
// neither process takes part, but both validate the entries, so that a mistake is refused at
// boot, naming the key, like every other fault:
//   channel    = an LCM control channel ("FLEXARM_SAMPLE", "FLEXARM_COMMAND",
//                "FLEXARM_RUN_CONTROL"; LCM runs) or "can" (the CAN bus; CAN runs)
//   kind       = "garbage" (bytes that are no message) | "foreign" (well-formed messages of
//                another run: valid CRCs, another run_id; over CAN replayed frames)
//   rate_hz    = messages per second, in (0, 100000]
//   at_s       = wall seconds after the processes start, >= 0
//   duration_s = wall seconds, > 0

#include <string>

#include "platform/config_reader.hpp"

namespace toml {
inline namespace v3 {
class table;
}
}  // namespace toml

namespace flexarm {

constexpr int kMaxFloods = 8;

// Validates every [[faults.flood]] entry against the run's transport ("lcm" or "can"); the
// number of entries (0 when there are none).
int read_flood_faults(const toml::table& root, const std::string& transport_kind, ConfigErrors& errors);

}  // namespace flexarm
