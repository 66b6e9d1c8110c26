// flexarm_plant_sil: the spacecraft-arm process of the SIL. Publishes sensor samples over
// LCM, applies the firmware's commands with the tick semantics of plant-model.md section 8,
// and records every message of the run in an LCM event log (it is the run's logger, so no
// extra process wakes for each message).
//  - lockstep: publish sample k, wait for command k, advance over [t_k, t_k+1);
//  - real time: paced to wall time (absolute deadlines); over [t_k, t_k+1) it applies the
//    latest command received by t_k+1 (the age is counted, not assumed).
// With --transport can the plant is the arm's CAN nodes instead (can_arm_nodes.hpp): driven
// by the flight computer's SYNC; LCM then only carries the firmware's telemetry to the log.
// Exit codes: 0 done, 2 bad configuration / arguments, 3 peer timeout, 4 transport error.

#include <time.h>

#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <algorithm>
#include <vector>
#include <string>
#include <toml++/toml.h>

#include <flexarm/actuator_cmd_t.hpp>
#include <flexarm/run_control_t.hpp>
#include <flexarm/run_info_t.hpp>
#include <flexarm/sensor_sample_t.hpp>

#include "platform/clock.hpp"
#include "platform/command_line.hpp"
#include "platform/realtime_setup.hpp"
#include "can_arm_nodes.hpp"
#include "event_log.hpp"
#include "config/can_backend.hpp"
#include "drivers/can/can_link_json.hpp"
#include "truth_message.hpp"
#include "drivers/lcm/lcm_bus.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/run_info.hpp"
#include "config/transport_config.hpp"
#include "core/control/safe_state.hpp"
#include "plant_config.hpp"

