#include "platform/json_file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace flexarm {

bool write_json_file(const std::string& path, const nlohmann::json& value, std::string& err) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "w");
  if (f == nullptr) {
    err = path + ": " + std::strerror(errno);
    return false;
  }
  const std::string text = value.dump() + "\n";
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const bool closed = std::fclose(f) == 0;
  if (!written || !closed || std::rename(tmp.c_str(), path.c_str()) != 0) {
    err = path + ": write failed (" + std::strerror(errno) + ")";
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

nlohmann::json histogram_json(const RateGroupStats& s) {
  auto edge = [](double us) { return static_cast<std::int64_t>(us); };  // bin edges are whole us
  return {{"exec_us_p50", edge(s.exec_us.percentile(0.5))},
          {"exec_us_p99", edge(s.exec_us.percentile(0.99))},
          {"exec_us_p999", edge(s.exec_us.percentile(0.999))},
          {"wake_latency_us_p50", edge(s.wake_latency_us.percentile(0.5))},
          {"wake_latency_us_p99", edge(s.wake_latency_us.percentile(0.99))},
          {"wake_latency_us_p999", edge(s.wake_latency_us.percentile(0.999))},
          {"wake_latency_us_max", s.wake_latency_us.max()}};
}

void add_percentiles(nlohmann::json& out, const char* prefix, const double* sorted, std::size_t n) {
  auto at = [&](double p) {
    if (n == 0) return 0.0;
    const std::size_t i = static_cast<std::size_t>(p * static_cast<double>(n));
    return sorted[i < n ? i : n - 1];
  };
  const std::string pre(prefix);
  out[pre + "p50"] = at(0.5);
  out[pre + "p99"] = at(0.99);
  out[pre + "p999"] = at(0.999);
  out[pre + "max"] = n == 0 ? 0.0 : sorted[n - 1];
}

}  // namespace flexarm
