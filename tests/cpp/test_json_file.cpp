// The stats files' writer: a file appears whole or not at all, and a failure names the path.

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "platform/json_file.hpp"

namespace flexarm {
namespace {

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(JsonFile, WritesTheWholeValueAndLeavesNoTemporary) {
  const std::string dir = ::testing::TempDir();
  const std::string path = dir + "/flexarm_json_file_test.json";
  std::string err;
  ASSERT_TRUE(write_json_file(path, nlohmann::json{{"cycles", 3}, {"max_exec_us", 1.5}}, err)) << err;
  ASSERT_TRUE(write_json_file(path, nlohmann::json{{"cycles", 7}}, err)) << err;  // replaced, not appended
  const nlohmann::json back = nlohmann::json::parse(slurp(path));
  EXPECT_EQ(back, (nlohmann::json{{"cycles", 7}}));
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  std::remove(path.c_str());
}

TEST(JsonFile, AnUnwritablePathIsAnErrorNamingIt) {
  const std::string path = "/nonexistent-flexarm-dir/stats.json";
  std::string err;
  EXPECT_FALSE(write_json_file(path, nlohmann::json::object(), err));
  EXPECT_NE(err.find(path), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(JsonFile, HistogramPercentilesAreWholeMicroseconds) {
  RateGroupStats s;
  for (int i = 0; i < 100; ++i) s.record(10.4 + i * 0.01, 2.2);
  const nlohmann::json h = histogram_json(s);
  EXPECT_TRUE(h["exec_us_p50"].is_number_integer());
  EXPECT_EQ(h["exec_us_p50"].get<std::int64_t>(), 11);  // bin edge above 10.x us
  EXPECT_EQ(h["wake_latency_us_p99"].get<std::int64_t>(), 3);
  EXPECT_DOUBLE_EQ(h["wake_latency_us_max"].get<double>(), 2.2);
}

TEST(JsonFile, PercentilesOfSortedSamples) {
  const double sorted[] = {1.0, 2.0, 3.0, 4.0};
  nlohmann::json out;
  add_percentiles(out, "rtt_us_", sorted, 4);
  EXPECT_EQ(out["rtt_us_p50"].get<double>(), 3.0);
  EXPECT_EQ(out["rtt_us_max"].get<double>(), 4.0);
  nlohmann::json none;
  add_percentiles(none, "rtt_us_", nullptr, 0);
  EXPECT_EQ(none["rtt_us_p99"].get<double>(), 0.0);
}

}  // namespace
}  // namespace flexarm