namespace {

volatile std::sig_atomic_t g_signal = 0;
void on_signal(int s) { g_signal = s; }

int fail(int code, const std::string& msg) {
  std::fprintf(stderr, "flexarm plant: error: %s\n", msg.c_str());
  return code;
}

void usage(FILE* out) {
  std::fprintf(out,
               "usage: flexarm_plant_sil --log FILE [--config FILE] [--clock lockstep|realtime] [--transport lcm|can]\n"
               "                         [--duration T]\n"
               "                         [--lcm-url URL] [--peer-timeout S] [--stats FILE] [--git-commit SHA]\n"
               "                         [--no-disturbances] [--quiet] [--cpu N]\n");
}

// Receive side: the firmware's messages, logged as they arrive; commands decoded.
struct Receiver {
  flexarm::EventLogWriter* log = nullptr;
  flexarm::actuator_cmd_t msg;
  flexarm::ActuatorCommand latest;  // newest accepted command
  std::int64_t latest_tick = -1;
  std::int64_t received = 0, rejected = 0;
  bool firmware_alive = false;
  static void on_command(const char* ch, const std::uint8_t* data, std::uint32_t size, void* self) {
    auto* r = static_cast<Receiver*>(self);
    r->log->write_raw(ch, data, size, flexarm::wall_time_us());
    ++r->received;  // every command message; the bad ones are also counted as rejected
    if (r->msg.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
      ++r->rejected;
      return;
    }
    flexarm::ActuatorCommand c;
    flexarm::from_lcm(r->msg, c);
    bool finite = std::isfinite(c.uj_N);
    for (double v : c.tau_Nm) finite = finite && std::isfinite(v);
    for (double v : c.fm_N) finite = finite && std::isfinite(v);
    if (!finite || c.tick <= r->latest_tick) {  // garbage, duplicate or reordered
      ++r->rejected;
      return;
    }
    r->latest = c;
    r->latest_tick = c.tick;
  }
  static void on_other(const char* ch, const std::uint8_t* data, std::uint32_t size, void* self) {
    auto* r = static_cast<Receiver*>(self);
    r->log->write_raw(ch, data, size, flexarm::wall_time_us());
  }
  // Before the run only the firmware publishes heartbeats: it is subscribed and waiting.
  static void on_control(const char* ch, const std::uint8_t* data, std::uint32_t size, void* self) {
    on_other(ch, data, size, self);
    static_cast<Receiver*>(self)->firmware_alive = true;
  }
};

void drain_lcm(void* bus) { static_cast<flexarm::LcmBus*>(bus)->drain(); }

void write_can_stats(const std::string& path, const flexarm::CanArmNodes& nodes, const flexarm::RecordingCanBus& rec,
                     const flexarm::can::FaultInjectingBus& wire, std::int64_t n_ticks, double duration, double wall,
                     const std::string& clock, const std::string& profile) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return;
  const flexarm::CanPlantStats& st = nodes.stats();
  std::vector<double> rtt = st.rtt_us;
  std::sort(rtt.begin(), rtt.end());
  auto pct = [&](double p) {
    return rtt.empty() ? 0.0 : rtt[std::min(rtt.size() - 1, static_cast<size_t>(p * static_cast<double>(rtt.size())))];
  };
  std::fprintf(f, "{\"transport\": \"can\", \"profile\": \"%s\", \"rtt_us_p50\": %.3f, \"rtt_us_p99\": %.3f, \"rtt_us_p999\": %.3f, \"rtt_us_max\": %.3f, ",
               profile.c_str(), pct(0.5), pct(0.99), pct(0.999), rtt.empty() ? 0.0 : rtt.back());
  std::fprintf(f,
               "\"ticks\": %lld, \"steps\": %" PRId64 ", \"syncs\": %" PRId64 ", \"stale_syncs\": %" PRId64
               ", \"skipped_sync_ticks\": %" PRId64 ", \"commands_complete\": %" PRId64 ", \"held_ticks\": %" PRId64
               ", \"safe_ticks\": %" PRId64 ", \"safe_entries\": %" PRId64 ", \"fc_safe_ticks\": %" PRId64
               ", \"fc_heartbeats\": %" PRId64 ", \"fc_heartbeat_losses\": %" PRId64 ", \"lost_fc_ticks\": %" PRId64
               ", \"send_failures\": %" PRId64,
               static_cast<long long>(n_ticks), st.ticks, st.syncs, st.stale_syncs, st.skipped_sync_ticks,
               st.commands_complete, st.held_ticks, st.safe_ticks, st.safe_entries, st.fc_safe_ticks, st.fc_heartbeats,
               st.fc_heartbeat_losses, st.lost_fc_ticks, nodes.send_failures());
  flexarm::write_can_link_json(f, nodes.commands(), nodes.e2e_other(), st.e2e_rejected_other, st.unknown_frames, wire);
  std::fprintf(f, ", \"frames_recorded\": %" PRId64 ", \"bus_load_max_pct\": %.2f, \"bus_load_mean_pct\": %.2f",
               rec.frames_recorded(), 100.0 * rec.max_period_load(), 100.0 * rec.mean_period_load());
  const flexarm::TimingHistogram& si = st.sync_interval_us;
  std::fprintf(f,
               ", \"sync_interval_us\": {\"p001\": %.0f, \"p50\": %.0f, \"p99\": %.0f, \"p999\": %.0f, \"max\": %.3f}",
               si.percentile(0.001), si.percentile(0.5), si.percentile(0.99), si.percentile(0.999), si.max());
  std::fprintf(f, ", \"wall_s\": %.6f, \"realtime_factor\": %.3f, \"clock\": \"%s\"}\n", wall, duration / wall,
               clock.c_str());
  std::fclose(f);
}

