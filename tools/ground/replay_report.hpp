#pragma once
// flexarm_replay's result: the text on stdout and the --json file.

#include <string>

#include "replay_compare.hpp"
#include "replay_log.hpp"

namespace flexarm::replay {

struct ReplayResult {
  const std::string& log_path;
  const RunInfo& info;
  const LogScan& scan;
  const ReplayTally& tally;
  bool identical() const { return tally.mismatching == 0; }
};

// The notes (unless quiet) and the verdict, with the first differing command's fields.
void print_report(const ReplayResult& r, bool quiet);

// Writes the result as JSON to path: "" or the error.
std::string write_json_report(const ReplayResult& r, const std::string& path);

}  // namespace flexarm::replay
