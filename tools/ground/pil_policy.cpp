// flexarm_pil_policy: the policy and maneuver records of the Cortex-M7 image
// (core/cycle/cycle_records.hpp) from a run's configuration: its [safety] and its trajectory as
// the flight software reads them (read_safety_config, read_scenario: the one reader each, so the
// image's cycle holds, goes safe, judges plausibility and flies the maneuver as the host's).
// Behind `tools/flexarm pil replay` and `pil run`, which put the records ahead of the samples.
//
//   flexarm_pil_policy CONFIG OUT
//
// CONFIG: a TOML file (the run's configuration text; empty: the defaults). OUT: the records,
// 26 + 178 little-endian 8-byte words. Exit 0, or 2 with the reason (bad arguments, a configuration
// that does not parse or whose [safety] is invalid, a file that cannot be written).

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include "config/safety_config.hpp"
#include "config/scenario_config.hpp"
#include "platform/config_reader.hpp"
#include "core/cycle/cycle_records.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitBadInput = 2;

int fail(const std::string& msg) {
  std::fprintf(stderr, "flexarm_pil_policy: error: %s\n", msg.c_str());
  return kExitBadInput;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace flexarm;
  if (argc == 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0)) {
    std::printf("usage: flexarm_pil_policy CONFIG OUT\n"
                "  Writes OUT: the Cortex-M7 image's policy record (core/cycle/cycle_records.hpp)\n"
                "  of CONFIG's [safety] (a TOML file; empty: the defaults).\n");
    return kExitOk;
  }
  if (argc != 3) return fail("usage: flexarm_pil_policy CONFIG OUT (--help)");
  ConfigErrors errors;
  ConfigDocument doc;
  if (!doc.load_file(argv[1], errors)) return fail(errors.joined());
  SafetyConfig safety;
  read_safety_config(doc.root(), safety, errors);
  ScenarioConfig scenario;
  read_scenario(doc.root(), scenario, errors);
  if (!errors.ok()) return fail(std::string(argv[1]) + ": " + errors.joined());
  cycle_records::Word rec[cycle_records::kPolicyWords];
  cycle_records::encode_policy(safety, rec);
  cycle_records::Word maneuver[cycle_records::kManeuverWords];
  cycle_records::encode_maneuver(scenario.maneuver, maneuver);
  std::FILE* f = std::fopen(argv[2], "wb");
  if (f == nullptr) return fail(std::string(argv[2]) + ": " + std::strerror(errno));
  const bool ok = std::fwrite(rec, sizeof rec, 1, f) == 1 && std::fwrite(maneuver, sizeof maneuver, 1, f) == 1;
  if (std::fclose(f) != 0 || !ok) return fail(std::string(argv[2]) + ": write failed");
  return kExitOk;
}
