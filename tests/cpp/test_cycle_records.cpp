// The flight cycle's seam as records (firmware/core/cycle/cycle_records.hpp): a cycle driven
// through encoded input records, its answers decoded, gives what a cycle driven directly gives,
// bit for bit, on a run with every kind of input (good, implausible, held and absent data, a
// restart with and without its sample, a policy change, a boot in the safe state); the policy
// record carries [safety] whole and the maneuver record the segments; malformed records are
// refused, not misread.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "closed_loop.hpp"
#include "config/controller_config.hpp"
#include "core/cycle/cycle_records.hpp"
#include "support/paper_samples.hpp"
#include "plant_config.hpp"

namespace flexarm {
namespace {

namespace rec = cycle_records;

using test_support::paper_samples;
using test_support::sample_input;

template <class T>
bool same_bytes(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

bool same_command(const ActuatorCommand& a, const ActuatorCommand& b) {
  return a.tick == b.tick && same_bytes(a.t_s, b.t_s) && same_bytes(a.tau_Nm, b.tau_Nm) && same_bytes(a.fm_N, b.fm_N) &&
         same_bytes(a.uj_N, b.uj_N) && a.mode == b.mode;
}

bool same_telemetry(const ControllerTelemetry& a, const ControllerTelemetry& b) {
  const Vec3* va[] = {&a.xc, &a.xc_des, &a.err, &a.err_dot, &a.s, &a.u1, &a.f1_hat, &a.tau_tracking, &a.tau_avsc};
  const Vec3* vb[] = {&b.xc, &b.xc_des, &b.err, &b.err_dot, &b.s, &b.u1, &b.f1_hat, &b.tau_tracking, &b.tau_avsc};
  for (int i = 0; i < 9; ++i)
    if (std::memcmp(va[i]->data(), vb[i]->data(), sizeof(double) * 3) != 0) return false;
  return a.tick == b.tick && std::memcmp(a.fm_unsat.data(), b.fm_unsat.data(), sizeof(double) * 2) == 0 &&
         same_bytes(a.grip_integral_Ns, b.grip_integral_Ns) && a.saturated == b.saturated;
}

template <class S>
std::vector<std::int64_t> counters(const S& s) {
  std::vector<std::int64_t> v;
  s.visit_fields([&v](const char*, std::int64_t x) { v.push_back(x); });
  return v;
}

// The direct cycle and the one behind records, operation by operation.
struct Pair {
  Pair(const ControllerParams& cp, const SafetyPolicy& p) : direct(cp, compiled_avsc_gain(), p), remote(cp, compiled_avsc_gain(), p) {}
  FlightCycle direct, remote;
  rec::CycleRecord got;
  int operations = 0;

  // The remote end: decode the input, run it, encode the answer; then decode it here.
  void through_records(rec::Op op, const CycleInput& in) {
    rec::Word w[rec::kInputWords];
    if (op == rec::Op::kSetPolicy)
      rec::encode_set_policy(in.tick, in.age.oldest_tick, w);
    else
      rec::encode_input(op, in, w);
    rec::Op got_op;
    CycleInput got_in;
    ASSERT_TRUE(rec::decode_input(w, got_op, got_in));
    ASSERT_EQ(got_op, op);
    switch (got_op) {
      case rec::Op::kStep: remote.step(got_in); break;
      case rec::Op::kRestart: remote.restart(got_in.tick); break;
      case rec::Op::kBootSafe: remote.boot_safe(); break;
      case rec::Op::kSetPolicy: remote.set_policy(got_in.tick, got_in.age.oldest_tick); break;
    }
    rec::Word out[rec::kOutputWords];
    rec::encode_output(remote, out);
    ASSERT_TRUE(rec::decode_output(out, got));
    ++operations;
  }

  void expect_equal(const char* what) const {
    const CycleOutput& a = direct.output();
    const CycleOutput& b = got.output;
    ASSERT_EQ(a.command_out, b.command_out) << what;
    ASSERT_TRUE(same_command(a.command, b.command)) << what;
    ASSERT_EQ(a.mode, b.mode) << what;
    ASSERT_EQ(direct.mode(), got.mode) << what;
    ASSERT_EQ(a.event_count, b.event_count) << what;
    for (int i = 0; i < a.event_count; ++i) {
      ASSERT_EQ(a.events[i].change.tick, b.events[i].change.tick) << what;
      ASSERT_EQ(a.events[i].change.from, b.events[i].change.from) << what;
      ASSERT_EQ(a.events[i].change.to, b.events[i].change.to) << what;
      ASSERT_EQ(a.events[i].change.cause, b.events[i].change.cause) << what;
      ASSERT_EQ(a.events[i].verdict.what, b.events[i].verdict.what) << what;
      ASSERT_EQ(a.events[i].verdict.channel, b.events[i].verdict.channel) << what;
    }
    ASSERT_EQ(a.verdict.what, b.verdict.what) << what;
    ASSERT_EQ(a.verdict.channel, b.verdict.channel) << what;
    ASSERT_EQ(a.controller_ran, b.controller_ran) << what;
    ASSERT_TRUE(same_command(direct.controller_command(), got.controller_command)) << what;
    ASSERT_TRUE(same_telemetry(direct.telemetry(), got.telemetry)) << what;
    ASSERT_EQ(counters(direct.mode_stats()), counters(got.mode_stats)) << what;
    ASSERT_EQ(counters(direct.monitor_stats()), counters(got.monitor_stats)) << what;
  }

  void step(const CycleInput& in) {
    direct.step(in);
    through_records(rec::Op::kStep, in);
    expect_equal("step");
  }
};

TEST(CycleRecords, ACycleBehindRecordsIsTheDirectOneBitForBit) {
  ControllerParams cp;
  const std::vector<SensorSample> samples = paper_samples(1200, cp);
  Pair p(cp, SafetyPolicy{});
  std::vector<int> seen_modes(4, 0);
  for (const SensorSample& s0 : samples) {
    SensorSample s = s0;
    const std::int64_t k = s.tick;
    if (k >= 200 && k < 240) s.joint_angle[1] = std::numeric_limits<double>::quiet_NaN();  // implausible: hold, safe
    CycleInput in = sample_input(s);
    if (k >= 400 && k < 415) {  // held parts of an older tick (a CAN frame missing)
      in.data = CycleInput::Data::kHeld;
      in.age = DataAge{false, 399, false};
    }
    if (k >= 500 && k < 520) in.data = CycleInput::Data::kNoData;  // nothing by the deadline
    if (k == 100) in.peer_restarted = true;  // a restart with its first sample
    if (k == 700) in.age.peer_lost = true;
    if (k == 150) {
      CycleInput r;
      r.tick = k;
      p.direct.restart(k);  // a restart with no data yet (over CAN)
      p.through_records(rec::Op::kRestart, r);
      p.expect_equal("restart");
    }
    if (k == 900) {
      CycleInput pol;
      pol.tick = 20;
      pol.age.oldest_tick = 5;
      p.direct.set_policy(20, 5);
      p.through_records(rec::Op::kSetPolicy, pol);
      p.expect_equal("set_policy");
    }
    p.step(in);
    ++seen_modes[static_cast<int>(p.got.output.mode)];
  }
  for (int m = 0; m < 4; ++m) EXPECT_GT(seen_modes[m], 0) << "mode " << m << " never flown: the run tests too little";
  EXPECT_GT(p.got.mode_stats.held_ticks, 0);
  EXPECT_GT(p.got.monitor_stats.non_finite, 0);

  Pair safe(cp, SafetyPolicy{});
  safe.direct.boot_safe();
  safe.through_records(rec::Op::kBootSafe, CycleInput{});
  safe.expect_equal("boot_safe");
  EXPECT_EQ(safe.got.mode, Mode::kSafe);
  for (int k = 0; k < 30; ++k) safe.step(sample_input(samples[static_cast<std::size_t>(k)]));
  EXPECT_EQ(safe.got.mode, Mode::kNormal);
}

TEST(CycleRecords, ThePolicyRecordCarriesSafetyWholeAndRefusesAnyOther) {
  SafetyPolicy p;
  p.hold_ticks = 7;
  p.recover_ticks = 13;
  p.freeze_ticks = 99;
  for (int g = 0; g < kSensorGroups; ++g) p.limits[g] = ChannelLimit{1.5 + g, 0.25 * (g + 1)};
  rec::Word w[rec::kPolicyWords];
  rec::encode_policy(p, w);
  SafetyPolicy q;
  ASSERT_TRUE(rec::decode_policy(w, q));
  EXPECT_TRUE(same_bytes(p, q));
  w[0] ^= 1u;  // not the magic
  EXPECT_FALSE(rec::decode_policy(w, q));
  p.freeze_ticks = p.hold_ticks;  // a frozen channel could never be held first
  rec::encode_policy(p, w);
  EXPECT_FALSE(rec::decode_policy(w, q));
}

bool same_segment(const Segment& a, const Segment& b) {  // field by field: Segment has padding
  return a.kind == b.kind && a.start_s == b.start_s && a.duration_s == b.duration_s && a.from == b.from &&
         a.to == b.to && a.omega_rad_s == b.omega_rad_s && a.blend_s == b.blend_s;
}

TEST(CycleRecords, TheManeuverRecordCarriesTheSegmentsWholeAndRefusesAnyOther) {
  Maneuver m;
  m.count = 4;
  const SegmentKind kinds[] = {SegmentKind::kHold, SegmentKind::kMinJerk, SegmentKind::kLine, SegmentKind::kSinusoid};
  for (int i = 0; i < m.count; ++i) {
    Segment& s = m.segments[i];
    s.kind = kinds[i];
    s.start_s = 0.5 * i;
    s.duration_s = 0.5 + 0.125 * i;
    s.from = Eigen::Vector3d(2.5 + i, 4.0 - i, 0.1 * i);
    s.to = Eigen::Vector3d(2.7, 3.6 + i, -0.3);
    s.omega_rad_s = i == 3 ? 2.0 : 0.0;
    s.blend_s = i == 2 ? 0.1 : 0.0;
  }
  rec::Word w[rec::kManeuverWords];
  rec::encode_maneuver(m, w);
  Maneuver q;
  ASSERT_TRUE(rec::decode_maneuver(w, q));
  ASSERT_EQ(q.count, m.count);
  for (int i = 0; i < kMaxSegments; ++i) EXPECT_TRUE(same_segment(m.segments[i], q.segments[i])) << i;

  const auto refused = [&](const char* what, auto&& spoil) {
    rec::encode_maneuver(m, w);
    spoil();
    Maneuver r;
    EXPECT_FALSE(rec::decode_maneuver(w, r)) << what;
  };
  const std::size_t seg1 = 2 + rec::kSegmentWords;  // the second segment's first word (its kind)
  refused("not the magic", [&] { w[0] ^= 1u; });
  refused("a negative count", [&] { w[1] = static_cast<rec::Word>(-1); });
  refused("more than kMaxSegments", [&] { w[1] = kMaxSegments + 1; });
  refused("an unknown kind", [&] { w[seg1] = 9; });
  refused("a zero duration", [&] { w[seg1 + 2] = 0; });  // the bits of +0.0
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  refused("a NaN pose", [&] { std::memcpy(&w[seg1 + 3], &nan, 8); });
  refused("an infinite omega", [&] { std::memcpy(&w[2 + 3 * rec::kSegmentWords + 9], &inf, 8); });
  refused("a line without its blend", [&] { w[2 + 2 * rec::kSegmentWords + 10] = 0; });
}

TEST(CycleRecords, MalformedRecordsAreRefused) {
  rec::Word in[rec::kInputWords];
  rec::encode_input(rec::Op::kStep, CycleInput{}, in);
  rec::Op op;
  CycleInput ci;
  ASSERT_TRUE(rec::decode_input(in, op, ci));
  for (rec::Word bad_op : {rec::Word{0}, rec::Word{5}, ~rec::Word{0}}) {
    in[0] = bad_op;
    EXPECT_FALSE(rec::decode_input(in, op, ci)) << bad_op;
  }
  rec::encode_input(rec::Op::kStep, CycleInput{}, in);
  in[2] = 3;  // no such CycleInput::Data
  EXPECT_FALSE(rec::decode_input(in, op, ci));

  ControllerParams cp;
  FlightCycle cycle(cp, compiled_avsc_gain(), SafetyPolicy{});
  rec::Word out[rec::kOutputWords];
  rec::encode_output(cycle, out);
  rec::CycleRecord r;
  ASSERT_TRUE(rec::decode_output(out, r));
  for (std::size_t at : {rec::kCommandWords - 1, rec::kOutMode, rec::kOutCycleMode, rec::kOutEventCount,
                         rec::kOutEvents + 3, rec::kOutVerdict}) {
    rec::Word saved = out[at];
    out[at] = 9;  // beyond every enumerator (and beyond two events)
    EXPECT_FALSE(rec::decode_output(out, r)) << "word " << at;
    out[at] = saved;
  }
}

TEST(CycleRecords, TheStatsWordsAreTheCountersVisitFieldsNames) {
  EXPECT_EQ(counters(ModeStats{}).size(), rec::kModeStatsWords);
  EXPECT_EQ(counters(MonitorStats{}).size(), rec::kMonitorStatsWords);
}

}  // namespace
}  // namespace flexarm
