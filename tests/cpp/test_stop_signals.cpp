// "Nothing lost", in process: SIGINT/SIGTERM (platform/signals.hpp) stop the executive at a
// tick boundary in both clocks, after the command of the tick in progress, and the run log
// writer reports a failed write (a full disk) with the file's name instead of losing events.

#include <gtest/gtest.h>

#include <csignal>
#include <vector>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "event_log.hpp"
#include "fsw/executive.hpp"
#include "platform/clock.hpp"
#include "platform/signals.hpp"
#include "support/paper_samples.hpp"

#include <flexarm/plant_truth_t.hpp>

namespace flexarm {
namespace {

// Sample k ready at once every tick; the "signal" arrives while the first command at or after
// signal_tick is sent (real time may skip a tick on a loaded machine).
class SignallingLink final : public ControlLink {
 public:
  explicit SignallingLink(const std::vector<SensorSample>& samples) : samples_(samples) {}
  std::int64_t signal_tick = 0;
  std::int64_t sent = 0, last_sent_tick = -1, signalled_tick = -1;
  void begin_tick(std::int64_t k, bool) override { k_ = k; }
  Collected collect(std::int64_t k, std::int64_t, bool) override {
    if (static_cast<std::size_t>(k) >= samples_.size()) return Collected{Status::kStop, 0, false};
    const SensorSample& s = samples_[static_cast<std::size_t>(k_)];
    return data(monotonic_ns(), true, s.tick, true, s, DataAge{true, s.tick, false});
  }
  void send(const ActuatorCommand& c) override {
    ++sent;
    last_sent_tick = c.tick;
    if (c.tick >= signal_tick && signalled_tick < 0) {
      signalled_tick = c.tick;
      std::raise(SIGTERM);  // the real handler sets the flag
    }
  }
  LinkCounts counts(std::int64_t) const override { return LinkCounts{}; }

 private:
  const std::vector<SensorSample>& samples_;
  std::int64_t k_ = 0;
};

using test_support::paper_samples;

class StopSignals : public testing::TestWithParam<bool> {
 protected:
  void SetUp() override {
    install_stop_signal_handlers();
    unblock_stop_signals();
    set_stop_signal_for_test(0);
  }
  void TearDown() override { set_stop_signal_for_test(0); }
};

TEST_P(StopSignals, EndTheRunAtTheNextTickBoundary) {
  ControllerParams cp;
  const std::vector<SensorSample> samples = paper_samples(500, cp);
  SignallingLink link(samples);
  link.signal_tick = 123;
  FlightExecutive exec(cp, compiled_avsc_gain(), link, nullptr, SafetyPolicy{});
  ExecutiveOptions opts;
  opts.realtime = GetParam();
  opts.first_deadline_periods = 0.25;
  EXPECT_EQ(exec.run(opts), ExecutiveExit::kInterrupted);
  EXPECT_TRUE(stop_signalled());
  EXPECT_STREQ(stop_signal_name(), "SIGTERM");
  // The tick in progress was completed (its command sent), and no other began.
  ASSERT_GE(link.signalled_tick, 123);
  EXPECT_EQ(link.last_sent_tick, link.signalled_tick);
  EXPECT_EQ(exec.stats().last_tick, link.signalled_tick);
  if (!opts.realtime) {
    EXPECT_EQ(link.signalled_tick, 123);
    EXPECT_EQ(link.sent, 124);
  }
}

INSTANTIATE_TEST_SUITE_P(Clocks, StopSignals, testing::Values(false, true),
                         [](const testing::TestParamInfo<bool>& i) { return i.param ? "RealTime" : "Lockstep"; });

TEST(EventLogWriter, AFullDiskIsAnErrorNamingTheFile) {
  EventLogWriter log("/dev/full");  // every write: ENOSPC
  ASSERT_TRUE(log.ok()) << log.error();
  plant_truth_t m{};
  for (int i = 0; i < 10; ++i) log.write("FLEXARM_TRUTH", m, i);
  EXPECT_FALSE(log.flush());
  EXPECT_FALSE(log.ok());
  EXPECT_NE(log.error().find("/dev/full"), std::string::npos) << log.error();
  EXPECT_NE(log.error().find("No space left on device"), std::string::npos) << log.error();
  EXPECT_FALSE(log.close());  // and it stays an error
}

TEST(EventLogWriter, AnUncreatableLogIsAnErrorNamingTheFile) {
  EventLogWriter log("/nonexistent-dir/run.lcmlog");
  EXPECT_FALSE(log.ok());
  EXPECT_NE(log.error().find("/nonexistent-dir/run.lcmlog: cannot create"), std::string::npos) << log.error();
}

}  // namespace
}  // namespace flexarm
