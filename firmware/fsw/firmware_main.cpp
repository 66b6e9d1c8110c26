// flexarm_firmware: the flight computer's process. Boot: read and validate the
// configuration ([scenario], [controller], [transport]), check the compiled-in AVSC gain,
// open the control transport (LCM, or the arm's CAN bus with LCM as the telemetry downlink);
// then run the rate group (lockstep or real time) until the plant says stop. Exit codes:
// 0 stopped normally, 2 bad configuration / arguments, 3 peer timeout, 4 transport error.

#include <cinttypes>
#include <memory>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <toml++/toml.h>

#include <flexarm/run_info_t.hpp>

#include "fsw/can_flight_computer.hpp"
#include "fsw/executive.hpp"
#include "platform/realtime_setup.hpp"
#include "config/can_backend.hpp"
#include "drivers/can/can_link_json.hpp"
#include "platform/command_line.hpp"
#include "config/controller_config.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/run_info.hpp"
#include "config/transport_config.hpp"

namespace {

int fail(int code, const std::string& msg) {
  std::fprintf(stderr, "flexarm firmware: error: %s\n", msg.c_str());
  return code;
}

void usage(FILE* out) {
  std::fprintf(out,
               "usage: flexarm_firmware [--config FILE] [--clock lockstep|realtime] [--transport lcm|can] [--lcm-url URL]\n"
               "                        [--controller ntsmc|smc] [--switching fuzzy|sat|sgn] [--avsc on|off]\n"
               "                        [--peer-timeout S] [--stats FILE] [--git-commit SHA] [--cpu N]\n"
               "                        [--inject-load US:EVERY]   (test hook: overload every EVERY-th cycle)\n");
}

void write_can_stats(const std::string& path, const flexarm::CanFlightComputer& fc, const flexarm::can::FaultInjectingBus& bus,
                     std::int64_t publish_failures) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return;
  const flexarm::CanFcStats& st = fc.stats();
  std::fprintf(f,
               "{\"transport\": \"can\", \"syncs_sent\": %" PRId64 ", \"cycles\": %" PRId64 ", \"last_tick\": %" PRId64 ", \"complete_samples\": %" PRId64
               ", \"held_ticks\": %" PRId64 ", \"safe_ticks\": %" PRId64 ", \"safe_entries\": %" PRId64
               ", \"stale_data_ticks\": %" PRId64 ", \"invalid_samples\": %" PRId64 ", \"node_losses\": %" PRId64
               ", \"lost_node_ticks\": %" PRId64 ", \"commands_sent\": %" PRId64 ", \"send_failures\": %" PRId64
               ", \"publish_failures\": %" PRId64 ", \"heartbeats_received\": %" PRId64
               ", \"cycle_slips\": %" PRId64 ", \"deadline_misses\": %" PRId64 ", \"max_exec_us\": %.3f",
               st.syncs_sent, st.cycles, st.last_tick, st.complete_samples, st.held_ticks, st.safe_ticks, st.safe_entries,
               st.stale_data_ticks, st.invalid_samples, st.node_losses, st.lost_node_ticks, st.commands_sent,
               st.send_failures, publish_failures, st.heartbeats_received, st.cycle_slips, st.deadline_misses,
               st.max_exec_us);
  flexarm::write_can_link_json(f, fc.assembler(), fc.e2e_other(), st.e2e_rejected_other, st.unknown_frames, bus);
  std::fprintf(f,
               ", \"histogram\": {\"exec_us_p50\": %.0f, \"exec_us_p99\": %.0f, \"exec_us_p999\": %.0f"
               ", \"wake_latency_us_p50\": %.0f, \"wake_latency_us_p99\": %.0f, \"wake_latency_us_p999\": %.0f"
               ", \"wake_latency_us_max\": %.3f}}\n",
               st.exec_us.percentile(0.5), st.exec_us.percentile(0.99), st.exec_us.percentile(0.999),
               st.wake_latency_us.percentile(0.5), st.wake_latency_us.percentile(0.99),
               st.wake_latency_us.percentile(0.999), st.wake_latency_us.max());
  std::fclose(f);
}

}  // namespace

