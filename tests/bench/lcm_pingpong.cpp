// The ceiling a lockstep pair can reach over LCM: two processes that do nothing but answer each
// other, with the SIL's liblcm, its URL and its message sizes (a sample out, a command back),
// pinned as `tools/flexarm run` pins the plant and the firmware. `tools/flexarm bench` runs the
// pair in a private network namespace and reports lockstep LCM as a ratio of this rate,
// measured in the same minute (README, "Performance").
//
//   flexarm_lcm_pingpong pong [--url URL] [--cpu N]            answers every PING until STOP
//   flexarm_lcm_pingpong ping [--url URL] [--cpu N] [--count N] [--wait-s S]
//       sends a sample-sized PING, waits for the command-sized PONG, COUNT times; prints one
//       JSON line: round_trips, rate_hz, rtt_us_p50, rtt_us_p99, rtt_us_max; then STOP.
// Exit 0, 2 on bad usage, 3 when the peer does not answer within --wait-s.

#include <lcm/lcm.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <flexarm/actuator_cmd_t.hpp>
#include <flexarm/sensor_sample_t.hpp>

namespace {

constexpr const char* kPing = "FLEXARM_BENCH_PING";
constexpr const char* kPong = "FLEXARM_BENCH_PONG";
constexpr const char* kStop = "FLEXARM_BENCH_STOP";

struct Args {
  std::string role, url = "udpm://239.255.76.67:7667?ttl=0";
  int cpu = -1;
  long count = 20000;
  double wait_s = 5.0;
};

int usage(const char* why) {
  std::fprintf(stderr, "flexarm_lcm_pingpong: error: %s\nusage: flexarm_lcm_pingpong ping|pong [--url URL] "
                       "[--cpu N] [--count N] [--wait-s S]\n", why);
  return 2;
}

bool parse(int argc, char** argv, Args& a) {
  if (argc < 2) return false;
  a.role = argv[1];
  if (a.role != "ping" && a.role != "pong") return false;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    char* end = nullptr;
    if (k == "--url") {
      a.url = argv[i + 1];
    } else if (k == "--cpu") {
      a.cpu = static_cast<int>(std::strtol(argv[i + 1], &end, 10));
      if (*end != '\0' || a.cpu < 0) return false;
    } else if (k == "--count") {
      a.count = std::strtol(argv[i + 1], &end, 10);
      if (*end != '\0' || a.count < 1 || a.count > 100000000L) return false;
    } else if (k == "--wait-s") {
      a.wait_s = std::strtod(argv[i + 1], &end);
      if (*end != '\0' || !(a.wait_s > 0.0)) return false;
    } else {
      return false;
    }
  }
  return argc % 2 == 0;
}

void pin(int cpu) {
  if (cpu < 0) return;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof set, &set) != 0) std::perror("flexarm_lcm_pingpong: sched_setaffinity");
}

struct State {
  lcm_t* lcm = nullptr;
  std::vector<std::uint8_t> answer;
  bool got = false, stop = false;
};

void on_ping(const lcm_recv_buf_t*, const char*, void* user) {
  State& s = *static_cast<State*>(user);
  lcm_publish(s.lcm, kPong, s.answer.data(), static_cast<unsigned>(s.answer.size()));
}
void on_pong(const lcm_recv_buf_t*, const char*, void* user) { static_cast<State*>(user)->got = true; }
void on_stop(const lcm_recv_buf_t*, const char*, void* user) { static_cast<State*>(user)->stop = true; }

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (!parse(argc, argv, a)) return usage("bad arguments");
  pin(a.cpu);
  State s;
  s.lcm = lcm_create(a.url.c_str());
  if (s.lcm == nullptr) return usage(("cannot open LCM at " + a.url).c_str());
  const std::size_t sample_bytes = static_cast<std::size_t>(flexarm::sensor_sample_t{}.getEncodedSize());
  const std::size_t command_bytes = static_cast<std::size_t>(flexarm::actuator_cmd_t{}.getEncodedSize());
  const int wait_ms = static_cast<int>(a.wait_s * 1000.0);
  if (a.role == "pong") {
    s.answer.assign(command_bytes, 0x5a);
    lcm_subscribe(s.lcm, kPing, on_ping, &s);
    lcm_subscribe(s.lcm, kStop, on_stop, &s);
    while (!s.stop)
      if (lcm_handle_timeout(s.lcm, wait_ms) <= 0) {
        std::fprintf(stderr, "flexarm_lcm_pingpong: pong: nothing for %.1f s\n", a.wait_s);
        lcm_destroy(s.lcm);
        return 3;
      }
    lcm_destroy(s.lcm);
    return 0;
  }
  const std::vector<std::uint8_t> ping(sample_bytes, 0xa5);
  lcm_subscribe(s.lcm, kPong, on_pong, &s);
  std::vector<double> rtt_us;
  rtt_us.reserve(static_cast<std::size_t>(a.count));
  using clock = std::chrono::steady_clock;
  // The pong may start after us: ping until the first answer, then count.
  for (int tries = 0; !s.got; ++tries) {
    if (tries * 20 > wait_ms) {
      std::fprintf(stderr, "flexarm_lcm_pingpong: ping: no pong answered within %.1f s (the same URL?)\n", a.wait_s);
      lcm_destroy(s.lcm);
      return 3;
    }
    lcm_publish(s.lcm, kPing, ping.data(), static_cast<unsigned>(ping.size()));
    lcm_handle_timeout(s.lcm, 20);
  }
  const auto t0 = clock::now();
  for (long i = 0; i < a.count; ++i) {
    s.got = false;
    const auto t = clock::now();
    lcm_publish(s.lcm, kPing, ping.data(), static_cast<unsigned>(ping.size()));
    while (!s.got)
      if (lcm_handle_timeout(s.lcm, wait_ms) <= 0) {
        std::fprintf(stderr, "flexarm_lcm_pingpong: ping: no pong within %.1f s at round trip %ld\n", a.wait_s, i);
        lcm_destroy(s.lcm);
        return 3;
      }
    rtt_us.push_back(std::chrono::duration<double, std::micro>(clock::now() - t).count());
  }
  const double total_s = std::chrono::duration<double>(clock::now() - t0).count();
  const std::uint8_t stop = 1;
  lcm_publish(s.lcm, kStop, &stop, 1);
  lcm_destroy(s.lcm);
  std::sort(rtt_us.begin(), rtt_us.end());
  auto at = [&](double p) { return rtt_us[static_cast<std::size_t>(p * static_cast<double>(rtt_us.size() - 1))]; };
  std::printf("{\"round_trips\": %ld, \"rate_hz\": %.1f, \"rtt_us_p50\": %.2f, \"rtt_us_p99\": %.2f, "
              "\"rtt_us_max\": %.2f, \"sample_bytes\": %zu, \"command_bytes\": %zu}\n",
              a.count, static_cast<double>(a.count) / total_s, at(0.5), at(0.99), rtt_us.back(), sample_bytes,
              command_bytes);
  return 0;
}
