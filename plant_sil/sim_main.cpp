// flexarm_sim: the in-process closed-loop harness behind `tools/flexarm sim`. Writes an LCM
// event log (DIR/sim.lcmlog: run info, then per tick truth, sample, command, telemetry,
// stamped with simulated time so the file is bit-reproducible) and DIR/sim_info.json.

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
#include "platform/command_line.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/run_info.hpp"

namespace {

int fail(const std::string& msg) {
  std::fprintf(stderr, "flexarm sim: error: %s\n", msg.c_str());
  return 2;
}

void usage(FILE* out) {
  std::fprintf(out,
               "usage: flexarm_sim --out DIR [--config FILE] [--controller ntsmc|smc]\n"
               "                   [--switching fuzzy|sat|sgn] [--avsc on|off] [--duration T]\n"
               "                   [--git-commit SHA] [--tool-versions TEXT] [--quiet]\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_dir, config, controller, switching, avsc, git_commit = "unknown", tool_versions;
  double duration = 10.0;
  bool quiet = false;
  flexarm::CommandLine cl;
  cl.text("--out", &out_dir, "a directory");
  cl.text("--config", &config, "a file");
  cl.choice("--controller", &controller, {"ntsmc", "smc"});
  cl.choice("--switching", &switching, {"fuzzy", "sat", "sgn"});
  cl.choice("--avsc", &avsc, {"on", "off"});
  cl.number("--duration", &duration, 0.0, 1e5, "a positive number of seconds");
  cl.text("--git-commit", &git_commit, "a value");
  cl.text("--tool-versions", &tool_versions, "a value");
  cl.toggle("--quiet", &quiet);
  switch (cl.parse(argc, argv)) {
    case flexarm::CommandLine::Result::kHelp: usage(stdout); return 0;
    case flexarm::CommandLine::Result::kError: usage(stderr); return fail(cl.error());
    case flexarm::CommandLine::Result::kOk: break;
  }
  if (out_dir.empty()) {
    usage(stderr);
    return fail("--out DIR is required");
  }

  std::string config_text, read_err;
  if (!flexarm::read_text_file(config, config_text, read_err)) return fail(read_err);
  flexarm::ConfigErrors errors;
  flexarm::PlantConfig plant_cfg;
  flexarm::ControllerParams ctrl;
  {
    flexarm::ConfigDocument doc;
    if (!doc.load_string(config_text, errors)) return fail("invalid configuration:\n" + errors.joined());
    flexarm::read_plant_config(doc.root(), plant_cfg, errors);
    flexarm::read_controller_config(doc.root(), ctrl, errors);
    if (errors.ok()) flexarm::check_compiled_gain(ctrl, errors);
    if (!errors.ok()) return fail("invalid configuration " + config + ":\n" + errors.joined());
  }
  // Values were checked while parsing the arguments.
  if (!controller.empty()) flexarm::apply_controller_override(ctrl, "controller", controller);
  if (!switching.empty()) flexarm::apply_controller_override(ctrl, "switching", switching);
  if (!avsc.empty()) flexarm::apply_controller_override(ctrl, "avsc", avsc);

  flexarm::ClosedLoop loop(plant_cfg, ctrl, flexarm::compiled_avsc_gain());
  if (!loop.ok()) return fail(loop.error());

  flexarm::EventLogWriter log(out_dir + "/sim.lcmlog");
  if (!log.ok()) return fail(out_dir + "/sim.lcmlog: cannot create (does the directory exist?)");

  const flexarm::run_info_t info =
      flexarm::make_run_info("sim " + flexarm::controller_role(ctrl), config_text,
                             flexarm::hex16(flexarm::compiled_avsc_design_hash()), git_commit, tool_versions);
  log.write(flexarm::kChannelRunInfo, info, 0);

  const long long n_ticks = std::llround(duration * plant_cfg.scenario.rate_hz);
  flexarm::sensor_sample_t m_sample;
  flexarm::actuator_cmd_t m_cmd;
  flexarm::ctrl_telemetry_batch_t m_tm;  // batched as the firmware does by default (full batches)
  m_tm.count = 0;
  flexarm::plant_truth_t m_truth;
  const auto wall0 = std::chrono::steady_clock::now();
  long long next_report = n_ticks / 10;
  for (long long k = 0; k < n_ticks; ++k) {
    loop.step();
    const flexarm::PlantState& s = loop.state_at_sample();
    const std::int64_t utime = std::llround(plant_cfg.scenario.tick_time(k) * 1e6);
    flexarm::to_truth_message(loop.plant(), s, k, plant_cfg.scenario.tick_time(k), m_truth);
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
    if (!loop.state().q.allFinite()) return fail("plant state became non-finite at tick " + std::to_string(k));
    if (!quiet && k == next_report) {
      std::fprintf(stderr, "\rsim: %3lld %%", 100 * k / n_ticks);
      next_report += n_ticks / 10;
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (!quiet) std::fprintf(stderr, "\rsim: 100 %%\n");
  if (!log.ok()) return fail("writing the log failed");
  FILE* f = std::fopen((out_dir + "/sim_info.json").c_str(), "w");
  if (!f) return fail("cannot write sim_info.json");
  std::fprintf(f, "{\"ticks\": %lld, \"duration_s\": %.17g, \"wall_s\": %.6f, \"realtime_factor\": %.3f}\n", n_ticks,
               duration, wall, duration / wall);
  std::fclose(f);
  return 0;
}