void sleep_until(std::int64_t t_ns) {
  const timespec ts{static_cast<time_t>(t_ns / 1000000000LL), static_cast<long>(t_ns % 1000000000LL)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !g_signal) {
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string config, clock = "lockstep", transport_kind, url, log_path, stats_path, git_commit = "unknown";
  double duration = 20.0, peer_timeout = -1.0;
  bool no_dist = false, quiet = false;
  int cpu = -1;
  flexarm::CommandLine cl;
  cl.text("--config", &config, "a file");
  cl.choice("--clock", &clock, {"lockstep", "realtime"});
  cl.choice("--transport", &transport_kind, {"lcm", "can"});
  cl.text("--lcm-url", &url, "a URL");
  cl.text("--log", &log_path, "a file");
  cl.text("--stats", &stats_path, "a file");
  cl.integer("--cpu", &cpu, 0, 1023, "a CPU number");
  cl.text("--git-commit", &git_commit, "a value");
  cl.number("--duration", &duration, 0.0, 1e6, "a positive number of seconds");
  cl.number("--peer-timeout", &peer_timeout, 0.0, 1e6, "a positive number of seconds");
  cl.toggle("--no-disturbances", &no_dist);
  cl.toggle("--quiet", &quiet);
  switch (cl.parse(argc, argv)) {
    case flexarm::CommandLine::Result::kHelp: usage(stdout); return 0;
    case flexarm::CommandLine::Result::kError: usage(stderr); return fail(2, cl.error());
    case flexarm::CommandLine::Result::kOk: break;
  }
  if (log_path.empty()) return fail(2, "--log FILE is required");

  std::string config_text, read_err;
  if (!flexarm::read_text_file(config, config_text, read_err)) return fail(2, read_err);
  flexarm::ConfigErrors errors;
  flexarm::PlantConfig cfg;
  flexarm::ConfigDocument doc;
  if (!doc.load_string(config_text, errors)) return fail(2, "invalid configuration:\n" + errors.joined());
  flexarm::read_plant_config(doc.root(), cfg, errors);
  flexarm::TransportConfig transport;
  flexarm::read_transport_config(doc.root(), transport, errors);
  std::string lcm_url = transport.lcm_url;
  double timeout_s = transport.peer_timeout_s;
  flexarm::RealtimeSetup plant_rt = transport.plant_rt;
  if (!transport_kind.empty()) transport.kind = transport_kind;
  const bool over_can = transport.kind == "can";
  if (over_can) flexarm::check_can_rate(transport.can, cfg.scenario.rate_hz, errors);
  flexarm::set_outage_ticks(transport.can, cfg.scenario.rate_hz);
  if (!errors.ok()) return fail(2, "invalid configuration " + config + ":\n" + errors.joined());
  if (!url.empty()) lcm_url = url;
  if (peer_timeout > 0.0) timeout_s = peer_timeout;
  if (no_dist) cfg.params.disturbances.enabled = false;

  flexarm::PlantState state;
  std::string err;
  if (!flexarm::make_initial_state(cfg, state, err)) return fail(2, err);
  const flexarm::Plant plant(cfg.params);
  const flexarm::SensorModel sensors(cfg.sensors);

  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);

  flexarm::EventLogWriter log(log_path);
  if (!log.ok()) return fail(2, log_path + ": cannot create the log");
  if (cpu >= 0) plant_rt.cpu = cpu;
  flexarm::apply_realtime_setup(plant_rt, "flexarm plant");  // before LCM starts its receive thread
  static flexarm::LcmBus bus;
  if (!bus.open(lcm_url, err)) return fail(4, err);
  static Receiver rx;
  rx.log = &log;
  if ((!over_can && !bus.subscribe(flexarm::kChannelCommand, &Receiver::on_command, &rx, 64, err)) ||
      !bus.subscribe("FLEXARM_(TELEMETRY|TIMING|RUN_INFO)", &Receiver::on_other, &rx, 256, err) ||
      !bus.subscribe(flexarm::kChannelRunControl, &Receiver::on_control, &rx, 64, err))
    return fail(4, err);

  // The plant runs no controller: its run info carries no gain hash (the firmware's does).
  const flexarm::run_info_t info = flexarm::make_run_info(
      "plant clock=" + clock + " transport=" + transport.kind +
          (over_can ? std::string(" profile=") + flexarm::can::to_string(transport.can.profile) : "") +
          (no_dist ? " disturbances=off" : ""),
      config_text, "", git_commit, flexarm::tool_versions_of("flexarm_plant_sil"));
  log.write(flexarm::kChannelRunInfo, info, flexarm::wall_time_us());  // the log begins with the run info

  if (over_can) {
    std::unique_ptr<flexarm::can::CanBus> backend = flexarm::open_can_backend(transport.can, err);
    if (!backend) return fail(4, err);
    static flexarm::RecordingCanBus recorder(*backend, log, transport.can.profile, 1.0 / cfg.scenario.rate_hz);
    // Stream 2..8 would be the nodes'; the emulator sends for all of them as one sender.
    static flexarm::can::FaultInjectingBus wire(recorder, transport.can.faults, 0x100);
    static flexarm::CanArmNodes nodes(plant, sensors, cfg.scenario.rate_hz, transport.can.profile,
                                      transport.can.hold_ticks,
                                      std::llround(transport.can.heartbeat_timeout_s * cfg.scenario.rate_hz),
                                      clock != "realtime", wire, log);
    if (!nodes.handshake(timeout_s, g_signal, err)) return fail(3, err);
    const long long n = std::llround(duration * cfg.scenario.rate_hz);
    const auto w0 = std::chrono::steady_clock::now();
    const int code = nodes.run(state, n, timeout_s, g_signal, drain_lcm, &bus, quiet, err);
    const double w = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    // Collect the firmware's last telemetry batches.
    for (const std::int64_t until = flexarm::monotonic_ns() + 100000000; flexarm::monotonic_ns() < until;)
      if (bus.wait_and_handle((until - flexarm::monotonic_ns()) / 1000 + 1) < 0) break;
    log.close();
    if (!stats_path.empty())
      write_can_stats(stats_path, nodes, recorder, wire, n, duration, w, clock,
                      flexarm::can::to_string(transport.can.profile));
    if (code) return fail(code, err);
    if (!quiet) std::fprintf(stderr, "plant: 100 %% (%lld ticks in %.2f s, %.1fx real time, over CAN)\n", n, w, duration / w);
    return 0;
  }

  // Wait for the firmware (its run info or heartbeats).
  const std::int64_t t_boot = flexarm::monotonic_ns();
  while (!rx.firmware_alive) {
    if (g_signal) return fail(3, "interrupted before the firmware appeared");
    if (flexarm::monotonic_ns() - t_boot > static_cast<std::int64_t>(timeout_s * 1e9))
      return fail(3, "no firmware on the bus within " + std::to_string(timeout_s) + " s");
    if (bus.wait_and_handle(20000) < 0) return fail(4, "LCM transport error");
  }

  const bool realtime = clock == "realtime";
  const long long n_ticks = std::llround(duration * cfg.scenario.rate_hz);
  const std::int64_t period_ns = static_cast<std::int64_t>(1e9 / cfg.scenario.rate_hz + 0.5);
  const std::int64_t timeout_ns = static_cast<std::int64_t>(timeout_s * 1e9);
  flexarm::SensorSample sample;
  flexarm::sensor_sample_t m_sample;
  flexarm::plant_truth_t m_truth;
  std::int64_t samples_sent = 0, stale_ticks = 0, max_cmd_age = 0;
  const std::int64_t t_start = flexarm::monotonic_ns() + period_ns;
  const auto wall0 = std::chrono::steady_clock::now();
  long long next_report = n_ticks / 10;
  int exit_code = 0;
  std::string exit_msg;
  std::int64_t last_cmd_ns = flexarm::monotonic_ns();
  // Lockstep round trip per tick: sample published -> command k received (includes the
  // firmware's cycle). Preallocated: the loop does not allocate.
  std::vector<double> rtt_us;
  rtt_us.reserve(static_cast<size_t>(n_ticks));
  for (long long k = 0; k < n_ticks && exit_code == 0; ++k) {
    if (g_signal) {
      exit_code = 3;
      exit_msg = "interrupted at tick " + std::to_string(k);
      break;
    }
    if (realtime) sleep_until(t_start + k * period_ns);
    const double t = cfg.scenario.tick_time(k);
    flexarm::to_truth_message(plant, state, k, t, m_truth);
    log.write(flexarm::kChannelTruth, m_truth, flexarm::wall_time_us());  // truth goes to the log only
    sensors.measure(plant, state, k, t, sample);
    flexarm::to_lcm(sample, m_sample);
    const std::int64_t t_pub = flexarm::monotonic_ns();
    if (!bus.publish(flexarm::kChannelSample, m_sample)) {
      exit_code = 4;
      exit_msg = "publish failed";
      break;
    }
    log.write_raw(flexarm::kChannelSample, bus.last_encoded(), static_cast<std::uint32_t>(m_sample.getEncodedSize()),
                  flexarm::wall_time_us());
    ++samples_sent;

    flexarm::PlantInput in;
    if (!realtime) {
      while (rx.latest_tick < k) {  // command k holds over [t_k, t_k+1)
        const std::int64_t waited = flexarm::monotonic_ns() - last_cmd_ns;
        if (waited > timeout_ns || g_signal) {
          exit_code = 3;
          exit_msg = "no command for tick " + std::to_string(k) + " within " + std::to_string(timeout_s) +
                     " s: firmware lost";
          break;
        }
        if (bus.wait_and_handle((timeout_ns - waited) / 1000 + 1) < 0) {
          exit_code = 4;
          exit_msg = "LCM transport error";
          break;
        }
      }
      if (exit_code) break;
      last_cmd_ns = flexarm::monotonic_ns();
      rtt_us.push_back(static_cast<double>(last_cmd_ns - t_pub) * 1e-3);
      in = flexarm::to_plant_input(rx.latest);
    } else {
      sleep_until(t_start + k * period_ns + period_ns - period_ns / 10);  // commands arrive within the tick
      if (bus.drain() < 0) {
        exit_code = 4;
        exit_msg = "LCM transport error";
        break;
      }
      const std::int64_t age = rx.latest_tick < 0 ? k + 1 : k - rx.latest_tick;
      if (age > 0) ++stale_ticks;
      if (age > max_cmd_age) max_cmd_age = age;
      if (rx.latest_tick >= 0 && age * period_ns <= timeout_ns) {
        in = flexarm::to_plant_input(rx.latest);
      } else {
        in = flexarm::to_plant_input(flexarm::safe_command(k, cfg.scenario.rate_hz, rx.latest.uj_N));
        if (age * period_ns > timeout_ns) {
          exit_code = 3;
          exit_msg = "no command for " + std::to_string(timeout_s) + " s: firmware lost";
          break;
        }
      }
    }
    plant.step(state, in, k);
    if (!state.q.allFinite()) {
      exit_code = 2;
      exit_msg = "plant state became non-finite at tick " + std::to_string(k);
    }
    if (k % 100 == 0) log.flush();  // a killed run leaves a readable log
    if (!quiet && k == next_report) {
      std::fprintf(stderr, "plant: %3lld %% (t = %.1f s)\n", 100 * k / n_ticks, t);
      next_report += n_ticks / 10;
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  // Tell the firmware to stop; collect its last telemetry.
  flexarm::run_control_t stop{};
  stop.seq = 1;
  stop.command = flexarm::run_control_t::CMD_STOP;
  stop.tick = n_ticks;
  rx.firmware_alive = false;
  bus.publish(flexarm::kChannelRunControl, stop);
  // Collect the firmware's last telemetry and timing batches (and our own STOP on the way back).
  for (const std::int64_t until = flexarm::monotonic_ns() + 100000000; flexarm::monotonic_ns() < until;)
    if (bus.wait_and_handle((until - flexarm::monotonic_ns()) / 1000 + 1) < 0) break;
  log.close();
  std::sort(rtt_us.begin(), rtt_us.end());
  auto pct = [&](double p) {
    return rtt_us.empty() ? 0.0 : rtt_us[std::min(rtt_us.size() - 1, static_cast<size_t>(p * static_cast<double>(rtt_us.size())))];
  };
  if (!stats_path.empty()) {
    if (FILE* f = std::fopen(stats_path.c_str(), "w")) {
      std::fprintf(f, "{\"rtt_us_p50\": %.3f, \"rtt_us_p99\": %.3f, \"rtt_us_p999\": %.3f, \"rtt_us_max\": %.3f, ",
                   pct(0.5), pct(0.99), pct(0.999), rtt_us.empty() ? 0.0 : rtt_us.back());
      std::fprintf(f,
                   "\"ticks\": %lld, \"samples_sent\": %" PRId64 ", \"commands_received\": %" PRId64
                   ", \"commands_rejected\": %" PRId64 ", \"stale_ticks\": %" PRId64 ", \"max_command_age_ticks\": %" PRId64
                   ", \"wall_s\": %.6f, \"realtime_factor\": %.3f, \"clock\": \"%s\"}\n",
                   n_ticks, samples_sent, rx.received, rx.rejected, stale_ticks, max_cmd_age, wall, duration / wall,
                   clock.c_str());
      std::fclose(f);
    }
  }
  if (exit_code) return fail(exit_code, exit_msg);
  if (!quiet) std::fprintf(stderr, "plant: 100 %% (%lld ticks in %.2f s, %.1fx real time)\n", n_ticks, wall, duration / wall);
  return 0;
}
