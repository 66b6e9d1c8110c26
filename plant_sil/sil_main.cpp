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
#include "config/transport_config.hpp"
#include "downlink_logger.hpp"
#include "drivers/can/can_link_json.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/run_info.hpp"
#include "lcm_plant_node.hpp"
#include "platform/json_file.hpp"
#include "platform/realtime_setup.hpp"
#include "plant_config.hpp"
#include "sil_args.hpp"

namespace {

volatile std::sig_atomic_t g_signal = 0;
void on_signal(int s) { g_signal = s; }

int fail(int code, const std::string& msg) {
  std::fprintf(stderr, "flexarm plant: error: %s\n", msg.c_str());
  return code;
}

struct Setup {
  flexarm::PlantConfig cfg;
  flexarm::TransportConfig transport;
  std::string config_text;
};

// The configuration with the command line's overrides; "" when valid, else why not.
std::string configure(const flexarm::PlantSilArgs& a, Setup& s) {
  flexarm::ConfigDocument doc;
  std::string err;
  if (!flexarm::load_config_document(a.config, doc, err)) return err;
  flexarm::ConfigErrors errors;
  flexarm::read_plant_config(doc.root(), s.cfg, errors);
  flexarm::read_transport_config(doc.root(), s.transport, errors);
  if (!a.transport.empty()) s.transport.kind = a.transport;
  if (s.transport.kind == "can") flexarm::check_can_rate(s.transport.can, s.cfg.scenario.rate_hz, errors);
  flexarm::set_outage_ticks(s.transport.can, s.cfg.scenario.rate_hz);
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
  const flexarm::SensorModel& sensors;
  flexarm::PlantState& state;
  flexarm::EventLogWriter& log;
  flexarm::LcmBus& bus;
  flexarm::DownlinkLogger& downlink;
  std::int64_t n_ticks() const { return std::llround(args.duration_s * setup.cfg.scenario.rate_hz); }
};

int finish(const Run& r, int code, const std::string& msg, nlohmann::json stats, double wall_s, const char* how) {
  r.downlink.collect_tail(100);  // the firmware's last telemetry batches
  r.log.close();
  stats.update({{"ticks", r.n_ticks()}, {"wall_s", wall_s}, {"realtime_factor", r.args.duration_s / wall_s},
                {"clock", r.args.clock}});
  std::string err;
  if (!r.args.stats.empty() && !flexarm::write_json_file(r.args.stats, stats, err)) return fail(4, err);
  if (code) return fail(code, msg);
  if (!r.args.quiet)
    std::fprintf(stderr, "plant: 100 %% (%lld ticks in %.2f s, %.1fx real time%s)\n",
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
  if (!backend) return fail(4, err);
  static flexarm::RecordingCanBus recorder(*backend, r.log, can.profile, 1.0 / rate);
  // Stream 2..8 would be the nodes'; the emulator sends for all of them as one sender.
  static flexarm::can::FaultInjectingBus wire(recorder, can.faults, 0x100);
  static flexarm::CanArmNodes nodes(r.plant, r.sensors, rate, can.profile, can.hold_ticks,
                                    std::llround(can.heartbeat_timeout_s * rate), r.args.clock != "realtime", wire,
                                    r.log);
  const double timeout_s = r.setup.transport.peer_timeout_s;
  if (!nodes.handshake(timeout_s, g_signal, err)) return fail(3, err);
  const auto w0 = std::chrono::steady_clock::now();
  const int code = nodes.run(r.state, r.n_ticks(), timeout_s, g_signal, drain_lcm, &r.bus, r.args.quiet, err);
  const double wall = seconds_since(w0);
  const flexarm::CanPlantStats& st = nodes.stats();
  std::vector<double> rtt = st.rtt_us;
  std::sort(rtt.begin(), rtt.end());
  nlohmann::json j = {{"transport", "can"}, {"profile", flexarm::can::to_string(can.profile)},
                      {"steps", st.ticks}, {"syncs", st.syncs}, {"stale_syncs", st.stale_syncs},
                      {"skipped_sync_ticks", st.skipped_sync_ticks}, {"commands_complete", st.commands_complete},
                      {"held_ticks", st.held_ticks}, {"safe_ticks", st.safe_ticks}, {"safe_entries", st.safe_entries},
                      {"fc_safe_ticks", st.fc_safe_ticks}, {"fc_heartbeats", st.fc_heartbeats},
                      {"fc_heartbeat_losses", st.fc_heartbeat_losses}, {"lost_fc_ticks", st.lost_fc_ticks},
                      {"send_failures", nodes.send_failures()}, {"frames_recorded", recorder.frames_recorded()},
                      {"bus_load_max_pct", 100.0 * recorder.max_period_load()},
                      {"bus_load_mean_pct", 100.0 * recorder.mean_period_load()}};
  flexarm::add_percentiles(j, "rtt_us_", rtt.data(), rtt.size());
  flexarm::add_can_link_json(j, nodes.commands(), nodes.e2e_other(), st.e2e_rejected_other, st.unknown_frames, wire);
  const flexarm::TimingHistogram& si = st.sync_interval_us;
  auto edge = [&](double p) { return static_cast<std::int64_t>(si.percentile(p)); };  // whole-us bin edges
  j["sync_interval_us"] = {{"p001", edge(0.001)}, {"p50", edge(0.5)}, {"p99", edge(0.99)}, {"p999", edge(0.999)},
                           {"max", si.max()}};
  return finish(r, code, err, j, wall, ", over CAN");
}

int run_over_lcm(const Run& r) {
  static flexarm::LcmPlantNode node(r.plant, r.sensors, r.setup.cfg.scenario.rate_hz, r.args.clock != "realtime", r.bus,
                                    r.log);
  std::string err;
  if (!node.boot(err)) return fail(4, err);
  if (!r.downlink.wait_for_firmware(r.setup.transport.peer_timeout_s, g_signal, err)) return fail(3, err);
  const auto w0 = std::chrono::steady_clock::now();
  const int code = node.run(r.state, r.n_ticks(), r.setup.transport.peer_timeout_s, g_signal, r.args.quiet, err);
  const double wall = seconds_since(w0);
  node.send_stop(r.n_ticks());
  const flexarm::LcmPlantStats& st = node.stats();
  std::vector<double> rtt = st.rtt_us;
  std::sort(rtt.begin(), rtt.end());
  nlohmann::json j = {{"samples_sent", st.samples_sent}, {"commands_received", st.commands_received},
                      {"commands_rejected", st.commands_rejected}, {"stale_ticks", st.stale_ticks},
                      {"max_command_age_ticks", st.max_command_age_ticks}};
  flexarm::add_percentiles(j, "rtt_us_", rtt.data(), rtt.size());
  return finish(r, code, err, j, wall, "");
}

}  // namespace

int main(int argc, char** argv) {
  flexarm::PlantSilArgs args;
  if (const int code = flexarm::parse_plant_sil_args(argc, argv, args); code >= 0) return code;
  static Setup setup;
  if (const std::string why = configure(args, setup); !why.empty()) return fail(2, why);
  flexarm::PlantState state;
  std::string err;
  if (!flexarm::make_initial_state(setup.cfg, state, err)) return fail(2, err);
  const flexarm::Plant plant(setup.cfg.params);
  const flexarm::SensorModel sensors(setup.cfg.sensors);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  flexarm::EventLogWriter log(args.log);
  if (!log.ok()) return fail(2, args.log + ": cannot create the log");
  flexarm::apply_realtime_setup(setup.transport.plant_rt, "flexarm plant");  // before LCM starts its receive thread
  static flexarm::LcmBus bus;
  if (!bus.open(setup.transport.lcm_url, err)) return fail(4, err);
  static flexarm::DownlinkLogger downlink(bus, log);
  if (!downlink.boot(err)) return fail(4, err);
  const bool over_can = setup.transport.kind == "can";
  // The plant runs no controller: its run info carries no gain hash (the firmware's does).
  const flexarm::run_info_t info = flexarm::make_run_info(
      "plant clock=" + args.clock + " transport=" + setup.transport.kind +
          (over_can ? std::string(" profile=") + flexarm::can::to_string(setup.transport.can.profile) : "") +
          (args.no_disturbances ? " disturbances=off" : ""),
      setup.config_text, "", args.git_commit, flexarm::tool_versions_of("flexarm_plant_sil"));
  log.write(flexarm::kChannelRunInfo, info, flexarm::wall_time_us());  // the log begins with the run info
  const Run run{args, setup, plant, sensors, state, log, bus, downlink};
  return over_can ? run_over_can(run) : run_over_lcm(run);
}
