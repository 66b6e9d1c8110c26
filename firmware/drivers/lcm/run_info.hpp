#pragma once
// The run info each process puts first into the run (lcm_types/run_info_t.lcm): one builder,
// one hash format, for the firmware, the SIL plant and the in-process harness. Init time only.

#include <cstdint>
#include <string>

#include <flexarm/run_info_t.hpp>

namespace flexarm {

// 16 lower-case hex digits: the format of every hash in run info and reports.
std::string hex16(std::uint64_t v);

// "<program> <flexarm version>, lcm <major.minor.micro>": tool_versions of a C++ process.
std::string tool_versions_of(const char* program);

// gain_hash: hex16 of the AVSC design of the controller this process runs and avsc_gain its
// gain (config/gain_table.hpp gain_bits_text), both "" for a process without a controller (the plant).
run_info_t make_run_info(const std::string& role, const std::string& config_toml, const std::string& gain_hash,
                         const std::string& avsc_gain, const std::string& git_commit,
                         const std::string& tool_versions);

}  // namespace flexarm
