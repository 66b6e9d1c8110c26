#include "fsw/firmware_app.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "config/can_backend.hpp"
#include "config/controller_config.hpp"
#include "config/message_fault_config.hpp"
#include "config/flood_fault_config.hpp"
#include "config/gain_table.hpp"
#include "config/process_fault_config.hpp"
#include "config/safety_config.hpp"
#include "config/transport_config.hpp"
#include "drivers/can/can_link_json.hpp"
#include "drivers/cycle_stats_json.hpp"
#include "drivers/lcm/fault_injecting_sender.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/message_faults_json.hpp"
#include "drivers/lcm/run_info.hpp"
#include "fsw/can_flight_computer.hpp"
#include "fsw/image_cycle.hpp"
#include "fsw/lcm_link.hpp"
#include "platform/clock.hpp"
#include "platform/command_line.hpp"
#include "platform/exit_codes.hpp"
#include "platform/json_file.hpp"
#include "platform/realtime_setup.hpp"
#include "platform/signals.hpp"

namespace flexarm {
namespace {

int fail(int code, const std::string& msg) {
  std::fprintf(stderr, "flexarm firmware: error: %s\n", msg.c_str());
  return code;
}

// --inject-load US:EVERY, exactly: 0 <= US <= 1e6 (finite: it becomes a number of nanoseconds),
// 1 <= EVERY <= 1e9, nothing after. (sscanf("%lf:%d") took "inf:1", whose conversion to
// nanoseconds is undefined, and ignored trailing characters; found while fuzzing, docs/fuzzing.md.)
bool parse_inject_load(const std::string& v, double& us, int& every) {
  const char* s = v.c_str();
  char* end = nullptr;
  const double u = std::strtod(s, &end);
  if (end == s || *end != ':' || !std::isfinite(u) || u < 0.0 || u > 1e6) return false;
  const char* n_begin = end + 1;
  const long n = std::strtol(n_begin, &end, 10);
  if (end == n_begin || *end != '\0' || n < 1 || n > 1000000000L) return false;
  us = u;
  every = static_cast<int>(n);
  return true;
}

void usage(FILE* out) {
  std::fprintf(out,
               "usage: flexarm_firmware [--config FILE] [--clock lockstep|realtime] [--transport lcm|can] [--lcm-url URL]\n"
               "                        [--controller ntsmc|smc] [--switching fuzzy|sat|sgn] [--avsc on|off]\n"
               "                        [--gain FILE] [--peer-timeout S] [--stats FILE] [--git-commit SHA] [--cpu N]\n"
               "                        [--run-id ID] [--check-config]   (validate the configuration and exit)\n"
               "                        [--inject-load US:EVERY]   (test hook: overload every EVERY-th cycle)\n"
               "                        [--restarted]   (started again after an injected restart: not injected again)\n"
               "                        [--cycle-image ELF [--qemu PROGRAM]]   (lockstep LCM: the flight cycle on the\n"
               "                        Cortex-M7 image under QEMU mps2-an500, behind `tools/flexarm pil run`)\n");
}

// Test hook of the overload test: a link that burns inject_us before every every-th command,
// i.e. between the controller step and the command's publication. Never in a real run.
class LoadInjectingLink final : public ControlLink {
 public:
  LoadInjectingLink(ControlLink& inner, double inject_us, int every) : inner_(inner), us_(inject_us), every_(every) {}
  void begin_tick(std::int64_t k, bool safe) override { inner_.begin_tick(k, safe); }
  Collected collect(std::int64_t k, std::int64_t until_ns, bool lockstep) override {
    return inner_.collect(k, until_ns, lockstep);
  }
  void send(const ActuatorCommand& c) override {
    if (every_ > 0 && sends_++ % every_ == every_ - 1) {
      const std::int64_t until = monotonic_ns() + static_cast<std::int64_t>(us_ * 1e3);
      while (monotonic_ns() < until) {
      }
    }
    inner_.send(c);
  }
  LinkCounts counts(std::int64_t cycles) const override { return inner_.counts(cycles); }

