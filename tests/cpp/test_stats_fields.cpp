// Each stats struct is its stats file's schema: visit_fields pairs every counter with its key
// (platform/json_file.hpp add_fields). A counter added to a struct but not to its visit_fields
// would never reach the file: these tests hold the number of fields visited to the struct's size
// (the counters are 8 bytes each; the preallocated buffers are written by their own functions), and
// the keys to being distinct. tests/py/test_stats_schema.py checks the reading side.

#include <gtest/gtest.h>

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "actuator_hold.hpp"
#include "can_arm_nodes.hpp"
#include "core/cycle/mode_manager.hpp"
#include "core/cycle/sample_monitor.hpp"
#include "fsw/can_link.hpp"
#include "fsw/executive.hpp"
#include "fsw/lcm_link.hpp"
#include "lcm_plant_node.hpp"
#include "platform/process_fault.hpp"

namespace flexarm {
namespace {

template <class S>
std::vector<std::string> keys_of(const S& s) {
  std::vector<std::string> keys;
  s.visit_fields([&keys](const char* key, const auto& value) {
    static_assert(sizeof(value) == 8, "a counter is 8 bytes");
    keys.emplace_back(key);
  });
  return keys;
}

template <class S>
std::size_t visited_bytes() {
  const std::vector<std::string> keys = keys_of(S{});
  EXPECT_EQ(std::set<std::string>(keys.begin(), keys.end()).size(), keys.size()) << "a key twice";
  return keys.size() * 8;
}

constexpr std::size_t kCounter = sizeof(std::int64_t);

TEST(StatsFields, EveryCounterOfTheFlightCycleHasItsKey) {
  EXPECT_EQ(visited_bytes<ModeStats>(), sizeof(ModeStats));
  EXPECT_EQ(visited_bytes<MonitorStats>(), sizeof(MonitorStats));
}

TEST(StatsFields, EveryCounterOfTheFlightSoftwareHasItsKey) {
  EXPECT_EQ(visited_bytes<LcmLinkStats>(), sizeof(LcmLinkStats));
  // e2e_rejected_other and unknown_frames: the link's frame counters ("frames", can_link_json).
  EXPECT_EQ(visited_bytes<CanLinkStats>() + 2 * kCounter, sizeof(CanLinkStats));
  EXPECT_EQ(visited_bytes<ExecutiveStats>() + 2 * sizeof(TimingHistogram), sizeof(ExecutiveStats));
}

TEST(StatsFields, EveryCounterOfThePlantHasItsKey) {
  EXPECT_EQ(visited_bytes<ActuatorHoldStats>(), sizeof(ActuatorHoldStats));
  EXPECT_EQ(visited_bytes<LcmPlantStats>() + sizeof(std::vector<double>), sizeof(LcmPlantStats));
  EXPECT_EQ(visited_bytes<CanPlantStats>() + 2 * kCounter + sizeof(std::vector<double>) + sizeof(TimingHistogram),
            sizeof(CanPlantStats));
}

TEST(StatsFields, TheValuesAreTheCounters) {
  ModeStats m;
  m.held_ticks = 7;
  m.mode_changes = 3;
  std::int64_t held = -1, changes = -1;
  m.visit_fields([&](const char* key, const auto& value) {
    if (std::string(key) == "held_ticks") held = static_cast<std::int64_t>(value);
    if (std::string(key) == "mode_changes") changes = static_cast<std::int64_t>(value);
  });
  EXPECT_EQ(held, 7);
  EXPECT_EQ(changes, 3);
  const ProcessFaultInjector none;
  EXPECT_EQ(keys_of(none), (std::vector<std::string>{"stalls", "stalled_s", "last_stall_tick", "restarts"}));
}

}  // namespace
}  // namespace flexarm
