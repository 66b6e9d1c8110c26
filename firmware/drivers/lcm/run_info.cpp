#include "drivers/lcm/run_info.hpp"

#include <lcm/lcm.h>

#include <cinttypes>
#include <cstdio>

namespace flexarm {

std::string hex16(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, v);
  return buf;
}

std::string tool_versions_of(const char* program) {
  return std::string(program) + " " FLEXARM_VERSION ", lcm " + std::to_string(LCM_MAJOR_VERSION) + "." + std::to_string(LCM_MINOR_VERSION) +
         "." + std::to_string(LCM_MICRO_VERSION);
}

run_info_t make_run_info(const std::string& role, const std::string& config_toml, const std::string& gain_hash,
                         const std::string& avsc_gain, const std::string& git_commit,
                         const std::string& tool_versions) {
  run_info_t info{};
  info.config_toml = config_toml;
  info.gain_hash = gain_hash;
  info.avsc_gain = avsc_gain;
  info.git_commit = git_commit;
  info.tool_versions = tool_versions;
  info.role = role;
  return info;
}

}  // namespace flexarm