 private:
  ControlLink& inner_;
  double us_;
  int every_;
  std::int64_t sends_ = 0;
};

// The process's resolved configuration: every section it reads, the command line's overrides
// applied, and the run info it announces. Read once at boot.
struct FirmwareSetup {
  ControllerParams params;
  ResolvedGain gain;  // compiled in, or the --gain table (config/gain_table.hpp)
  TransportConfig transport;
  SafetyConfig safety;
  RunIdentity id;
  MessageFaultConfig message_faults;  // [faults] rates (over CAN: in transport.can.faults)
  ProcessFaultPlan faults;  // [[faults.process]] with target "firmware"
  run_info_t info;
};

// The process faults this firmware injected (metrics.json faults.injected; a kill leaves none).
nlohmann::json process_faults_json(const ProcessFaultInjector& f) { return fields_json(f); }

// What every transport's flight software shares: the setup, the process faults (armed at boot,
// checked by the executive at every tick boundary), and the LCM bus (the control transport over
// LCM, the telemetry downlink over either).
struct Process {
  explicit Process(const FirmwareArgs& a) : args(a) {}
  const FirmwareArgs& args;
  FirmwareSetup setup;
  ProcessFaultInjector faults;
  LcmBus lcm;
};

// The flight software over LCM, wired: the link (its commands through the fault injector when
// [faults] has rates; behind the overload test hook when it is on),
// the downlink, the cycle (in this process, or on the image: --cycle-image) and the executive.
// Built once at boot.
struct LcmTopology {
  explicit LcmTopology(Process& p)
      : faulty(p.lcm, kChannelCommand, p.setup.message_faults, /*stream=*/2),
        link(p.lcm, p.setup.params.scenario.rate_hz, p.setup.transport.peer_timeout_s, p.setup.id,
             p.args.clock != "realtime", p.setup.message_faults.any() ? &faulty : nullptr),
        loaded(link, p.args.inject_load_us, p.args.inject_every),
        telemetry(p.lcm, p.setup.transport.telemetry_batch, p.setup.id),
        cycle(make_cycle(p, image)),
        exec(*cycle, p.args.inject_every > 0 ? static_cast<ControlLink&>(loaded) : static_cast<ControlLink&>(link),
             &telemetry) {}
  static std::unique_ptr<CycleRunner> make_cycle(const Process& p, ImageCycle*& image) {
    const FirmwareSetup& b = p.setup;
    if (p.args.cycle_image.empty()) return std::make_unique<InProcessCycle>(b.params, b.gain.gain, b.safety);
    auto on_image = std::make_unique<ImageCycle>(b.params, b.safety, b.gain.design_hash);
    image = on_image.get();
    return on_image;
  }
  FaultInjectingSender faulty;  // the commands' faults ([faults]), decorating the bus when it has rates
  LcmLink link;
  LoadInjectingLink loaded;
  TelemetryLink telemetry;
  ImageCycle* image = nullptr;  // the cycle, when it runs on the image
  std::unique_ptr<CycleRunner> cycle;
  FlightExecutive exec;
};

// The flight software over the arm's CAN bus, wired: the bus (its backend behind the SIL's fault
// injector: rates 0 are a pass-through), the LCM downlink and the flight computer.
struct CanTopology {
  CanTopology(Process& p, std::unique_ptr<can::CanBus> bus)
      : backend(std::move(bus)),
        wire(*backend, p.setup.transport.can.faults, static_cast<std::uint64_t>(can::Node::kFc)),
        telemetry(p.lcm, p.setup.transport.telemetry_batch, p.setup.id),
        fc(p.setup.params, p.setup.gain.gain, wire, p.setup.transport.can.profile, &telemetry, p.setup.safety) {}
  std::unique_ptr<can::CanBus> backend;
  can::FaultInjectingBus wire;
  TelemetryLink telemetry;
  CanFlightComputer fc;
};

// The configuration and the command line's overrides; "" when valid, else why not.
std::string read_setup(const FirmwareArgs& a, FirmwareSetup& b) {
  ConfigDocument doc;
  std::string err;
  if (!load_config_document(a.config, doc, err)) return err;
  ConfigErrors errors;
  read_controller_config(doc.root(), b.params, errors);
  read_transport_config(doc.root(), b.transport, errors);
  read_safety_config(doc.root(), b.safety, errors);
  read_message_faults(doc.root(), b.transport, b.message_faults, errors);
  read_process_faults(doc.root(), b.params.scenario.rate_hz, "firmware", b.faults, errors);
  if (!a.transport.empty()) b.transport.kind = a.transport;
  read_flood_faults(doc.root(), b.transport.kind, errors);  // sent by the supervisor's flooder
  apply_message_faults_to_can(b.message_faults, b.transport, errors);
  if (b.transport.kind == "can") check_can_rate(b.transport.can, b.params.scenario.rate_hz, errors);
  set_can_ticks(b.transport.can, b.params.scenario.rate_hz);
  if (errors.ok()) resolve_avsc_gain(b.params, a.gain, b.gain, errors);
  if (!errors.ok()) return "refusing to boot: invalid configuration " + a.config + ":\n" + errors.joined();
  // Values were checked while parsing the arguments.
  apply_controller_overrides(b.params, a.controller, a.switching, a.avsc);
  if (!a.lcm_url.empty()) b.transport.lcm_url = a.lcm_url;
  if (a.peer_timeout_s > 0.0) b.transport.peer_timeout_s = a.peer_timeout_s;
  if (a.cpu >= 0) b.transport.firmware_rt.cpu = a.cpu;
  const bool over_can = b.transport.kind == "can";
  b.info = make_run_info("firmware clock=" + a.clock + " transport=" + b.transport.kind +
                             (over_can ? std::string(" profile=") + can::to_string(b.transport.can.profile) : "") +
                             " " + controller_role(b.params),
                         doc.text(), hex16(b.gain.design_hash), gain_bits_text(b.gain.gain), a.git_commit,
                         tool_versions_of("flexarm_firmware"));
  b.id = RunIdentity{a.run_id, new_boot_epoch()};
  stamp(b.info, b.id);
  return "";
}

// Why the image cannot fly this configuration's cycle ("" if it can): it computes ControllerParams'
// defaults at the run's rate with its compiled gain, on the run's maneuver (sent with the policy)
// or the paper's circle, stepped by the host in lockstep over LCM.
std::string cycle_image_refusal(const FirmwareArgs& a, const FirmwareSetup& b) {
  if (a.cycle_image.empty()) return "";
  if (a.clock != "lockstep") return "--cycle-image: lockstep only (QEMU's step time is not the flight CPU's)";
  if (b.transport.kind != "lcm") return "--cycle-image: over LCM only (not --transport can)";
  ControllerParams image;
  image.scenario.rate_hz = b.params.scenario.rate_hz;
  const ScenarioParams &run = b.params.scenario, &paper = image.scenario;
  const bool other_circle = run.maneuver.count == 0 && (run.traj_center != paper.traj_center ||
                                                        run.traj_amplitude != paper.traj_amplitude ||
                                                        run.traj_omega_rad_s != paper.traj_omega_rad_s);
  if (controller_role(b.params) != controller_role(image) || other_circle)
    return "--cycle-image: the image flies the paper's controller (" + controller_role(image) +
           ") on a maneuver or the paper's circle, not this configuration's (" + controller_role(b.params) +
           (other_circle ? ", another circle)" : ")");
  return "";
}

// The executive's counters (its rate group's too) and the histograms of its cycle times.
nlohmann::json executive_json(const ExecutiveStats& st) {
  nlohmann::json j = fields_json(st);
  j["histogram"] = histogram_json(st);
  return j;
}

int exit_code(ExecutiveExit why, const std::string& lost, const std::string& bus_error, std::int64_t last_tick,
              const std::string& restarted) {
  switch (why) {
    case ExecutiveExit::kStopped: return kExitOk;
    case ExecutiveExit::kPeerTimeout: return fail(kExitPeerLost, lost);
    case ExecutiveExit::kBusError: return fail(kExitTransport, bus_error);
    case ExecutiveExit::kInterrupted:
      return fail(kExitInterrupted, std::string("interrupted by ") + stop_signal_name() + " after tick " +
                                        std::to_string(last_tick) + "; last telemetry and stats written");
    case ExecutiveExit::kPeerRestarted:
      return fail(kExitPeerLost, restarted);
    case ExecutiveExit::kCycleFailed:  // the cycle's reason was given by the caller
      return kExitTransport;
  }
  return kExitTransport;
}

int run_over_can(Process& p) {
  const FirmwareArgs& a = p.args;
  const FirmwareSetup& b = p.setup;
  if (a.inject_every > 0) return fail(kExitBadConfiguration, "--inject-load is a test hook of the LCM executive, not of the CAN flight computer");
  if (!a.cycle_image.empty())
    return fail(kExitBadConfiguration, "--cycle-image runs the image's cycle over LCM only (not --transport can)");
  const CanTransportConfig& cfg = b.transport.can;
  std::string err;
  std::unique_ptr<can::CanBus> backend = open_can_backend(cfg, err);
  if (!backend) return fail(kExitTransport, err);
  const auto t = std::make_unique<CanTopology>(p, std::move(backend));
  can::FaultInjectingBus& wire = t->wire;
  TelemetryLink& telemetry = t->telemetry;
  CanFlightComputer& fc = t->fc;
  LcmBus& lcm = p.lcm;
  wire.follow_sync(cfg.profile);
  fc.set_run_token(can::run_token(b.id.run_id));
  // A restarted plant (its nodes' boot-up heartbeats mid-run): stop, or resync from its START
  // (docs/sil.md, "Restart").
  fc.set_resync_on_restart(b.safety.on_peer_restart == "resync");
  if (a.restarted) fc.start_again();
  fc.boot();
  unblock_stop_signals();  // the LCM thread exists: signals now interrupt this one
  if (!fc.wait_for_start(b.transport.peer_timeout_s)) {
    if (stop_signalled()) return fail(kExitInterrupted, std::string("interrupted by ") + stop_signal_name() + " at boot");
    if (fc.stop_requested())  // nodes already running: to them this flight computer is a restart
      return fail(kExitPeerLost, "STOP from the arm's nodes before START: they were running and took this boot for a "
                                 "restarted flight computer");
    return fail(kExitPeerLost, "no START from the arm's nodes within " + std::to_string(b.transport.peer_timeout_s) +
                       " s of boot (are the plant and the bus up?)");
  }
  lcm.publish(kChannelRunInfo, b.info);  // once more: the plant is certainly logging now
  CanFcOptions opts;
  opts.realtime = a.clock == "realtime";
  opts.peer_timeout_s = b.transport.peer_timeout_s;
  opts.collect_phase = cfg.collect_phase;
  opts.hold_ticks = b.safety.hold_ticks;
  opts.recover_ticks = b.safety.recover_ticks;
  opts.heartbeat_timeout_ticks = cfg.heartbeat_timeout_ticks;
  opts.faults = &p.faults;
  const ExecutiveExit why = fc.run(opts);
  telemetry.flush();
  const CanFcStats st = fc.stats();
  if (!a.stats.empty()) {
    nlohmann::json j = executive_json(st);
    add_fields(j, static_cast<const CanLinkStats&>(st));
    add_fields(j, static_cast<const ModeStats&>(st));  // also at the top, as before "safety" existed
    j["transport"] = "can";
    j["publish_failures"] = telemetry.publish_failures();
    j["safety"] = safety_json(st, st.monitor);
    j["process_faults"] = process_faults_json(p.faults);
    add_can_link_json(j, fc.assembler(), fc.e2e_other(), st.e2e_rejected_other, st.unknown_frames, wire);
    if (!write_json_file(a.stats, j, err)) return fail(kExitIo, err);
  }
  return exit_code(why,
                   "no frame from the arm's nodes for " + std::to_string(b.transport.peer_timeout_s) + " s (last tick " +
                       std::to_string(st.last_tick) + "): bus or plant lost",
                   std::string("CAN transport error: ") + wire.last_error(), st.last_tick,
                   "the arm's nodes restarted (a boot-up heartbeat) after tick " + std::to_string(st.last_tick) +
                       ": stopping ([safety] on_peer_restart = \"stop\")");
}

int run_over_lcm(Process& p) {
  const FirmwareArgs& a = p.args;
  const FirmwareSetup& b = p.setup;
  const auto t = std::make_unique<LcmTopology>(p);
  LcmLink& link = t->link;
  TelemetryLink& telemetry = t->telemetry;
  FlightExecutive& exec = t->exec;
  LcmBus& lcm = p.lcm;
  exec.set_resync_on_restart(b.safety.on_peer_restart == "resync");
  // Started again mid-run: its first commands ramp in from the safe state (a recovery), as after
  // any safe state, rather than at full torque from a controller with no history.
  if (a.restarted) exec.start_in_safe_state();
  std::string err;
  if (t->image != nullptr && !t->image->boot(a.cycle_image, a.qemu, err)) return fail(kExitTransport, err);
  if (!link.boot(err)) return fail(kExitTransport, err);
  unblock_stop_signals();  // the LCM thread exists: signals now interrupt this one
  if (!link.wait_for_plant(b.transport.peer_timeout_s)) {
    if (stop_signalled()) return fail(kExitInterrupted, std::string("interrupted by ") + stop_signal_name() + " at boot");
    return fail(kExitPeerLost,
                "no sample from the plant within " + std::to_string(b.transport.peer_timeout_s) + " s of boot");
  }
  lcm.publish(kChannelRunInfo, b.info);  // once more, now that the plant is certainly listening
  ExecutiveOptions opts;
  opts.realtime = a.clock == "realtime";
  opts.peer_timeout_s = b.transport.peer_timeout_s;
  opts.first_deadline_periods = b.transport.firmware_phase;
  opts.faults = &p.faults;
  ExecutiveExit why = exec.run(opts);
  telemetry.flush();
  std::string cycle_error;
  if (why == ExecutiveExit::kCycleFailed) cycle_error = t->cycle->failure();
  if (t->image != nullptr && why != ExecutiveExit::kCycleFailed && !t->image->finish(cycle_error))
    why = ExecutiveExit::kCycleFailed;
  const LcmLinkStats& ls = link.stats();
  if (!a.stats.empty()) {
    nlohmann::json j = executive_json(exec.stats());
    add_fields(j, ls);  // last_tick: the link's, the last sample accepted
    j.update({{"transport", "lcm"}, {"publish_failures", ls.publish_failures + telemetry.publish_failures()},
              {"faults_injected", fates_json("command_", t->faulty.faults())},
              {"safety", safety_json(exec.mode_stats(), exec.monitor_stats())},
              {"process_faults", process_faults_json(p.faults)}});
    if (t->image != nullptr)
      j["cycle_image"] = {{"image", a.cycle_image}, {"figures", fields_json(t->image->stats())}, {"error", cycle_error}};
    if (!write_json_file(a.stats, j, err)) return fail(kExitIo, err);
  }
  if (why == ExecutiveExit::kCycleFailed) return fail(kExitTransport, cycle_error);
  return exit_code(why,
                   "no sample from the plant for " + std::to_string(b.transport.peer_timeout_s) + " s (last tick " +
                       std::to_string(ls.last_tick) + "): peer lost",
                   "LCM transport error", exec.stats().last_tick,
                   "the plant restarted (a new boot epoch) after tick " + std::to_string(exec.stats().last_tick) +
                       ": stopping ([safety] on_peer_restart = \"stop\")");
}

}  // namespace

int parse_firmware_args(int argc, char** argv, FirmwareArgs& a) {
  CommandLine cl;
  cl.text("--config", &a.config, "a file");
  cl.choice("--clock", &a.clock, {"lockstep", "realtime"});
  cl.choice("--transport", &a.transport, {"lcm", "can"});
  cl.text("--lcm-url", &a.lcm_url, "a URL");
  add_controller_options(cl, &a.controller, &a.switching, &a.avsc);
  cl.number("--peer-timeout", &a.peer_timeout_s, 0.0, 1e6, "a positive number of seconds");
  cl.text("--stats", &a.stats, "a file");
  cl.text("--gain", &a.gain, "a gain table (tools/flexarm gains --out)");
  cl.toggle("--check-config", &a.check_config);
  cl.custom("--inject-load", [&](const std::string& v) { return parse_inject_load(v, a.inject_load_us, a.inject_every); },
            "US:EVERY, e.g. 1500:100 (US at most 1e6)");
  cl.integer("--cpu", &a.cpu, 0, 1023, "a CPU number");
  cl.text("--git-commit", &a.git_commit, "a value");
  cl.integer("--run-id", &a.run_id, 0LL, 0x7fffffffffffffffLL, "a non-negative integer");
  cl.toggle("--restarted", &a.restarted);
  cl.text("--cycle-image", &a.cycle_image, "an ELF file (build/m7/flexarm_m7_pil.elf)");
  cl.text("--qemu", &a.qemu, "a program");
  return cl.parse_for_main(argc, argv, usage, [](const std::string& msg) { return fail(kExitBadConfiguration, msg); });
}

int run_firmware(const FirmwareArgs& args) {
  install_stop_signal_handlers();  // before any thread starts (blocked until the loop's waits)
  // Everything the process holds, allocated once here (the LCM bus's 64 KiB encode buffer
  // among it: not on the stack); nothing allocates after boot.
  const auto p = std::make_unique<Process>(args);
  const std::string why = read_setup(args, p->setup);
  if (!why.empty()) return fail(kExitBadConfiguration, why);
  const std::string refused = cycle_image_refusal(args, p->setup);
  if (!refused.empty()) return fail(kExitBadConfiguration, refused);
  if (args.check_config) return kExitOk;
  p->faults.arm(p->setup.faults, "firmware", args.restarted);
  apply_realtime_setup(p->setup.transport.firmware_rt, "flexarm firmware");  // before LCM starts its receive thread
  std::string err;
  if (!p->lcm.open(p->setup.transport.lcm_url, err)) return fail(kExitTransport, err);
  p->lcm.publish(kChannelRunInfo, p->setup.info);
  return p->setup.transport.kind == "can" ? run_over_can(*p) : run_over_lcm(*p);
}

}  // namespace flexarm
