// flexarm_replay: feeds the sensor samples of a recorded run (an LCM event log written by
// flexarm_sim or by the SIL plant) into the firmware's controller step and checks that it
// reproduces the recorded commands bit for bit (the encoded actuator_cmd_t payloads are
// compared byte for byte). Behind `tools/flexarm replay LOG [--json OUT]`.
//
// Configuration: the run info of the firmware (role "firmware ...") or of the sim
// ("sim ..."): its config_toml read as the firmware reads it, then the role's
// controller= / switching= / avsc= overrides applied as the firmware and sim apply their
// command-line options; the AVSC gain the run info recorded (checked against the design hash of
// its configuration), so a run of any controller model replays with this one binary.
//
// Pairing: the firmware answers every sample it processes with one command of the same
// tick. Replayed are the samples (in log order, from a fresh ControllerState) whose tick
// has a recorded command, or a controller telemetry record (a processed cycle whose command
// message did not reach the log); a real-time firmware skips some samples, and those have
// neither. Two passes over the log: the first collects the run info, the recorded commands
// and the processed ticks, the second streams the samples through the controller.
//
// A run over the arm's CAN bus (role transport=can) logs the command the actuator nodes
// decoded: the replayed command goes through the same codec (pack_command, CommandAssembler:
// float32 in the FD profile, scaled integers in the classical one) before the comparison. Its
// samples are those the frames carried, so a fault-free CAN run replays bit for bit; a run
// with injected faults ([transport.can.faults]) is refused, its flight computer having held
// data the log does not show.
//
// A log whose tail is unreadable (a killed run: the last event truncated) is replayed up to
// the last complete event, with a note. Exit codes: 0 identical, 1 a command differs,
// 2 bad arguments, unreadable or malformed log, no run info, no samples or commands, or a
// configuration this binary cannot reproduce.

#include <cstdio>
#include <string>
#include <vector>

#include "platform/command_line.hpp"
#include "replay_compare.hpp"
#include "replay_config.hpp"
#include "replay_log.hpp"
#include "replay_report.hpp"

namespace {

constexpr int kExitIdentical = 0;
constexpr int kExitMismatch = 1;
constexpr int kExitBadInput = 2;

int fail(const std::string& msg) {
  std::fprintf(stderr, "flexarm replay: error: %s\n", msg.c_str());
  return kExitBadInput;
}

void usage(FILE* out) {
  std::fprintf(out,
               "usage: flexarm_replay LOG [--json OUT] [--quiet]\n"
               "  Replays the sensor samples of LOG (sim.lcmlog or run.lcmlog) through the controller\n"
               "  step and compares every command with the recorded one, byte for byte.\n"
               "  Exit 0: identical; 1: a command differs (first tick and fields reported);\n"
               "  2: bad arguments, unreadable or malformed log, no run info, no samples.\n");
}

struct Args {
  std::string log_path, json_path;
  bool quiet = false;
};

// -1 to go on, else the exit code.
int parse(int argc, char** argv, Args& a) {
  flexarm::CommandLine cl;
  cl.text("--json", &a.json_path, "a file");
  cl.toggle("--quiet", &a.quiet);
  std::vector<std::string> logs;
  cl.positional(&logs, 1, "LOG");
  if (const int code = cl.parse_for_main(argc, argv, usage, fail); code >= 0) return code;
  if (!logs.empty()) a.log_path = logs[0];
  if (a.log_path.empty()) {
    usage(stderr);
    return fail("LOG is required");
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  namespace rp = flexarm::replay;
  Args a;
  if (const int code = parse(argc, argv, a); code >= 0) return code;
  rp::LogScan scan;
  if (const std::string why = rp::scan_log(a.log_path, scan); !why.empty()) return fail(why);
  std::string err;
  const rp::RunInfo* info = rp::choose_run_info(scan.infos, a.log_path, err);
  if (info == nullptr) return fail(err);
  rp::ReplayConfig cfg;
  if (const std::string why = rp::configure(*info, cfg); !why.empty()) return fail(why);
  if (const std::string why = rp::check_replayable(a.log_path, scan, cfg.over_can); !why.empty()) return fail(why);
  rp::ReplayTally tally;
  if (const std::string why = rp::replay_samples(a.log_path, scan, cfg, tally); !why.empty()) return fail(why);
  const rp::ReplayResult result{a.log_path, *info, scan, tally};
  rp::print_report(result, a.quiet);
  if (!a.json_path.empty())
    if (const std::string why = rp::write_json_report(result, a.json_path); !why.empty()) return fail(why);
  return result.identical() ? kExitIdentical : kExitMismatch;
}