int main(int argc, char** argv) {
  std::string config, clock = "lockstep", transport_kind, url, controller, switching, avsc, stats_path, git_commit = "unknown";
  double peer_timeout = -1.0, inject_us = 0.0;
  int cpu = -1, inject_every = 0;
  flexarm::CommandLine cl;
  cl.text("--config", &config, "a file");
  cl.choice("--clock", &clock, {"lockstep", "realtime"});
  cl.choice("--transport", &transport_kind, {"lcm", "can"});
  cl.text("--lcm-url", &url, "a URL");
  cl.choice("--controller", &controller, {"ntsmc", "smc"});
  cl.choice("--switching", &switching, {"fuzzy", "sat", "sgn"});
  cl.choice("--avsc", &avsc, {"on", "off"});
  cl.number("--peer-timeout", &peer_timeout, 0.0, 1e6, "a positive number of seconds");
  cl.text("--stats", &stats_path, "a file");
  cl.custom("--inject-load",  // test hook: US:EVERY, busy-wait US in every EVERY-th cycle
            [&](const std::string& v) {
              return std::sscanf(v.c_str(), "%lf:%d", &inject_us, &inject_every) == 2 && inject_us >= 0 &&
                     inject_every >= 1;
            },
            "US:EVERY, e.g. 1500:100");
  cl.integer("--cpu", &cpu, 0, 1023, "a CPU number");
  cl.text("--git-commit", &git_commit, "a value");
  switch (cl.parse(argc, argv)) {
    case flexarm::CommandLine::Result::kHelp: usage(stdout); return 0;
    case flexarm::CommandLine::Result::kError: usage(stderr); return fail(2, cl.error());
    case flexarm::CommandLine::Result::kOk: break;
  }

  std::string config_text, read_err;
  if (!flexarm::read_text_file(config, config_text, read_err)) return fail(2, read_err);
  flexarm::ConfigErrors errors;
  flexarm::ControllerParams params;
  flexarm::TransportConfig transport;
  flexarm::ConfigDocument doc;
  if (!doc.load_string(config_text, errors)) return fail(2, "invalid configuration:\n" + errors.joined());
  flexarm::read_controller_config(doc.root(), params, errors);
  flexarm::read_transport_config(doc.root(), transport, errors);
  if (!transport_kind.empty()) transport.kind = transport_kind;
  if (transport.kind == "can") flexarm::check_can_rate(transport.can, params.scenario.rate_hz, errors);
  flexarm::set_outage_ticks(transport.can, params.scenario.rate_hz);
  if (errors.ok()) flexarm::check_compiled_gain(params, errors);
  if (!errors.ok()) return fail(2, "refusing to boot: invalid configuration " + config + ":\n" + errors.joined());
  // Values were checked while parsing the arguments.
  if (!controller.empty()) flexarm::apply_controller_override(params, "controller", controller);
  if (!switching.empty()) flexarm::apply_controller_override(params, "switching", switching);
  if (!avsc.empty()) flexarm::apply_controller_override(params, "avsc", avsc);
  if (!url.empty()) transport.lcm_url = url;
  if (peer_timeout > 0.0) transport.peer_timeout_s = peer_timeout;

  if (cpu >= 0) transport.firmware_rt.cpu = cpu;
  flexarm::apply_realtime_setup(transport.firmware_rt, "flexarm firmware");  // before LCM starts its receive thread
  static flexarm::LcmBus bus;  // 64 KiB encode buffer: static storage, not the stack
  std::string err;
  if (!bus.open(transport.lcm_url, err)) return fail(4, err);

  const flexarm::run_info_t info = flexarm::make_run_info(
      "firmware clock=" + clock + " transport=" + transport.kind +
          (transport.kind == "can" ? std::string(" profile=") + flexarm::can::to_string(transport.can.profile) : "") +
          " " + flexarm::controller_role(params),
      config_text, flexarm::hex16(flexarm::compiled_avsc_design_hash()), git_commit,
      flexarm::tool_versions_of("flexarm_firmware"));
  bus.publish(flexarm::kChannelRunInfo, info);

  if (transport.kind == "can") {
    if (inject_every > 0) return fail(2, "--inject-load is a test hook of the LCM executive, not of the CAN flight computer");
    std::unique_ptr<flexarm::can::CanBus> backend = flexarm::open_can_backend(transport.can, err);
    if (!backend) return fail(4, err);
    static flexarm::can::FaultInjectingBus can_bus(*backend, transport.can.faults,
                                                  static_cast<std::uint64_t>(flexarm::can::Node::kFc));
    static flexarm::TelemetryLink telemetry(bus, transport.telemetry_batch);
    static flexarm::CanFlightComputer fc(params, flexarm::compiled_avsc_gain(), can_bus, transport.can.profile, &telemetry);
    fc.boot();
    if (!fc.wait_for_start(transport.peer_timeout_s))
      return fail(3, "no START from the arm's nodes within " + std::to_string(transport.peer_timeout_s) +
                         " s of boot (are the plant and the bus up?)");
    bus.publish(flexarm::kChannelRunInfo, info);  // once more: the plant is certainly logging now
    flexarm::CanFcOptions opts;
    opts.realtime = clock == "realtime";
    opts.peer_timeout_s = transport.peer_timeout_s;
    opts.collect_phase = transport.can.collect_phase;
    opts.hold_ticks = transport.can.hold_ticks;
    opts.heartbeat_timeout_ticks = static_cast<std::int64_t>(transport.can.heartbeat_timeout_s * params.scenario.rate_hz);
    const flexarm::ExecutiveExit why = fc.run(opts);
    telemetry.flush();
    if (!stats_path.empty()) write_can_stats(stats_path, fc, can_bus, telemetry.publish_failures());
    switch (why) {
      case flexarm::ExecutiveExit::kStopped: return 0;
      case flexarm::ExecutiveExit::kPeerTimeout:
        return fail(3, "no frame from the arm's nodes for " + std::to_string(transport.peer_timeout_s) +
                           " s (last tick " + std::to_string(fc.stats().last_tick) + "): bus or plant lost");
      case flexarm::ExecutiveExit::kBusError: return fail(4, std::string("CAN transport error: ") + can_bus.last_error());
    }
    return 4;
  }

  static flexarm::FirmwareExecutive exec(params, flexarm::compiled_avsc_gain(), bus, transport.telemetry_batch);
  if (!exec.boot(err)) return fail(4, err);

  if (!exec.wait_for_plant(transport.peer_timeout_s))
    return fail(3, "no sample from the plant within " + std::to_string(transport.peer_timeout_s) + " s of boot");

  // Once more, now that the plant is certainly listening: the run log records it.
  bus.publish(flexarm::kChannelRunInfo, info);
  exec.set_injected_load(inject_us, inject_every);
  flexarm::ExecutiveOptions opts;
  opts.realtime = clock == "realtime";
  opts.peer_timeout_s = transport.peer_timeout_s;
  opts.phase = transport.firmware_phase;
  const flexarm::ExecutiveExit why = exec.run(opts);
  exec.flush_telemetry();
  const flexarm::ExecutiveStats& st = exec.stats();
  if (!stats_path.empty()) {
    if (FILE* f = std::fopen(stats_path.c_str(), "w")) {
      std::fprintf(f,
                   "{\"cycles\": %" PRId64 ", \"samples_received\": %" PRId64 ", \"rejected_samples\": %" PRId64
                   ", \"lost_samples\": %" PRId64 ", \"commands_sent\": %" PRId64 ", \"publish_failures\": %" PRId64
                   ", \"cycle_slips\": %" PRId64 ", \"deadline_misses\": %" PRId64
                   ", \"cycles_without_sample\": %" PRId64 ", \"superseded_samples\": %" PRId64 ", \"max_exec_us\": %.3f, \"last_tick\": %" PRId64
                   ", \"histogram\": {\"exec_us_p50\": %.0f, \"exec_us_p99\": %.0f, \"exec_us_p999\": %.0f"
                   ", \"wake_latency_us_p50\": %.0f, \"wake_latency_us_p99\": %.0f, \"wake_latency_us_p999\": %.0f"
                   ", \"wake_latency_us_max\": %.3f}}\n",
                   st.cycles, st.samples_received, st.rejected_samples, st.lost_samples, st.commands_sent,
                   exec.publish_failures(), st.cycle_slips, st.deadline_misses, st.cycles_without_sample, st.superseded_samples,
                   st.max_exec_us,
                   st.last_tick, st.exec_us.percentile(0.5), st.exec_us.percentile(0.99), st.exec_us.percentile(0.999),
                   st.wake_latency_us.percentile(0.5), st.wake_latency_us.percentile(0.99),
                   st.wake_latency_us.percentile(0.999), st.wake_latency_us.max());
      std::fclose(f);
    }
  }
  switch (why) {
    case flexarm::ExecutiveExit::kStopped: return 0;
    case flexarm::ExecutiveExit::kPeerTimeout:
      return fail(3, "no sample from the plant for " + std::to_string(transport.peer_timeout_s) +
                         " s (last tick " + std::to_string(st.last_tick) + "): peer lost");
    case flexarm::ExecutiveExit::kBusError: return fail(4, "LCM transport error");
  }
  return 4;
}
