// flexarm_plant_sil: the spacecraft-arm process of the SIL. Over LCM it is the LcmPlantNode
// (lcm_plant_node.hpp); with --transport can it is the arm's CAN nodes (can_arm_nodes.hpp),
// driven by the flight computer's SYNC, and LCM only carries the firmware's telemetry to the
// log. Either way it records every message of the run in an LCM event log (the run's logger).
// Exit codes: 0 done, 2 bad configuration / arguments, 3 peer timeout, 4 transport error.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>

#include "can_arm_nodes.hpp"
#include "config/can_backend.hpp"
#include "config/message_fault_config.hpp"
#include "config/flood_fault_config.hpp"
#include "config/process_fault_config.hpp"
#include "config/safety_config.hpp"
#include "config/transport_config.hpp"
#include "downlink_logger.hpp"
#include "drivers/can/can_link_json.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/message_faults_json.hpp"
#include "drivers/lcm/run_info.hpp"
#include "lcm_plant_node.hpp"
#include "platform/exit_codes.hpp"
#include "platform/json_file.hpp"
#include "platform/realtime_setup.hpp"
#include "platform/signals.hpp"
#include "plant_config.hpp"
#include "sil_args.hpp"

namespace {

int fail(int code, const std::string& msg) {
  std::fprintf(stderr, "flexarm plant: error: %s\n", msg.c_str());
  return code;
}

struct Setup {
  flexarm::PlantConfig cfg;
  flexarm::TransportConfig transport;
  flexarm::SafetyConfig safety;
  flexarm::MessageFaultConfig message_faults;  // [faults] rates (over CAN: in transport.can.faults)
  flexarm::ProcessFaultPlan faults;  // [[faults.process]] with target "plant"
  std::string config_text;
};

flexarm::ProcessFaultInjector g_faults;  // armed at boot; checked at every tick boundary

// The configuration with the command line's overrides; "" when valid, else why not.
std::string configure(const flexarm::PlantSilArgs& a, Setup& s) {
  flexarm::ConfigDocument doc;
  std::string err;
  if (!flexarm::load_config_document(a.config, doc, err)) return err;
  flexarm::ConfigErrors errors;
  flexarm::read_plant_config(doc.root(), s.cfg, errors);
  flexarm::read_transport_config(doc.root(), s.transport, errors);
  flexarm::read_safety_config(doc.root(), s.safety, errors);
  flexarm::read_message_faults(doc.root(), s.transport, s.message_faults, errors);
  flexarm::read_process_faults(doc.root(), s.cfg.scenario.rate_hz, "plant", s.faults, errors);
  if (!a.transport.empty()) s.transport.kind = a.transport;
  flexarm::read_flood_faults(doc.root(), s.transport.kind, errors);  // sent by the supervisor's flooder
  flexarm::apply_message_faults_to_can(s.message_faults, s.transport, errors);
  if (s.transport.kind == "can") flexarm::check_can_rate(s.transport.can, s.cfg.scenario.rate_hz, errors);
  flexarm::set_can_ticks(s.transport.can, s.cfg.scenario.rate_hz);
  if (!errors.ok()) return "invalid configuration " + a.config + ":\n" + errors.joined();
  if (!a.lcm_url.empty()) s.transport.lcm_url = a.lcm_url;
  if (a.peer_timeout_s > 0.0) s.transport.peer_timeout_s = a.peer_timeout_s;
  if (a.cpu >= 0) s.transport.plant_rt.cpu = a.cpu;
  if (a.no_disturbances) s.cfg.params.disturbances.enabled = false;
  s.config_text = doc.text();
  return "";
}

struct Run {
  const flexarm::PlantSilArgs& args;
  const Setup& setup;
  const flexarm::Plant& plant;
  flexarm::SensorModel& sensors;
  flexarm::PlantState& state;
  flexarm::EventLogWriter& log;
  flexarm::LcmBus& bus;
  flexarm::DownlinkLogger& downlink;
  flexarm::RunIdentity id;
  std::int64_t n_ticks() const { return std::llround(args.duration_s * setup.cfg.scenario.rate_hz); }
};

// The end of every run that started, whatever stopped it: the firmware's last telemetry
// batches and the log closed, then the stats file (with the exit code). A log or stats file
// that could not be written makes it an I/O error, whatever else happened.
int finish(const Run& r, int code, const std::string& msg, nlohmann::json stats, double wall_s, const char* how) {
  nlohmann::json message_faults = stats.value("message_faults_injected", nlohmann::json::object());
  stats.erase("message_faults_injected");
  nlohmann::json& injected = stats["faults_injected"] = message_faults;  // + [faults] sensor: samples altered
  for (int k = 0; k < flexarm::kSensorFaultKinds; ++k)
    if (r.sensors.injected()[k] > 0) injected[flexarm::kSensorFaultKindNames[k]] = r.sensors.injected()[k];
  stats["process_faults"] = {{"stalls", g_faults.stalls()}, {"stalled_s", g_faults.stalled_s()},
                             {"last_stall_tick", g_faults.last_stall_tick()}, {"restarts", g_faults.restarts()}};  // [[faults.process]] (a kill leaves none)
  r.downlink.collect_tail(100);  // the firmware's last telemetry batches
  const bool log_ok = r.log.close();
  std::string why = msg;
  if (!log_ok && code != flexarm::kExitIo) {
    if (code != flexarm::kExitOk) std::fprintf(stderr, "flexarm plant: error: %s\n", msg.c_str());
    why = r.log.error();
    code = flexarm::kExitIo;
  }
  stats.update({{"ticks", r.n_ticks()}, {"wall_s", wall_s}, {"realtime_factor", r.args.duration_s / wall_s},
                {"clock", r.args.clock}, {"exit_code", code}, {"exit_reason", code ? why : std::string("completed")}});
  std::string err;
  if (!r.args.stats.empty() && !flexarm::write_json_file(r.args.stats, stats, err)) {
    if (code != flexarm::kExitOk) std::fprintf(stderr, "flexarm plant: error: %s\n", why.c_str());
    return fail(flexarm::kExitIo, err);
  }
  if (code) return fail(code, why);
  if (!r.args.quiet && r.args.progress_fd < 0)
    std::fprintf(stderr, "plant: done, %lld ticks in %.2f s, %.1fx real time%s\n",
                 static_cast<long long>(r.n_ticks()), wall_s, r.args.duration_s / wall_s, how);
  return 0;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void drain_lcm(void* bus) { static_cast<flexarm::LcmBus*>(bus)->drain(); }

int run_over_can(const Run& r) {
  const flexarm::CanTransportConfig& can = r.setup.transport.can;
  const double rate = r.setup.cfg.scenario.rate_hz;
  std::string err;
  std::unique_ptr<flexarm::can::CanBus> backend = flexarm::open_can_backend(can, err);
  if (!backend) return fail(flexarm::kExitTransport, err);
  static flexarm::RecordingCanBus recorder(*backend, r.log, can.profile, 1.0 / rate);
  // Stream 2..8 would be the nodes'; the emulator sends for all of them as one sender.
  static flexarm::can::FaultInjectingBus wire(recorder, can.faults, 0x100);
  static flexarm::CanArmNodes nodes(r.plant, r.sensors, rate, can.profile, r.setup.safety.hold_ticks,
                                    can.heartbeat_timeout_ticks, r.args.clock != "realtime", wire,
                                    r.log);
  nodes.set_identity(r.id);
  nodes.set_process_faults(&g_faults);
  nodes.set_recorder(&recorder);
  nodes.set_resync_on_restart(r.setup.safety.on_peer_restart == "resync");
  const double timeout_s = r.setup.transport.peer_timeout_s;
  if (!nodes.handshake(timeout_s, flexarm::stop_signal_flag(), err))
    return fail(flexarm::stop_signalled() ? flexarm::kExitInterrupted : flexarm::kExitPeerLost, err);
  const auto w0 = std::chrono::steady_clock::now();
  flexarm::ProgressReport progress("plant", r.n_ticks(), rate, r.args.progress_fd, r.args.quiet);
  const int code = nodes.run(r.state, r.n_ticks(), timeout_s, flexarm::stop_signal_flag(), drain_lcm, &r.bus, progress, err);
  const double wall = seconds_since(w0);
  const flexarm::CanPlantStats& st = nodes.stats();
  std::vector<double> rtt = st.rtt_us;
  std::sort(rtt.begin(), rtt.end());
  nlohmann::json j = flexarm::fields_json(st);
  flexarm::add_fields(j, nodes.hold());
  j.update({{"transport", "can"}, {"profile", flexarm::can::to_string(can.profile)},
            {"send_failures", nodes.send_failures()}, {"frames_recorded", recorder.frames_recorded()},
            {"bus_load_max_pct", 100.0 * recorder.max_period_load()},
            {"bus_load_mean_pct", 100.0 * recorder.mean_period_load()}});
  flexarm::add_percentiles(j, "rtt_us_", rtt.data(), rtt.size());
  flexarm::add_can_link_json(j, nodes.commands(), nodes.e2e_other(), st.e2e_rejected_other, st.unknown_frames, wire);
  const flexarm::TimingHistogram& si = st.sync_interval_us;
  auto edge = [&](double p) { return static_cast<std::int64_t>(si.percentile(p)); };  // whole-us bin edges
  j["sync_interval_us"] = {{"p001", edge(0.001)}, {"p50", edge(0.5)}, {"p99", edge(0.99)}, {"p999", edge(0.999)},
                           {"max", si.max()}};
  return finish(r, code, err, j, wall, ", over CAN");
}

int run_over_lcm(const Run& r) {
  static flexarm::LcmPlantNode node(r.plant, r.sensors, r.setup.cfg.scenario.rate_hz, r.args.clock != "realtime",
                                    r.setup.safety.hold_ticks, r.bus, r.log, r.id,
                                    r.setup.safety.on_peer_restart == "resync", r.setup.message_faults);
  node.set_process_faults(&g_faults);
  std::string err;
  if (!node.boot(err)) return fail(flexarm::kExitTransport, err);
  if (!r.downlink.wait_for_firmware(r.setup.transport.peer_timeout_s, flexarm::stop_signal_flag(), err))
    return fail(flexarm::stop_signalled() ? flexarm::kExitInterrupted : flexarm::kExitPeerLost, err);
  const auto w0 = std::chrono::steady_clock::now();
  flexarm::ProgressReport progress("plant", r.n_ticks(), r.setup.cfg.scenario.rate_hz, r.args.progress_fd, r.args.quiet);
  const int code = node.run(r.state, r.n_ticks(), r.setup.transport.peer_timeout_s, flexarm::stop_signal_flag(), progress,
                            err);
  const double wall = seconds_since(w0);
  node.send_stop(r.n_ticks());
  const flexarm::LcmPlantStats& st = node.stats();
  std::vector<double> rtt = st.rtt_us;
  std::sort(rtt.begin(), rtt.end());
  nlohmann::json j = flexarm::fields_json(st);
  flexarm::add_fields(j, node.hold());
  j["transport"] = "lcm";
  j["foreign_messages"] = st.foreign_messages + r.downlink.foreign_messages();  // and the downlink's
  j["message_faults_injected"] = flexarm::fates_json("sample_", node.sample_faults());
  flexarm::add_percentiles(j, "rtt_us_", rtt.data(), rtt.size());
  return finish(r, code, err, j, wall, "");
}

}  // namespace

int main(int argc, char** argv) {
  flexarm::PlantSilArgs args;
  if (const int code = flexarm::parse_plant_sil_args(argc, argv, args); code >= 0) return code;
  static Setup setup;
  flexarm::install_stop_signal_handlers();  // before any thread starts (blocked until the waits)
  if (const std::string why = configure(args, setup); !why.empty()) return fail(flexarm::kExitBadConfiguration, why);
  g_faults.arm(setup.faults, "plant", args.restarted);
  flexarm::PlantState state;
  std::string err;
  if (!flexarm::make_initial_state(setup.cfg, state, err)) return fail(flexarm::kExitBadConfiguration, err);
  if (args.check_config) return flexarm::kExitOk;
  const flexarm::Plant plant(setup.cfg.params);
  static flexarm::SensorModel sensors(setup.cfg.sensors);
  flexarm::EventLogWriter log(args.log);
  if (!log.ok()) return fail(flexarm::kExitIo, log.error());
  flexarm::apply_realtime_setup(setup.transport.plant_rt, "flexarm plant");  // before LCM starts its receive thread
  static flexarm::LcmBus bus;
  if (!bus.open(setup.transport.lcm_url, err)) return fail(flexarm::kExitTransport, err);
  const flexarm::RunIdentity id{args.run_id, flexarm::new_boot_epoch()};
  static flexarm::DownlinkLogger downlink(bus, log, id);
  if (!downlink.boot(err)) return fail(flexarm::kExitTransport, err);
  flexarm::unblock_stop_signals();  // LCM's receive thread exists: signals now interrupt this one
  const bool over_can = setup.transport.kind == "can";
  // The plant runs no controller: its run info carries no gain hash (the firmware's does).
  flexarm::run_info_t info = flexarm::make_run_info(
      "plant clock=" + args.clock + " transport=" + setup.transport.kind +
          (over_can ? std::string(" profile=") + flexarm::can::to_string(setup.transport.can.profile) : "") +
          (args.no_disturbances ? " disturbances=off" : ""),
      setup.config_text, "", "", args.git_commit, flexarm::tool_versions_of("flexarm_plant_sil"));
  flexarm::stamp(info, id);
  log.write(flexarm::kChannelRunInfo, info, flexarm::wall_time_us());  // the log begins with the run info
  if (!log.flush()) return fail(flexarm::kExitIo, log.error());
  const Run run{args, setup, plant, sensors, state, log, bus, downlink, id};
  return over_can ? run_over_can(run) : run_over_lcm(run);
}
