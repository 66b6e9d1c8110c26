// Fuzz harness: the command lines of the two SIL processes, parsed by their real parsers:
// parse_firmware_args (flexarm_firmware, fsw/firmware_app.cpp) and parse_plant_sil_args
// (flexarm_plant_sil, plant_sil/sil_args.cpp), both on platform/command_line's CommandLine.
// Input: byte 0 selects the program (bit 0: the plant), the rest are the arguments after
// argv[0], separated by NUL bytes (tests/fuzz/make_corpus.py writes real runs' command lines so).
// Properties: the result is "go on" (-1), 0 (--help) or 2 (an error, usage printed), and when
// the parser says go on, every value is one the option allows; with --help first, the parser
// stops at once with 0. Accepted: the program would go on and run.

#include <cmath>
#include <string>
#include <vector>

#include "fsw/firmware_app.hpp"
#include "fuzz_target.hpp"
#include "sil_args.hpp"

namespace flexarm::fuzz {
namespace {

bool one_of(const std::string& v, std::initializer_list<const char*> allowed) {
  for (const char* a : allowed)
    if (v == a) return true;
  return false;
}

bool positive_or_unset(double v) { return v == -1.0 || (std::isfinite(v) && v > 0.0 && v <= 1e6); }

int run_firmware_parser(int argc, char** argv) {
  FirmwareArgs a;
  const int code = parse_firmware_args(argc, argv, a);
  if (code == -1) {
    FUZZ_CHECK(one_of(a.clock, {"lockstep", "realtime"}));
    FUZZ_CHECK(one_of(a.transport, {"", "lcm", "can"}));
    FUZZ_CHECK(one_of(a.controller, {"", "ntsmc", "smc"}));
    FUZZ_CHECK(one_of(a.switching, {"", "fuzzy", "sat", "sgn"}));
    FUZZ_CHECK(one_of(a.avsc, {"", "on", "off"}));
    FUZZ_CHECK(positive_or_unset(a.peer_timeout_s));
    FUZZ_CHECK(a.cpu >= -1 && a.cpu <= 1023);
    // The load hook becomes a number of nanoseconds: finite and bounded.
    FUZZ_CHECK(a.inject_every >= 0 && std::isfinite(a.inject_load_us) && a.inject_load_us >= 0.0 &&
               a.inject_load_us <= 1e6);
  }
  return code;
}

int run_plant_parser(int argc, char** argv) {
  PlantSilArgs a;
  const int code = parse_plant_sil_args(argc, argv, a);
  if (code == -1) {
    FUZZ_CHECK(!a.log.empty() || a.check_config);  // --check-config validates and writes nothing
    FUZZ_CHECK(one_of(a.clock, {"lockstep", "realtime"}));
    FUZZ_CHECK(one_of(a.transport, {"", "lcm", "can"}));
    FUZZ_CHECK(std::isfinite(a.duration_s) && a.duration_s > 0.0 && a.duration_s <= 1e6);
    FUZZ_CHECK(positive_or_unset(a.peer_timeout_s));
    FUZZ_CHECK(a.cpu >= -1 && a.cpu <= 1023);
    FUZZ_CHECK(a.progress_fd >= -1 && a.progress_fd <= (1 << 20));  // -1: no pipe, lines on stderr
  }
  return code;
}

}  // namespace

bool fuzz_one(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return false;
  const bool plant = (data[0] & 1u) != 0;
  // argv as main() gets it: argv[0], the NUL-separated arguments, a terminating null pointer.
  std::vector<std::string> args{plant ? "flexarm_plant_sil" : "flexarm_firmware"};
  if (size > 1) {
    std::string cur;
    for (std::size_t i = 1; i < size; ++i) {
      if (data[i] == 0) {
        args.push_back(cur);
        cur.clear();
      } else {
        cur.push_back(static_cast<char>(data[i]));
      }
    }
    args.push_back(cur);
  }
  std::vector<char*> argv;
  for (auto& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  const int argc = static_cast<int>(args.size());
  const int code = plant ? run_plant_parser(argc, argv.data()) : run_firmware_parser(argc, argv.data());
  FUZZ_CHECK(code == -1 || code == 0 || code == 2);
  if (argc > 1 && (args[1] == "--help" || args[1] == "-h")) FUZZ_CHECK(code == 0);
  return code == -1;
}

}  // namespace flexarm::fuzz
