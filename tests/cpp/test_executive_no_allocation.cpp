// The firmware's cycle over a real LCM bus allocates nothing in steady state: receive,
// validate, controller step, encode and publish of command, telemetry and timing.
// The test moves itself into a private network namespace (loopback multicast only).

#include <gtest/gtest.h>
#include <sched.h>

#include <cstdlib>

#include "fsw/executive.hpp"
#include "fsw/lcm_link.hpp"
#include "platform/clock.hpp"
#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/message_crc.hpp"
#include "support/malloc_counter.hpp"

namespace flexarm {
namespace {

bool enter_private_netns() {
  if (unshare(CLONE_NEWNET) != 0) return false;
  return std::system("ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo") == 0;
}

TEST(ExecutiveNoAllocation, LockstepCycleOverLcm) {
  if (!enter_private_netns()) GTEST_SKIP() << "cannot create a private network namespace (needs root or CAP_SYS_ADMIN)";
  PlantConfig pc;
  ControllerParams cp;
  ConfigErrors errors;
  ASSERT_TRUE(load_plant_config("", pc, errors)) << errors.joined();
  ASSERT_TRUE(load_controller_config("", cp, errors)) << errors.joined();
  // Samples of the paper scenario, recorded in process.
  ClosedLoop loop(pc, cp, compiled_avsc_gain());
  std::vector<sensor_sample_t> samples(11000);
  for (auto& m : samples) {
    loop.step();
    to_lcm(loop.sample(), m);
  }
  static LcmBus bus;
  std::string err;
  ASSERT_TRUE(bus.open(kDefaultLcmUrl, err)) << err;
  static LcmLink link(bus, cp.scenario.rate_hz);
  static TelemetryLink telemetry(bus, 10);
  static FlightExecutive exec(cp, compiled_avsc_gain(), link, &telemetry, SafetyPolicy{});
  ASSERT_TRUE(link.boot(err)) << err;
  static LcmBus plant_side;  // a second LCM instance plays the plant
  ASSERT_TRUE(plant_side.open(kDefaultLcmUrl, err)) << err;
  std::int64_t copies = 0;
  auto tick = [&](size_t k) {
    const int n = plant_side.encode(samples[k]);
    write_message_crc(plant_side.encoded(), n);  // the E2E CRC, as the plant sends it
    if (!plant_side.publish_raw(kChannelSample, plant_side.encoded(), n)) return false;
    for (int tries = 0; tries < 100; ++tries) {
      if (!exec.lockstep_tick(static_cast<std::int64_t>(k), 100000)) continue;
      // Every 100th tick the plant sends the sample again (a retransmission): the next tick
      // first sends the command again (docs/sil.md, "Retransmission"), in the measured loop too.
      if (k % 100 == 0 && k + 1 < samples.size()) {
        ++copies;
        if (!plant_side.publish_raw(kChannelSample, plant_side.encoded(), n)) return false;
      }
      return link.sample().tick == samples[k].tick;
    }
    return false;
  };
  for (size_t k = 0; k < 1000; ++k) ASSERT_TRUE(tick(k)) << "warm-up tick " << k;
  testing::MallocCounter counter;
  for (size_t k = 1000; k < samples.size(); ++k) ASSERT_TRUE(tick(k)) << "tick " << k;
  plant_side.drain();
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(counter.frees(), 0u);
  EXPECT_EQ(link.stats().rejected_samples, 0);
  EXPECT_EQ(link.stats().commands_sent, static_cast<std::int64_t>(samples.size()));
  EXPECT_EQ(copies, 110);  // ticks 0, 100, ..., 10900
  EXPECT_EQ(link.stats().duplicate_samples, copies);
  EXPECT_EQ(link.stats().commands_resent, copies);
  EXPECT_EQ(exec.stats().cycles, static_cast<std::int64_t>(samples.size()));
}

// A link that has sample k ready at once, every tick, until it reports STOP at stop_tick.
class ReadyLink final : public ControlLink {
 public:
  explicit ReadyLink(const std::vector<SensorSample>& samples) : samples_(samples) {}
  std::int64_t stop_tick = 0;
  std::int64_t sent = 0;
  void begin_tick(std::int64_t k, bool) override { k_ = k; }
  Collected collect(std::int64_t k, std::int64_t, bool) override {
    if (k >= stop_tick || static_cast<std::size_t>(k) >= samples_.size()) return Collected{Status::kStop, 0, false};
    const SensorSample& s = samples_[static_cast<std::size_t>(k_)];
    return data(monotonic_ns(), true, s.tick, true, s, DataAge{true, s.tick, false});
  }
  void send(const ActuatorCommand&) override { ++sent; }
  LinkCounts counts(std::int64_t) const override { return LinkCounts{}; }

 private:
  const std::vector<SensorSample>& samples_;
  std::int64_t k_ = 0;
};

// The real-time loop (rate group, deadlines, histograms, the cycle, the telemetry batches) on
// its own: nothing in it allocates either.
TEST(ExecutiveNoAllocation, RealTimeLoop) {
  if (!enter_private_netns()) GTEST_SKIP() << "cannot create a private network namespace (needs root or CAP_SYS_ADMIN)";
  PlantConfig pc;
  ControllerParams cp;
  ConfigErrors errors;
  ASSERT_TRUE(load_plant_config("", pc, errors)) << errors.joined();
  ASSERT_TRUE(load_controller_config("", cp, errors)) << errors.joined();
  ClosedLoop loop(pc, cp, compiled_avsc_gain());
  std::vector<SensorSample> samples;
  samples.reserve(3000);
  for (int k = 0; k < 3000; ++k) {
    loop.step();
    samples.push_back(loop.sample());
  }
  static LcmBus bus;  // the telemetry downlink publishes for real
  std::string err;
  ASSERT_TRUE(bus.open(kDefaultLcmUrl, err)) << err;
  static TelemetryLink telemetry(bus, 10);
  ReadyLink link(samples);
  FlightExecutive exec(cp, compiled_avsc_gain(), link, &telemetry, SafetyPolicy{});
  ExecutiveOptions opts;
  opts.realtime = true;
  opts.first_deadline_periods = 0.25;
  link.stop_tick = 200;  // warm-up
  ASSERT_EQ(exec.run(opts), ExecutiveExit::kStopped);
  const std::int64_t warm = link.sent;
  link.stop_tick = 2200;
  opts.first_tick = 200;
  testing::MallocCounter counter;
  EXPECT_EQ(exec.run(opts), ExecutiveExit::kStopped);
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(counter.frees(), 0u);
  // Every tick that the rate group did not skip ran a cycle and sent its command (an overrun at
  // the end may skip past the last tick, hence >=).
  const std::int64_t sent = link.sent - warm;
  EXPECT_LE(sent, 2000);
  EXPECT_GT(sent, 1000);
  EXPECT_GE(sent + exec.stats().cycle_slips, 2000) << "slips " << exec.stats().cycle_slips;
  EXPECT_EQ(exec.stats().exec_us.count(), exec.stats().cycles);
}

}  // namespace
}  // namespace flexarm
