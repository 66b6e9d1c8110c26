#pragma once
// JSON files of a process's statistics (nlohmann::json): written at shutdown only, never in
// the loop. The file appears whole or not at all (written beside it, then renamed).

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "platform/rate_group.hpp"

namespace flexarm {

// False with err set if the file cannot be written completely.
bool write_json_file(const std::string& path, const nlohmann::json& value, std::string& err);

// The rate group's histograms: exec_us_p50/p99/p999 and wake_latency_us_p50/p99/p999 (bin
// edges, whole microseconds) and wake_latency_us_max.
nlohmann::json histogram_json(const RateGroupStats& s);

// A stats struct's counters, each under its key (the struct's visit_fields(f), which calls
// f(key, value) once per counter: the struct is the schema). add_fields merges into out
// (a key already there is replaced); fields_json is a new object.
template <class Stats>
void add_fields(nlohmann::json& out, const Stats& s) {
  s.visit_fields([&out](const char* key, const auto& value) { out[key] = value; });
}
template <class Stats>
nlohmann::json fields_json(const Stats& s) {
  nlohmann::json j = nlohmann::json::object();
  add_fields(j, s);
  return j;
}

// Percentile p50/p99/p999 and max of a sorted sample set, under `prefix` (e.g. "rtt_us_").
void add_percentiles(nlohmann::json& out, const char* prefix, const double* sorted, std::size_t n);

}  // namespace flexarm
