// flexarm_can_probe: the C++ side of the CAN interop tests (tests/py/test_can_*.py). Not a gtest.
//
//   send    --profile fd|classic --ticks N [--group G] [--port P] [--gap-us U] [--pace]
//           RUN_CONTROL START, one heartbeat per node, then per tick k: SYNC k, the node frames of
//           a sample and the command frames of a command, then RUN_CONTROL STOP. Prints one JSON
//           line per tick with the exact values sent (%.17g), then {"sent": ...}.
//   recv    --profile fd|classic [--ticks N] [--timeout-ms T] [--group G] [--port P] [--stdin]
//           Prints READY once on the bus, then a JSON line per assembled sample and command, and at
//           the end (STOP, N samples, or T ms without a datagram) {"counters": ...}. With --stdin
//           the frames come from stdin instead of a bus, one per line: "ID FD HEX" (the id in
//           decimal or 0x hex, FD 0 or 1, the data as hex; e.g. a run's FLEXARM_CAN frames), the
//           end of input ending it; the samples go through the same assemblers.
//   encode  --id X [--ext] [--fd] [--brs] [--esi] [--data HEX] [--timestamp T] [--channel C]
//           Prints the python-can datagram of a frame as hex.
//   decode  Reads hex datagrams, one per line, from stdin; prints one JSON verdict per line.
//   pack    --profile fd|classic [--ticks N]
//           No bus: per tick k, one JSON line with the sample and command of send and the frames
//           pack_sample and pack_command make of them (id, fd, data as hex), in order.
//   budget  --profile fd|classic [--nominal BPS] [--data BPS] [--rate HZ]
//           Prints the per-frame bit and time budget and the bus load (markdown).

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <iostream>
#include <string>
#include <vector>

#include "drivers/can/bus_timing.hpp"
#include "drivers/can/can_messages.hpp"
#include "drivers/can/udp_multicast_bus.hpp"

