// flexarm_sim: the in-process closed-loop harness behind `tools/flexarm sim` (the run itself is
// sim_run.hpp, shared with the Python module flexarm_native). Writes an LCM event log
// (DIR/sim.lcmlog: run info, then per tick truth, sample, command, telemetry, stamped with
// simulated time so the file is bit-reproducible) and DIR/sim_info.json.
// SIGINT/SIGTERM stop it at a tick boundary; every write of the log is checked. Exit codes
// (platform/exit_codes.hpp): 0 done, 2 bad configuration or arguments, 5 plant diverged,
// 6 interrupted, 7 the log or sim_info.json could not be written.

#include <chrono>
#include <cstdio>
#include <string>

#include "event_log.hpp"
#include "drivers/cycle_stats_json.hpp"
#include "sim_run.hpp"
#include "platform/command_line.hpp"
#include "platform/json_file.hpp"

namespace {

int fail(int code, const std::string& msg) {
  std::fprintf(stderr, "flexarm sim: error: %s\n", msg.c_str());
  return code;
}

int usage_error(const std::string& msg) { return fail(flexarm::kExitBadConfiguration, msg); }

void usage(FILE* out) {
  std::fprintf(out,
               "usage: flexarm_sim --out DIR [--config FILE] [--controller ntsmc|smc]\n"
               "                   [--switching fuzzy|sat|sgn] [--avsc on|off] [--duration T]\n"
               "                   [--gain FILE] [--git-commit SHA] [--tool-versions TEXT] [--quiet] [--progress-fd N]\n"
               "                   [--check-config]   (validate the configuration and exit)\n");
}

struct Args {
  std::string out_dir, config, controller, switching, avsc, gain, git_commit = "unknown", tool_versions;
  double duration_s = 10.0;
  bool quiet = false;
  bool check_config = false;  // validate, exit 0 (or 2), write nothing
  int progress_fd = -1;  // tools/flexarm's progress pipe (platform/progress.hpp); -1: lines on stderr
};

int parse(int argc, char** argv, Args& a) {
  flexarm::CommandLine cl;
  cl.text("--out", &a.out_dir, "a directory");
  cl.text("--config", &a.config, "a file");
  flexarm::add_controller_options(cl, &a.controller, &a.switching, &a.avsc);
  cl.number("--duration", &a.duration_s, 0.0, 1e5, "a positive number of seconds");
  cl.text("--git-commit", &a.git_commit, "a value");
  cl.text("--tool-versions", &a.tool_versions, "a value");
  cl.toggle("--quiet", &a.quiet);
  cl.text("--gain", &a.gain, "a gain table (tools/flexarm gains --out)");
  cl.toggle("--check-config", &a.check_config);
  cl.integer("--progress-fd", &a.progress_fd, 0, 1 << 20, "a file descriptor");
  if (const int code = cl.parse_for_main(argc, argv, usage, usage_error); code >= 0) return code;
  if (a.out_dir.empty() && !a.check_config) {
    usage(stderr);
    return usage_error("--out DIR is required");
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  flexarm::install_stop_signal_handlers();
  flexarm::unblock_stop_signals();  // no other thread: the flag is all there is
  if (const int code = parse(argc, argv, a); code >= 0) return code;
  flexarm::SimRequest req;
  req.config_name = a.config;
  req.gain_path = a.gain;
  req.controller = a.controller;
  req.switching = a.switching;
  req.avsc = a.avsc;
  std::string err;
  if (!flexarm::read_text_file(a.config, req.config_text, err)) return usage_error(err);
  flexarm::SimSetup setup;
  if (const std::string why = flexarm::configure_sim(req, setup); !why.empty()) return usage_error(why);
  flexarm::ClosedLoop loop(setup.plant, setup.ctrl, setup.gain.gain, setup.safety);
  if (!loop.ok()) return usage_error(loop.error());
  if (a.check_config) return flexarm::kExitOk;
  flexarm::EventLogWriter log(a.out_dir + "/sim.lcmlog");
  if (!log.ok()) return fail(flexarm::kExitIo, log.error() + " (does the directory exist?)");
  log.write(flexarm::kChannelRunInfo, flexarm::sim_run_info(setup, a.git_commit, a.tool_versions), 0);
  const long long n_ticks = flexarm::sim_ticks(setup, a.duration_s);
  const auto wall0 = std::chrono::steady_clock::now();
  flexarm::ProgressReport progress("sim", n_ticks, setup.plant.scenario.rate_hz, a.progress_fd, a.quiet);
  flexarm::SimStop stopped = flexarm::run_sim_loop(loop, setup.ctrl, setup.plant.scenario, n_ticks, progress, log);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (!log.close() && stopped.code != flexarm::kExitIo) {
    if (stopped.code != flexarm::kExitOk) fail(stopped.code, stopped.why);
    stopped = {flexarm::kExitIo, log.error()};
  }
  const nlohmann::json info = {{"ticks", n_ticks}, {"duration_s", a.duration_s}, {"wall_s", wall},
                               {"safety", flexarm::safety_json(loop.cycle())},
                               {"realtime_factor", a.duration_s / wall}, {"exit_code", stopped.code},
                               {"exit_reason", stopped.code ? stopped.why : std::string("completed")}};
  if (!flexarm::write_json_file(a.out_dir + "/sim_info.json", info, err)) {
    if (stopped.code != flexarm::kExitOk) fail(stopped.code, stopped.why);
    return fail(flexarm::kExitIo, err);
  }
  return stopped.code == flexarm::kExitOk ? 0 : fail(stopped.code, stopped.why);
}
