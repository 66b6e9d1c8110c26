#pragma once
// [[faults.process]]: the process faults of a run (docs/sil.md, "Process faults"), read and
// validated by both processes from the one [faults] table; each keeps its own:
//   target     = "firmware" | "plant"
//   kind       = "stall" | "kill" | "restart" (a kill, then the supervisor starts it again)
//   at_s       = scenario time [s] >= 0: the fault comes at the boundary of the tick at_s * rate
//   duration_s = stall and restart, > 0: wall time [s] until the supervisor continues the
//                process (stall) or starts it again (restart: the downtime)

#include "platform/config_reader.hpp"
#include "platform/process_fault.hpp"

namespace toml {
inline namespace v3 {
class table;
}
}  // namespace toml

namespace flexarm {

// Validates every entry (of both targets: a mistake is refused by whichever process reads it
// first) and sets out to those of target ("firmware" or "plant").
void read_process_faults(const toml::table& root, double rate_hz, const char* target, ProcessFaultPlan& out,
                         ConfigErrors& errors);

}  // namespace flexarm
