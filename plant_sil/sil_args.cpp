#include "sil_args.hpp"

#include <cstdio>

#include "platform/command_line.hpp"
#include "platform/exit_codes.hpp"

namespace flexarm {
namespace {

int fail(int code, const std::string& msg) {
  std::fprintf(stderr, "flexarm plant: error: %s\n", msg.c_str());
  return code;
}

void usage(FILE* out) {
  std::fprintf(out,
               "usage: flexarm_plant_sil --log FILE [--config FILE] [--clock lockstep|realtime] [--transport lcm|can]\n"
               "                         [--duration T]\n"
               "                         [--lcm-url URL] [--peer-timeout S] [--stats FILE] [--git-commit SHA] [--run-id ID]\n"
               "                         [--no-disturbances] [--quiet] [--progress-fd N] [--cpu N] [--restarted]\n"
               "                         [--check-config]   (validate the configuration and exit)\n");
}

}  // namespace

int parse_plant_sil_args(int argc, char** argv, PlantSilArgs& a) {
  CommandLine cl;
  cl.text("--config", &a.config, "a file");
  cl.choice("--clock", &a.clock, {"lockstep", "realtime"});
  cl.choice("--transport", &a.transport, {"lcm", "can"});
  cl.text("--lcm-url", &a.lcm_url, "a URL");
  cl.text("--log", &a.log, "a file");
  cl.text("--stats", &a.stats, "a file");
  cl.integer("--cpu", &a.cpu, 0, 1023, "a CPU number");
  cl.integer("--progress-fd", &a.progress_fd, 0, 1 << 20, "a file descriptor");
  cl.text("--git-commit", &a.git_commit, "a value");
  cl.integer("--run-id", &a.run_id, 0LL, 0x7fffffffffffffffLL, "a non-negative integer");
  cl.number("--duration", &a.duration_s, 0.0, 1e6, "a positive number of seconds");
  cl.number("--peer-timeout", &a.peer_timeout_s, 0.0, 1e6, "a positive number of seconds");
  cl.toggle("--no-disturbances", &a.no_disturbances);
  cl.toggle("--quiet", &a.quiet);
  cl.toggle("--restarted", &a.restarted);
  cl.toggle("--check-config", &a.check_config);
  if (const int code = cl.parse_for_main(argc, argv, usage, [](const std::string& msg) { return fail(kExitBadConfiguration, msg); });
      code >= 0)
    return code;
  if (a.log.empty() && !a.check_config) return fail(kExitBadConfiguration, "--log FILE is required");
  return -1;
}

}  // namespace flexarm
