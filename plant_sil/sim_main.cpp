// flexarm_sim: the in-process closed-loop harness behind `tools/flexarm sim`. Writes an LCM
// event log (DIR/sim.lcmlog: run info, then per tick truth, sample, command, telemetry,
// stamped with simulated time so the file is bit-reproducible) and DIR/sim_info.json.
// SIGINT/SIGTERM stop it at a tick boundary; every write of the log is checked. Exit codes
// (platform/exit_codes.hpp): 0 done, 2 bad configuration or arguments, 5 plant diverged,
// 6 interrupted, 7 the log or sim_info.json could not be written.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <flexarm/ctrl_telemetry_batch_t.hpp>
#include <flexarm/run_info_t.hpp>
#include <string>

#include "closed_loop.hpp"
#include "event_log.hpp"
#include "truth_message.hpp"
#include "config/controller_config.hpp"
#include "config/gain_table.hpp"
#include "platform/command_line.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/run_info.hpp"
#include "platform/exit_codes.hpp"
#include "platform/json_file.hpp"
#include "platform/progress.hpp"
#include "platform/signals.hpp"

namespace {

int fail(int code, const std::string& msg) {
  std::fprintf(stderr, "flexarm sim: error: %s\n", msg.c_str());
  return code;
}

int usage_error(const std::string& msg) { return fail(flexarm::kExitBadConfiguration, msg); }

struct Stopped {
  int code = flexarm::kExitOk;
  std::string why;
};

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

// The plant's and the controller's configuration with the overrides; "" when valid.
std::string configure(const Args& a, flexarm::PlantConfig& plant, flexarm::ControllerParams& ctrl,
                      flexarm::ResolvedGain& gain, std::string& text) {
  flexarm::ConfigDocument doc;
  std::string err;
  if (!flexarm::load_config_document(a.config, doc, err)) return err;
  flexarm::ConfigErrors errors;
  flexarm::read_plant_config(doc.root(), plant, errors);
  flexarm::read_controller_config(doc.root(), ctrl, errors);
  if (errors.ok()) flexarm::resolve_avsc_gain(ctrl, a.gain, gain, errors);
  if (!errors.ok()) return "invalid configuration " + a.config + ":\n" + errors.joined();
  flexarm::apply_controller_overrides(ctrl, a.controller, a.switching, a.avsc);  // checked by the parser
  text = doc.text();
  return "";
}

// Runs n ticks into the log, stamped with simulated time; why it stopped early, if it did.
Stopped simulate(flexarm::ClosedLoop& loop, const flexarm::ControllerParams& ctrl, const flexarm::ScenarioParams& sc,
                     long long n_ticks, flexarm::ProgressReport& progress, flexarm::EventLogWriter& log) {
  flexarm::sensor_sample_t m_sample{};  // identity 0: the in-process harness is no run of the SIL
  flexarm::actuator_cmd_t m_cmd{};
  flexarm::ctrl_telemetry_batch_t m_tm{};  // batched as the firmware does by default (full batches)
  m_tm.count = 0;
  flexarm::plant_truth_t m_truth;
  for (long long k = 0; k < n_ticks; ++k) {
    loop.step();
    const std::int64_t utime = std::llround(sc.tick_time(k) * 1e6);
    flexarm::to_truth_message(loop.plant(), loop.state_at_sample(), k, sc.tick_time(k), m_truth);
    flexarm::to_lcm(loop.sample(), m_sample);
    flexarm::to_lcm(loop.command(), m_cmd);
    flexarm::to_lcm(ctrl, loop.telemetry(), m_tm.records[m_tm.count++]);
    log.write(flexarm::kChannelTruth, m_truth, utime);
    log.write(flexarm::kChannelSample, m_sample, utime);
    log.write(flexarm::kChannelCommand, m_cmd, utime);
    if (m_tm.count == flexarm::kMaxTelemetryBatch || k + 1 == n_ticks) {
      log.write(flexarm::kChannelTelemetry, m_tm, utime);
      m_tm.count = 0;
    }
    if (!loop.state().q.allFinite())
      return {flexarm::kExitPlantDiverged, "plant state became non-finite at tick " + std::to_string(k)};
    if (k % 1000 == 0 && !log.flush()) return {flexarm::kExitIo, log.error()};
    if (flexarm::stop_signalled()) {
      if (m_tm.count > 0) log.write(flexarm::kChannelTelemetry, m_tm, utime);  // the last, partial batch
      return {flexarm::kExitInterrupted, std::string("interrupted by ") + flexarm::stop_signal_name() +
                                             " after tick " + std::to_string(k) + "; the log holds ticks 0.." +
                                             std::to_string(k)};
    }
    progress.ticks_done(k + 1);
  }
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  flexarm::install_stop_signal_handlers();
  flexarm::unblock_stop_signals();  // no other thread: the flag is all there is
  if (const int code = parse(argc, argv, a); code >= 0) return code;
  flexarm::PlantConfig plant_cfg;
  flexarm::ControllerParams ctrl;
  flexarm::ResolvedGain gain;
  std::string config_text;
  if (const std::string why = configure(a, plant_cfg, ctrl, gain, config_text); !why.empty()) return usage_error(why);
  flexarm::ClosedLoop loop(plant_cfg, ctrl, gain.gain);
  if (!loop.ok()) return usage_error(loop.error());
  if (a.check_config) return flexarm::kExitOk;
  flexarm::EventLogWriter log(a.out_dir + "/sim.lcmlog");
  if (!log.ok()) return fail(flexarm::kExitIo, log.error() + " (does the directory exist?)");
  log.write(flexarm::kChannelRunInfo,
            flexarm::make_run_info("sim " + flexarm::controller_role(ctrl), config_text,
                                   flexarm::hex16(gain.design_hash), flexarm::gain_bits_text(gain.gain), a.git_commit,
                                   a.tool_versions),
            0);
  const long long n_ticks = std::llround(a.duration_s * plant_cfg.scenario.rate_hz);
  const auto wall0 = std::chrono::steady_clock::now();
  flexarm::ProgressReport progress("sim", n_ticks, plant_cfg.scenario.rate_hz, a.progress_fd, a.quiet);
  Stopped stopped = simulate(loop, ctrl, plant_cfg.scenario, n_ticks, progress, log);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (!log.close() && stopped.code != flexarm::kExitIo) {
    if (stopped.code != flexarm::kExitOk) fail(stopped.code, stopped.why);
    stopped = {flexarm::kExitIo, log.error()};
  }
  const nlohmann::json info = {{"ticks", n_ticks}, {"duration_s", a.duration_s}, {"wall_s", wall},
                               {"realtime_factor", a.duration_s / wall}, {"exit_code", stopped.code},
                               {"exit_reason", stopped.code ? stopped.why : std::string("completed")}};
  std::string err;
  if (!flexarm::write_json_file(a.out_dir + "/sim_info.json", info, err)) {
    if (stopped.code != flexarm::kExitOk) fail(stopped.code, stopped.why);
    return fail(flexarm::kExitIo, err);
  }
  return stopped.code == flexarm::kExitOk ? 0 : fail(stopped.code, stopped.why);
}
