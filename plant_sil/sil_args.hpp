#pragma once
// The command line of the SIL plant process (flexarm_plant_sil, sil_main.cpp), apart from its
// main so that it is tested (and fuzzed, tests/fuzz) as the process parses it.

#include <string>

namespace flexarm {

struct PlantSilArgs {
  std::string config, clock = "lockstep", transport, lcm_url, log, stats, git_commit = "unknown";
  double duration_s = 20.0, peer_timeout_s = -1.0;
  bool no_disturbances = false, quiet = false;
  bool check_config = false;  // validate the configuration and the initial state, exit 0 (or 2), start nothing
  bool restarted = false;  // started again by the supervisor after an injected restart ([[faults.process]])
  int cpu = -1;
  int progress_fd = -1;  // tools/flexarm's progress pipe (platform/progress.hpp); -1: lines on stderr
  long long run_id = 0;  // the run's identity (drivers/lcm/run_identity.hpp); 0: started by hand
};

// Reads argv into args. Returns -1 to go on, else the exit code (usage or the error printed).
int parse_plant_sil_args(int argc, char** argv, PlantSilArgs& a);

}  // namespace flexarm