namespace {

using namespace flexarm;
using namespace flexarm::can;

struct Args {
  std::vector<std::string> v;
  bool has(const char* name) const {
    for (const auto& a : v)
      if (a == name) return true;
    return false;
  }
  std::string get(const char* name, const char* def) const {
    for (std::size_t i = 0; i + 1 < v.size(); ++i)
      if (v[i] == name) return v[i + 1];
    return def;
  }
  long long num(const char* name, long long def) const {
    const std::string s = get(name, "");
    return s.empty() ? def : std::strtoll(s.c_str(), nullptr, 0);
  }
};

[[noreturn]] void die(const std::string& msg, int code = 2) {
  std::fprintf(stderr, "flexarm_can_probe: %s\n", msg.c_str());
  std::exit(code);
}

Profile profile_of(const Args& a) {
  Profile p;
  if (!parse_profile(a.get("--profile", "fd").c_str(), p)) die("--profile must be fd or classic");
  return p;
}

UdpMulticastConfig bus_config(const Args& a) {
  UdpMulticastConfig c;
  c.group = a.get("--group", kDefaultGroup);
  c.port = static_cast<std::uint16_t>(a.num("--port", kDefaultPort));
  return c;
}

// Deterministic values of realistic magnitude (the paper scenario's ranges).
SensorSample sample_at(std::int64_t k) {
  const double t = static_cast<double>(k);
  SensorSample s;
  s.tick = k;
  s.base_pose[0] = 1.5 + 1e-3 * std::sin(0.01 * t);
  s.base_pose[1] = -1.7e-3 * std::cos(0.007 * t);
  s.base_pose[2] = -0.18 * std::sin(0.003 * t);
  s.base_rate[0] = 1.9e-3 * std::cos(0.01 * t);
  s.base_rate[1] = -2.9e-3 * std::sin(0.013 * t);
  s.base_rate[2] = 0.12 * std::cos(0.005 * t);
  s.joint_angle[0] = 2.9 + 0.1 * std::sin(0.01 * t);
  s.joint_angle[1] = -1.4 + 0.25 * std::cos(0.01 * t);
  s.joint_angle[2] = -1.4 - 0.25 * std::sin(0.01 * t);
  s.joint_rate[0] = 0.17 * std::cos(0.01 * t);
  s.joint_rate[1] = -0.5 * std::sin(0.02 * t);
  s.joint_rate[2] = 0.45 * std::cos(0.03 * t);
  s.modal_coord[0] = 3.8e-5 * std::sin(0.4 * t);
  s.modal_coord[1] = -8.2e-7 * std::cos(1.5 * t);
  s.modal_rate[0] = 7e-4 * std::cos(0.4 * t);
  s.modal_rate[1] = 7e-5 * std::sin(1.5 * t);
  s.grip_force_N = 10.0 + 0.03 * std::sin(0.05 * t);
  s.hook_pos_m = 0.9995 + 5e-4 * std::cos(0.01 * t);
  s.hook_rate_mps = -0.07 * std::sin(0.01 * t);
  return s;
}

ActuatorCommand command_at(std::int64_t k) {
  const double t = static_cast<double>(k);
  ActuatorCommand c;
  c.tick = k;
  c.tau_Nm[0] = 80 * std::sin(0.01 * t);
  c.tau_Nm[1] = 284.6 * std::cos(0.01 * t);
  c.tau_Nm[2] = -25 + 200 * std::sin(0.02 * t);
  c.fm_N[0] = 6.0 * std::cos(0.03 * t);
  c.fm_N[1] = -0.26 * std::sin(0.07 * t);
  c.uj_N = 12.6 - 2.5 * std::cos(0.01 * t);
  c.mode = k % 7 == 3 ? ActuatorMode::kSafe : ActuatorMode::kNormal;
  return c;
}

void print_sample(const char* key, const SensorSample& s) {
  std::printf(
      "\"%s\": {\"tick\": %lld, \"t_s\": %.17g, \"base_pose\": [%.17g, %.17g, %.17g], \"base_rate\": [%.17g, %.17g, "
      "%.17g], \"joint_angle\": [%.17g, %.17g, %.17g], \"joint_rate\": [%.17g, %.17g, %.17g], \"modal_coord\": "
      "[%.17g, %.17g], \"modal_rate\": [%.17g, %.17g], \"grip_force_N\": %.17g, \"hook_pos_m\": %.17g, "
      "\"hook_rate_mps\": %.17g}",
      key, static_cast<long long>(s.tick), s.t_s, s.base_pose[0], s.base_pose[1], s.base_pose[2], s.base_rate[0],
      s.base_rate[1], s.base_rate[2], s.joint_angle[0], s.joint_angle[1], s.joint_angle[2], s.joint_rate[0],
      s.joint_rate[1], s.joint_rate[2], s.modal_coord[0], s.modal_coord[1], s.modal_rate[0], s.modal_rate[1],
      s.grip_force_N, s.hook_pos_m, s.hook_rate_mps);
}

void print_command(const char* key, const ActuatorCommand& c) {
  std::printf(
      "\"%s\": {\"tick\": %lld, \"t_s\": %.17g, \"tau_Nm\": [%.17g, %.17g, %.17g], \"fm_N\": [%.17g, %.17g], "
      "\"uj_N\": %.17g, \"mode\": %d}",
      key, static_cast<long long>(c.tick), c.t_s, c.tau_Nm[0], c.tau_Nm[1], c.tau_Nm[2], c.fm_N[0], c.fm_N[1], c.uj_N,
      static_cast<int>(c.mode));
}

void print_frames(const CanFrame* frames, std::size_t n) {
  std::printf("\"frames\": [");
  for (std::size_t i = 0; i < n; ++i) {
    std::printf("%s{\"id\": %u, \"fd\": %s, \"data\": \"", i ? ", " : "", frames[i].id,
                frames[i].fd ? "true" : "false");
    for (std::size_t b = 0; b < frames[i].len; ++b) std::printf("%02x", frames[i].data[b]);
    std::printf("\"}");
  }
  std::printf("]");
}

void sleep_us(long long us) {
  if (us <= 0) return;
  timespec ts{static_cast<time_t>(us / 1000000), static_cast<long>((us % 1000000) * 1000)};
  nanosleep(&ts, nullptr);
}

int cmd_send(const Args& a) {
  const Profile p = profile_of(a);
  const long long ticks = a.num("--ticks", 10);
  UdpMulticastConfig cfg = bus_config(a);
  cfg.pace = a.has("--pace");
  cfg.rates = rates_of(profile_spec(p));
  UdpMulticastCanBus bus;
  std::string err;
  if (!bus.open(cfg, err)) die(err, 4);
  const double rate = static_cast<double>(profile_spec(p).tick_rate_hz);
  const long long gap_us = a.num("--gap-us", 1000);
  E2eTx tx(p);
  std::uint64_t sent = 0;
  auto send = [&](const CanFrame& f) {
    if (!bus.send(f)) die(bus.last_error(), 4);
    ++sent;
  };
  CanFrame f;
  if (!pack_run_control(p, RunCommand::kStart, 0, tx, f)) die("pack_run_control");
  send(f);
  for (Node n : {Node::kFc, Node::kJd1, Node::kJd2, Node::kJd3, Node::kBase, Node::kSgu, Node::kPiezo, Node::kGrip}) {
    if (!pack_heartbeat(p, n, NmtState::kOperational, 0, tx, f)) die("pack_heartbeat");
    send(f);
  }
  for (long long k = 0; k < ticks; ++k) {
    SensorSample s = sample_at(k);
    s.t_s = static_cast<double>(k) / rate;
    ActuatorCommand c = command_at(k);
    c.t_s = s.t_s;
    CanFrame frames[kMaxSampleFrames + kMaxCommandFrames];
    if (!pack_sync(p, k, tx, f)) die("pack_sync");
    send(f);
    const std::size_t ns = pack_sample(p, s, tx, frames, kMaxSampleFrames);
    const std::size_t nc = pack_command(p, c, tx, frames + ns, kMaxCommandFrames);
    if (ns == 0 || nc == 0) die("pack_sample / pack_command");
    for (std::size_t i = 0; i < ns + nc; ++i) send(frames[i]);
    std::printf("{\"tick\": %lld, ", k);
    print_sample("sample", s);
    std::printf(", ");
    print_command("command", c);
    std::printf("}\n");
    std::fflush(stdout);
    sleep_us(gap_us);
  }
  if (!pack_run_control(p, RunCommand::kStop, ticks > 0 ? ticks - 1 : 0, tx, f)) die("pack_run_control");
  send(f);
  std::printf("{\"sent\": %llu, \"send_errors\": %llu}\n", static_cast<unsigned long long>(sent),
              static_cast<unsigned long long>(bus.stats().send_errors));
  return 0;
}

int cmd_pack(const Args& a) {
  const Profile p = profile_of(a);
  const long long ticks = a.num("--ticks", 10);
  E2eTx tx(p);
  for (long long k = 0; k < ticks; ++k) {
    const SensorSample s = sample_at(k);
    const ActuatorCommand c = command_at(k);
    CanFrame frames[kMaxSampleFrames + kMaxCommandFrames];
    const std::size_t ns = pack_sample(p, s, tx, frames, kMaxSampleFrames);
    const std::size_t nc = pack_command(p, c, tx, frames + ns, kMaxCommandFrames);
    if (ns == 0 || nc == 0) die("pack_sample / pack_command");
    std::printf("{\"tick\": %lld, ", k);
    print_sample("sample", s);
    std::printf(", ");
    print_command("command", c);
    std::printf(", ");
    print_frames(frames, ns + nc);
    std::printf("}\n");
  }
  return 0;
}

void print_e2e(const char* key, const E2eCounters& c) {
  std::printf("\"%s\": {", key);
  for (int v = 0; v < kE2eVerdictCount; ++v)
    std::printf("%s\"%s\": %llu", v ? ", " : "", to_string(static_cast<E2eVerdict>(v)),
                static_cast<unsigned long long>(c.by_verdict[v]));
  std::printf("}");
}

E2eCounters sum_receivers(const SampleAssembler& s, const CommandAssembler& c) {
  E2eCounters t;
  for (std::size_t i = 0; i < s.frame_count(); ++i)
    for (int v = 0; v < kE2eVerdictCount; ++v) t.by_verdict[v] += s.receiver(i).counters().by_verdict[v];
  for (std::size_t i = 0; i < c.frame_count(); ++i)
    for (int v = 0; v < kE2eVerdictCount; ++v) t.by_verdict[v] += c.receiver(i).counters().by_verdict[v];
  return t;
}

bool parse_hex(const std::string& s, std::vector<std::uint8_t>& out);

// One frame of a "ID FD HEX" line (cmd_recv --stdin); false at the end of input.
bool read_frame_line(CanFrame& f) {
  std::string id, fd, hex;
  if (!(std::cin >> id >> fd >> hex)) return false;
  std::vector<std::uint8_t> data;
  if (!parse_hex(hex, data) || data.size() > 64 || (fd != "0" && fd != "1")) die("--stdin: bad line: " + id);
  f = CanFrame{};
  f.id = static_cast<std::uint32_t>(std::strtoul(id.c_str(), nullptr, 0));
  f.fd = fd == "1";
  f.brs = f.fd;
  f.len = static_cast<std::uint8_t>(data.size());
  std::memcpy(f.data, data.data(), data.size());
  return true;
}

int cmd_recv(const Args& a) {
  const Profile p = profile_of(a);
  const long long want = a.num("--ticks", 0);
  const long long timeout_ms = a.num("--timeout-ms", 3000);
  const bool from_stdin = a.has("--stdin");
  UdpMulticastCanBus bus;
  std::string err;
  if (!from_stdin && !bus.open(bus_config(a), err)) die(err, 4);
  const double rate = static_cast<double>(profile_spec(p).tick_rate_hz);
  SampleAssembler samples(p, rate);
  CommandAssembler commands(p, rate);
  E2eRx control(p);  // SYNC, heartbeats, run control
  std::printf("READY\n");
  std::fflush(stdout);
  long long n_samples = 0, n_commands = 0, heartbeats = 0, syncs = 0, other = 0;
  bool stop = false;
  std::int64_t tick = -1;
  CanFrame f;
  while (!stop) {
    const RecvStatus st = from_stdin ? (read_frame_line(f) ? RecvStatus::kFrame : RecvStatus::kTimeout)
                                     : bus.recv(f, timeout_ms * 1000);
    if (st == RecvStatus::kTimeout) break;
    if (st == RecvStatus::kError) die(bus.last_error(), 4);
    std::int64_t t;
    Node node;
    NmtState nmt;
    std::uint8_t status;
    RunCommand rc;
    if (unpack_sync(p, f, t)) {
      if (control.check(f, t) == E2eVerdict::kOk) {
        ++syncs;
        tick = t;
        samples.begin_tick(t);
        commands.begin_tick(t);
      }
      continue;
    }
    if (unpack_heartbeat(p, f, node, nmt, status)) {
      if (control.check(f, tick < 0 ? 0 : tick) == E2eVerdict::kOk) ++heartbeats;
      continue;
    }
    if (unpack_run_control(p, f, rc, t)) {
      if (control.check(f, tick < 0 ? 0 : tick) == E2eVerdict::kOk) {
        std::printf("{\"run_control\": \"%s\", \"tick\": %lld}\n", rc == RunCommand::kStart ? "start" : "stop",
                    static_cast<long long>(t));
        if (rc == RunCommand::kStop) stop = true;
      }
      continue;
    }
    const bool was_s = samples.complete(), was_c = commands.complete();
    const RxResult rs = samples.accept(f);
    const RxResult rcmd = rs == RxResult::kNotMine ? commands.accept(f) : RxResult::kNotMine;
    if (rs == RxResult::kNotMine && rcmd == RxResult::kNotMine) ++other;
    if (!was_s && samples.complete()) {
      std::printf("{");
      print_sample("sample", samples.sample());
      std::printf("}\n");
      ++n_samples;
    }
    if (!was_c && commands.complete()) {
      std::printf("{");
      print_command("command", commands.command());
      std::printf("}\n");
      ++n_commands;
    }
    std::fflush(stdout);
    if (want > 0 && n_samples >= want && n_commands >= want) break;
  }
  const UdpMulticastCounters& c = bus.counters();
  std::printf("{\"counters\": {\"datagrams\": %llu, \"frames\": %llu, \"rejected\": %llu, \"by_reason\": {",
              static_cast<unsigned long long>(c.datagrams), static_cast<unsigned long long>(bus.stats().frames_received),
              static_cast<unsigned long long>(bus.stats().rejected));
  bool first = true;
  for (int e = 1; e < kDatagramErrorCount; ++e) {
    if (c.by_error[e] == 0) continue;
    std::printf("%s\"%s\": %llu", first ? "" : ", ", to_string(static_cast<DatagramError>(e)),
                static_cast<unsigned long long>(c.by_error[e]));
    first = false;
  }
  std::printf("}, \"samples\": %lld, \"commands\": %lld, \"syncs\": %lld, \"heartbeats\": %lld, \"other_frames\": %lld, ",
              n_samples, n_commands, syncs, heartbeats, other);
  print_e2e("e2e_node_frames", sum_receivers(samples, commands));
  std::printf(", ");
  print_e2e("e2e_control_frames", control.totals());
  std::printf(", \"wrong_tick\": %llu, \"no_tick\": %llu}}\n",
              static_cast<unsigned long long>(samples.counters().wrong_tick + commands.counters().wrong_tick),
              static_cast<unsigned long long>(samples.counters().no_tick + commands.counters().no_tick));
  return 0;
}

bool parse_hex(const std::string& s, std::vector<std::uint8_t>& out) {
  out.clear();
  if (s.size() % 2 != 0) return false;
  for (std::size_t i = 0; i < s.size(); i += 2) {
    char* end = nullptr;
    const std::string byte = s.substr(i, 2);
    const long v = std::strtol(byte.c_str(), &end, 16);
    if (end == nullptr || *end != '\0') return false;
    out.push_back(static_cast<std::uint8_t>(v));
  }
  return true;
}

int cmd_encode(const Args& a) {
  CanFrame f;
  f.id = static_cast<std::uint32_t>(a.num("--id", 0));
  f.extended = a.has("--ext");
  f.fd = a.has("--fd");
  f.brs = a.has("--brs");
  f.esi = a.has("--esi");
  std::vector<std::uint8_t> data;
  if (!parse_hex(a.get("--data", ""), data) || data.size() > 64) die("--data: hex, at most 64 bytes");
  f.len = static_cast<std::uint8_t>(data.size());
  std::memcpy(f.data, data.data(), data.size());
  const std::string channel = a.get("--channel", "");
  std::uint8_t out[kMaxEncodedFrameSize];
  const std::size_t n =
      encode_datagram(f, std::strtod(a.get("--timestamp", "0").c_str(), nullptr), channel.empty() ? nullptr : channel.c_str(),
                      out, sizeof out);
  if (n == 0) die("frame not encodable", 1);
  for (std::size_t i = 0; i < n; ++i) std::printf("%02x", out[i]);
  std::printf("\n");
  return 0;
}

int cmd_decode() {
  std::string line;
  std::vector<std::uint8_t> b;
  while (std::getline(std::cin, line)) {
    if (!parse_hex(line, b)) {
      std::printf("{\"error\": \"bad hex\"}\n");
      continue;
    }
    CanFrame f;
    const DatagramError e = decode_datagram(b.data(), b.size(), f);
    if (e != DatagramError::kNone) {
      std::printf("{\"error\": \"%s\"}\n", to_string(e));
      continue;
    }
    std::printf("{\"error\": \"none\", \"id\": %u, \"extended\": %s, \"fd\": %s, \"brs\": %s, \"esi\": %s, \"data\": \"",
                f.id, f.extended ? "true" : "false", f.fd ? "true" : "false", f.brs ? "true" : "false",
                f.esi ? "true" : "false");
    for (int i = 0; i < f.len; ++i) std::printf("%02x", f.data[i]);
    std::printf("\"}\n");
  }
  return 0;
}

int cmd_budget(const Args& a) {
  const Profile p = profile_of(a);
  const ProfileSpec& spec = profile_spec(p);
  BitRates r = rates_of(spec);
  r.nominal_bps = static_cast<std::uint32_t>(a.num("--nominal", r.nominal_bps));
  r.data_bps = static_cast<std::uint32_t>(a.num("--data", r.data_bps));
  const double rate = static_cast<double>(a.num("--rate", spec.tick_rate_hz));
  std::printf("| id | frame | bytes | format | every | bits (no stuffing) | bits worst case | time worst case [us] |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (std::size_t i = 0; i < spec.frame_count; ++i) {
    const FrameSpec& f = spec.frames[i];
    const FrameFormat ff = format_of(f);
    const FrameBits b0 = frame_bits(ff, Stuffing::kNone);
    const FrameBits bw = frame_bits(ff, Stuffing::kWorstCase);
    char every[32];
    if (f.period_ticks == 0) {
      std::snprintf(every, sizeof every, "event");
    } else if (f.period_ticks == 1) {
      std::snprintf(every, sizeof every, "tick");
    } else {
      std::snprintf(every, sizeof every, "%u ticks", f.period_ticks);
    }
    std::printf("| 0x%03X | %s | %u | %s | %s | %u + %u | %u + %u | %.3f |\n", f.id, f.name, f.length,
                f.fd ? (f.brs ? "FD+BRS" : "FD") : "classical", every, b0.nominal, b0.data, bw.nominal, bw.data,
                1e6 * frame_time_s(ff, r, Stuffing::kWorstCase));
  }
  const BusLoad w = profile_bus_load(spec, Stuffing::kWorstCase, &r, rate);
  const BusLoad n = profile_bus_load(spec, Stuffing::kNone, &r, rate);
  std::printf("\nprofile %s at %.0f Hz, nominal %u bit/s, data %u bit/s: worst tick %.1f %% (%u frames, %.2f us of "
              "%.0f us; event frames counted once per tick), mean %.1f %%; without stuffing worst tick %.1f %%\n",
              spec.name, rate, r.nominal_bps, r.data_bps, 100 * w.worst_tick_load, w.worst_tick_frames,
              1e6 * w.worst_tick_busy_s, 1e6 * w.tick_s, 100 * w.mean_load, 100 * n.worst_tick_load);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0) {
    std::printf("usage: flexarm_can_probe send|recv|encode|decode|pack|budget [options] (see the source header)\n");
    return argc < 2 ? 2 : 0;
  }
  Args a;
  for (int i = 2; i < argc; ++i) a.v.emplace_back(argv[i]);
  const std::string cmd = argv[1];
  if (cmd == "send") return cmd_send(a);
  if (cmd == "recv") return cmd_recv(a);
  if (cmd == "encode") return cmd_encode(a);
  if (cmd == "decode") return cmd_decode();
  if (cmd == "pack") return cmd_pack(a);
  if (cmd == "budget") return cmd_budget(a);
  die("unknown subcommand " + cmd);
}
