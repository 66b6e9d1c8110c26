// SensorSample / ActuatorCommand <-> the node and command frames of both profiles
// (firmware/drivers/can/can_messages.*), through the cantools-generated codec, with E2E.
//
// Quantization (round trip x -> frame -> x'), stated per field:
//   FD profile, every field: IEEE float32, x' == (double)(float)x, |x' - x| <= 2^-24 |x|
//   classical profile (scaled integers, rounding to nearest): |x' - x| <= scale / 2 inside the
//   DBC range, i.e.
//     joint angle 5e-7 rad, joint rate 5e-7 rad/s, base x/y 5e-7 m, base attitude 5e-7 rad,
//     base attitude rate 5e-7 rad/s, base velocity 5e-8 m/s, eta 1e-9 m, eta rate 5e-8 m/s,
//     contact force 5e-6 N, hook position 5e-10 m, hook rate 5e-8 m/s,
//     torques 5e-5 N m, fm 5e-6 N, uj 5e-6 N;
//   outside the range: clamped to it (Status bit 0); non-finite: NaN at the receiver (Status bit 1).

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "fsw/sample_validation.hpp"
#include "drivers/can/can_messages.hpp"
#include "flexarm_can_dbc.hpp"

namespace flexarm::can {
namespace {

namespace cdb = dbc::classic;

// A plausible sample of the paper scenario at tick k (magnitudes as in a 20 s run).
SensorSample sample_at(std::int64_t k) {
  const double t = static_cast<double>(k) * 1e-3;
  SensorSample s;
  s.tick = k;
  s.t_s = static_cast<double>(k) / 1000.0;
  s.base_pose[0] = 1.5 + 1e-3 * std::sin(t);
  s.base_pose[1] = -1.7e-3 * std::cos(0.7 * t);
  s.base_pose[2] = -0.18 * std::sin(0.3 * t);
  s.base_rate[0] = 1.9e-3 * std::cos(t);
  s.base_rate[1] = -2.9e-3 * std::sin(1.3 * t);
  s.base_rate[2] = 0.12 * std::cos(0.5 * t);
  s.joint_angle[0] = 2.9 + 0.1 * std::sin(t);
  s.joint_angle[1] = -1.4 + 0.25 * std::cos(t);
  s.joint_angle[2] = -1.4 - 0.25 * std::sin(t);
  s.joint_rate[0] = 0.17 * std::cos(t);
  s.joint_rate[1] = -0.5 * std::sin(2 * t);
  s.joint_rate[2] = 0.45 * std::cos(3 * t);
  s.modal_coord[0] = 3.8e-5 * std::sin(40 * t);
  s.modal_coord[1] = -8.2e-7 * std::cos(150 * t);
  s.modal_rate[0] = 7e-4 * std::cos(40 * t);
  s.modal_rate[1] = 7e-5 * std::sin(150 * t);
  s.grip_force_N = 10.0 + 0.03 * std::sin(5 * t);
  s.hook_pos_m = 0.9995 + 5e-4 * std::cos(t);
  s.hook_rate_mps = -0.07 * std::sin(t);
  return s;
}

ActuatorCommand command_at(std::int64_t k) {
  const double t = static_cast<double>(k) * 1e-3;
  ActuatorCommand c;
  c.tick = k;
  c.t_s = static_cast<double>(k) / 1000.0;
  c.tau_Nm[0] = 80 * std::sin(t);
  c.tau_Nm[1] = 284.6 * std::cos(t);
  c.tau_Nm[2] = -25 + 200 * std::sin(2 * t);
  c.fm_N[0] = 6.0 * std::cos(3 * t);
  c.fm_N[1] = -0.26 * std::sin(7 * t);
  c.uj_N = 12.6 - 2.5 * std::cos(t);
  c.mode = ActuatorMode::kNormal;
  return c;
}

// Visits (name, sent, received) of every physical field of a sample / command.
template <typename F>
void for_each_field(const SensorSample& a, const SensorSample& b, F f) {
  for (int i = 0; i < 3; ++i) {
    f("base_pose", i, a.base_pose[i], b.base_pose[i]);
    f("base_rate", i, a.base_rate[i], b.base_rate[i]);
    f("joint_angle", i, a.joint_angle[i], b.joint_angle[i]);
    f("joint_rate", i, a.joint_rate[i], b.joint_rate[i]);
  }
  for (int i = 0; i < 2; ++i) {
    f("modal_coord", i, a.modal_coord[i], b.modal_coord[i]);
    f("modal_rate", i, a.modal_rate[i], b.modal_rate[i]);
  }
  f("grip_force_N", 0, a.grip_force_N, b.grip_force_N);
  f("hook_pos_m", 0, a.hook_pos_m, b.hook_pos_m);
  f("hook_rate_mps", 0, a.hook_rate_mps, b.hook_rate_mps);
}
template <typename F>
void for_each_field(const ActuatorCommand& a, const ActuatorCommand& b, F f) {
  for (int i = 0; i < 3; ++i) f("tau_Nm", i, a.tau_Nm[i], b.tau_Nm[i]);
  for (int i = 0; i < 2; ++i) f("fm_N", i, a.fm_N[i], b.fm_N[i]);
  f("uj_N", 0, a.uj_N, b.uj_N);
}

// The classical quantization tolerance of a field (scale / 2), as stated above.
double classic_tolerance(const char* name, int i) {
  const std::string n = name;
  if (n == "joint_angle" || n == "joint_rate") return 5e-7;
  if (n == "base_pose") return 5e-7;
  if (n == "base_rate") return i == 2 ? 5e-7 : 5e-8;
  if (n == "modal_coord") return 1e-9;
  if (n == "modal_rate") return 5e-8;
  if (n == "grip_force_N") return 5e-6;
  if (n == "hook_pos_m") return 5e-10;
  if (n == "hook_rate_mps") return 5e-8;
  if (n == "tau_Nm") return 5e-5;
  return 5e-6;  // fm_N, uj_N
}

TEST(CanMessages, StatedClassicalTolerancesAreHalfTheDbcScales) {
  EXPECT_DOUBLE_EQ(classic_tolerance("joint_angle", 0), cdb::JD1_STATE::Angle.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("joint_rate", 0), cdb::JD2_STATE::Rate.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("base_pose", 0), cdb::BASE_POS::PosX.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("base_pose", 2), cdb::BASE_ATT::Att.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("base_rate", 0), cdb::BASE_VEL::VelX.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("base_rate", 2), cdb::BASE_ATT::AttRate.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("modal_coord", 0), cdb::SGU_ETA::Eta1.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("modal_rate", 1), cdb::SGU_RATE::Eta2Rate.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("grip_force_N", 0), cdb::GRIP_STATE::ContactForce.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("hook_pos_m", 0), cdb::GRIP_HOOK::HookPos.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("hook_rate_mps", 0), cdb::GRIP_STATE::HookRate.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("tau_Nm", 0), cdb::CMD_TAU12::Tau1.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("fm_N", 0), cdb::CMD_FM::Fm1.scale / 2);
  EXPECT_DOUBLE_EQ(classic_tolerance("uj_N", 0), cdb::CMD_TAU3_UJ::Uj.scale / 2);
}

struct Link {
  explicit Link(Profile p) : profile(p), tx(p), samples(p, rate(p)), commands(p, rate(p)) {}
  static double rate(Profile p) { return static_cast<double>(profile_spec(p).tick_rate_hz); }
  // Sends sample k and command k through frames; true when both assembled completely.
  bool round_trip(const SensorSample& s, const ActuatorCommand& c) {
    CanFrame f[kMaxSampleFrames + kMaxCommandFrames];
    const std::size_t ns = pack_sample(profile, s, tx, f, kMaxSampleFrames);
    const std::size_t nc = pack_command(profile, c, tx, f + ns, kMaxCommandFrames);
    if (ns != sample_frame_count(profile) || nc != command_frame_count(profile)) return false;
    samples.begin_tick(s.tick);
    commands.begin_tick(c.tick);
    for (std::size_t i = 0; i < ns + nc; ++i) {
      const RxResult a = samples.accept(f[i]);
      const RxResult b = commands.accept(f[i]);
      if ((i < ns) != (a == RxResult::kAccepted) || (i >= ns) != (b == RxResult::kAccepted)) return false;
    }
    return samples.complete() && commands.complete();
  }
  Profile profile;
  E2eTx tx;
  SampleAssembler samples;
  CommandAssembler commands;
};

TEST(CanMessages, FdRoundTripIsFloat32Exact) {
  Link link(Profile::kFd);
  for (std::int64_t k = 0; k < 3000; k += 7) {
    const SensorSample s = sample_at(k);
    const ActuatorCommand c = command_at(k);
    ASSERT_TRUE(link.round_trip(s, c)) << k;
    const SensorSample& r = link.samples.sample();
    EXPECT_EQ(r.tick, k);
    EXPECT_EQ(r.t_s, static_cast<double>(k) / 1000.0);  // tick / rate, bit for bit
    auto check = [&](const char* name, int i, double x, double y) {
      EXPECT_EQ(y, static_cast<double>(static_cast<float>(x))) << name << "[" << i << "] tick " << k;
      EXPECT_LE(std::fabs(y - x), std::ldexp(std::fabs(x), -24)) << name << "[" << i << "]";
    };
    for_each_field(s, r, check);
    for_each_field(c, link.commands.command(), check);
    EXPECT_EQ(link.commands.command().tick, k);
    EXPECT_EQ(link.commands.command().mode, ActuatorMode::kNormal);
    EXPECT_EQ(validate_sample(r, k - 1, 1000.0), SampleVerdict::kAccept);
  }
  EXPECT_EQ(link.samples.counters().e2e_rejected, 0u);
}

TEST(CanMessages, ClassicRoundTripWithinHalfAScaleStep) {
  Link link(Profile::kClassic);
  for (std::int64_t k = 0; k < 3000; k += 7) {
    SensorSample s = sample_at(k);
    ActuatorCommand c = command_at(k);
    s.t_s = static_cast<double>(k) / 250.0;
    ASSERT_TRUE(link.round_trip(s, c)) << k;
    const SensorSample& r = link.samples.sample();
    EXPECT_EQ(r.t_s, static_cast<double>(k) / 250.0);
    auto check = [&](const char* name, int i, double x, double y) {
      EXPECT_LE(std::fabs(y - x), classic_tolerance(name, i) * (1 + 1e-9)) << name << "[" << i << "] tick " << k;
    };
    for_each_field(s, r, check);
    for_each_field(c, link.commands.command(), check);
    EXPECT_EQ(validate_sample(r, k - 1, 250.0), SampleVerdict::kAccept);
  }
  EXPECT_EQ(link.samples.counters().clamped, 0u);
}

TEST(CanMessages, FdCarriesNonFiniteValuesAndTheFirmwareRejectsThem) {
  Link link(Profile::kFd);
  SensorSample s = sample_at(3);
  s.modal_coord[1] = std::numeric_limits<double>::quiet_NaN();
  s.joint_rate[0] = -std::numeric_limits<double>::infinity();
  s.base_pose[0] = 1e300;  // beyond float32: +Inf
  ASSERT_TRUE(link.round_trip(s, command_at(3)));
  const SensorSample& r = link.samples.sample();
  EXPECT_TRUE(std::isnan(r.modal_coord[1]));
  EXPECT_EQ(r.joint_rate[0], -std::numeric_limits<double>::infinity());
  EXPECT_EQ(r.base_pose[0], std::numeric_limits<double>::infinity());
  EXPECT_EQ(validate_sample(r, 2, 1000.0), SampleVerdict::kNonFinite);
}

TEST(CanMessages, ClassicClampsOutOfRangeAndRestoresNaN) {
  Link link(Profile::kClassic);
  SensorSample s = sample_at(4);
  s.joint_angle[1] = 20.0;                                   // beyond +-8.388608 rad
  s.modal_coord[0] = std::numeric_limits<double>::quiet_NaN();
  ActuatorCommand c = command_at(4);
  c.tau_Nm[2] = -5000.0;                                     // beyond +-838.8608 N m
  ASSERT_TRUE(link.round_trip(s, c));
  const SensorSample& r = link.samples.sample();
  EXPECT_NEAR(r.joint_angle[1], cdb::JD2_STATE::Angle.maximum, 1e-12);
  EXPECT_NEAR(r.joint_rate[1], s.joint_rate[1], 5e-7);       // the other value of the frame is intact
  EXPECT_TRUE(std::isnan(r.modal_coord[0]));                 // the whole SGU_ETA frame is NaN
  EXPECT_TRUE(std::isnan(r.modal_coord[1]));
  EXPECT_FALSE(std::isnan(r.modal_rate[0]));
  EXPECT_NEAR(link.commands.command().tau_Nm[2], cdb::CMD_TAU3_UJ::Tau3.minimum, 1e-9);
  EXPECT_EQ(link.samples.counters().clamped, 1u);
  EXPECT_EQ(link.samples.counters().non_finite, 1u);
  EXPECT_EQ(link.commands.counters().clamped, 1u);
  EXPECT_EQ(validate_sample(r, 3, 250.0), SampleVerdict::kNonFinite);
}

TEST(CanMessages, SafeModeTravelsInEveryCommandFrame) {
  for (Profile p : {Profile::kFd, Profile::kClassic}) {
    Link link(p);
    ActuatorCommand c = command_at(9);
    c.mode = ActuatorMode::kSafe;
    ASSERT_TRUE(link.round_trip(sample_at(9), c));
    EXPECT_EQ(link.commands.command().mode, ActuatorMode::kSafe);
  }
}

TEST(CanMessages, FdFrameLayoutIsTheDbcs) {
  E2eTx tx(Profile::kFd);
  CanFrame f[6];
  SensorSample s = sample_at(0x12345);
  ASSERT_EQ(pack_sample(Profile::kFd, s, tx, f, 6), 6u);
  EXPECT_EQ(f[0].id, 0x182u);
  EXPECT_TRUE(f[0].fd && f[0].brs && !f[0].extended);
  ASSERT_EQ(f[0].len, 12);
  EXPECT_EQ(f[0].data[1] & 0x0F, 0);                        // first counter
  EXPECT_EQ(f[0].data[2] | (f[0].data[3] << 8), 0x2345);    // TickLow, Intel
  float angle;
  std::memcpy(&angle, f[0].data + 4, 4);                    // Angle at byte 4, little-endian float32
  EXPECT_EQ(angle, static_cast<float>(s.joint_angle[0]));
  EXPECT_EQ(f[0].data[0], e2e_crc(dbc::fd::JD1_STATE::kDataId, f[0].data, 12));
  const std::uint32_t ids[6] = {0x182, 0x183, 0x184, 0x185, 0x186, 0x188};
  const std::uint8_t lens[6] = {12, 12, 12, 32, 20, 16};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(f[i].id, ids[i]);
    EXPECT_EQ(f[i].len, lens[i]);
    EXPECT_EQ(sample_frame_id(Profile::kFd, static_cast<std::size_t>(i)), ids[i]);
  }
  ASSERT_EQ(pack_sample(Profile::kFd, s, tx, f, 6), 6u);
  EXPECT_EQ(f[3].data[1] & 0x0F, 1);  // counters advance per frame id
}

TEST(CanMessages, AssemblerRejectsBadFramesAndCountsThem) {
  Link link(Profile::kFd);
  CanFrame f[6];
  const SensorSample s = sample_at(100);
  ASSERT_EQ(pack_sample(Profile::kFd, s, link.tx, f, 6), 6u);
  SampleAssembler& a = link.samples;
  a.begin_tick(100);
  CanFrame corrupt = f[1];
  corrupt.data[6] ^= 0x10;
  EXPECT_EQ(a.accept(corrupt), RxResult::kE2eRejected);
  EXPECT_EQ(a.last_verdict(), E2eVerdict::kWrongCrc);
  EXPECT_EQ(a.accept(f[1]), RxResult::kAccepted);
  EXPECT_EQ(a.accept(f[1]), RxResult::kE2eRejected);  // the same frame again
  EXPECT_EQ(a.last_verdict(), E2eVerdict::kRepeated);
  CanFrame short_frame = f[2];
  short_frame.len = 8;
  EXPECT_EQ(a.accept(short_frame), RxResult::kE2eRejected);
  EXPECT_EQ(a.last_verdict(), E2eVerdict::kWrongLength);
  CanFrame sync;
  ASSERT_TRUE(pack_sync(Profile::kFd, 100, link.tx, sync));
  EXPECT_EQ(a.accept(sync), RxResult::kNotMine);
  EXPECT_FALSE(a.complete());
  EXPECT_EQ(a.missing_mask(), 0b111101u);  // only JD2_STATE accepted
  // A frame of another tick: E2E valid, wrong TickLow.
  CanFrame later[6];
  ASSERT_EQ(pack_sample(Profile::kFd, sample_at(101), link.tx, later, 6), 6u);
  EXPECT_EQ(a.accept(later[3]), RxResult::kWrongTick);
  EXPECT_EQ(a.counters().wrong_tick, 1u);
  EXPECT_GE(a.counters().e2e_rejected, 3u);
}

TEST(CanMessages, AssemblerNeedsASyncAndReportsStaleNodes) {
  Link link(Profile::kFd);
  CanFrame f[6];
  ASSERT_EQ(pack_sample(Profile::kFd, sample_at(7), link.tx, f, 6), 6u);
  // Before any SYNC: the E2E sequence is tracked (at tick 0), the data is not used.
  EXPECT_EQ(link.samples.accept(f[0]), RxResult::kNoTick);
  EXPECT_EQ(link.samples.counters().no_tick, 1u);
  link.samples.begin_tick(7);
  for (int i = 1; i < 6; ++i) EXPECT_EQ(link.samples.accept(f[i]), RxResult::kAccepted);
  EXPECT_EQ(link.samples.missing_mask(), 0b1u);  // JD1's frame came before SYNC 7
  EXPECT_FALSE(link.samples.complete());
  EXPECT_EQ(link.samples.check_fresh(7), 1u);  // JD1's last valid frame is 7 ticks old (max age 1)
  EXPECT_EQ(link.samples.check_fresh(8), 1u);
  EXPECT_EQ(link.samples.check_fresh(9), 6u);  // two ticks later every node frame is stale
  EXPECT_EQ(link.samples.receiver(3).counters().count(E2eVerdict::kStale), 1u);
}

TEST(CanMessages, SyncHeartbeatRunControlRoundTrip) {
  for (Profile p : {Profile::kFd, Profile::kClassic}) {
    E2eTx tx(p);
    E2eRx rx(p);
    CanFrame f;
    ASSERT_TRUE(pack_sync(p, 4'000'000'000LL, tx, f));
    EXPECT_EQ(f.id, 0x080u);
    EXPECT_EQ(f.fd, p == Profile::kFd);
    std::int64_t tick = 0;
    ASSERT_TRUE(unpack_sync(p, f, tick));
    EXPECT_EQ(tick, 4'000'000'000LL);
    EXPECT_EQ(rx.check(f, tick), E2eVerdict::kOk);
    EXPECT_FALSE(pack_sync(p, -1, tx, f));
    EXPECT_FALSE(pack_sync(p, 1LL << 32, tx, f));

    for (Node n : {Node::kFc, Node::kJd1, Node::kJd2, Node::kJd3, Node::kBase, Node::kSgu, Node::kPiezo, Node::kGrip}) {
      ASSERT_TRUE(pack_heartbeat(p, n, NmtState::kOperational, 0x5A, tx, f));
      EXPECT_EQ(f.id, heartbeat_id(n));
      EXPECT_EQ(f.len, 4);
      Node node;
      NmtState st;
      std::uint8_t status;
      ASSERT_TRUE(unpack_heartbeat(p, f, node, st, status));
      EXPECT_EQ(node, n);
      EXPECT_EQ(st, NmtState::kOperational);
      EXPECT_EQ(status, 0x5A);
      EXPECT_EQ(rx.check(f, 0), E2eVerdict::kOk);
    }
    ASSERT_TRUE(pack_run_control(p, RunCommand::kStop, 20000, tx, f));
    RunCommand cmd;
    ASSERT_TRUE(unpack_run_control(p, f, cmd, tick));
    EXPECT_EQ(cmd, RunCommand::kStop);
    EXPECT_EQ(tick, 20000);
    EXPECT_EQ(rx.check(f, 0), E2eVerdict::kOk);
    EXPECT_EQ(rx.totals().ok(), 10u);
    CanFrame other;
    other.id = 0x123;
    bool known = true;
    rx.check(other, 0, &known);
    EXPECT_FALSE(known);
    EXPECT_EQ(rx.unknown_ids(), 1u);
  }
}

TEST(CanMessages, ProfilesDoNotAcceptEachOthersFrames) {
  // Same ids (SYNC, RUN_CONTROL, heartbeats) but other frame format and E2E data ids.
  E2eTx fd_tx(Profile::kFd);
  E2eTx cl_tx(Profile::kClassic);
  E2eRx fd_rx(Profile::kFd);
  CanFrame f;
  ASSERT_TRUE(pack_run_control(Profile::kClassic, RunCommand::kStart, 0, cl_tx, f));
  RunCommand cmd;
  std::int64_t tick;
  EXPECT_FALSE(unpack_run_control(Profile::kFd, f, cmd, tick));  // classical frame on the FD profile
  f.fd = true;
  f.brs = true;  // even disguised as FD, the CRC (data id 0x2000 vs 0x1000) fails
  EXPECT_EQ(fd_rx.check(f, 0), E2eVerdict::kWrongCrc);
  CanFrame sample_frames[6];
  ASSERT_EQ(pack_sample(Profile::kFd, sample_at(1), fd_tx, sample_frames, 6), 6u);
  SampleAssembler classic(Profile::kClassic, 250.0);
  classic.begin_tick(1);
  EXPECT_EQ(classic.accept(sample_frames[0]), RxResult::kE2eRejected);  // FD JD1_STATE: 12 bytes, not 8
  EXPECT_EQ(classic.last_verdict(), E2eVerdict::kWrongLength);
  EXPECT_EQ(pack_sample(Profile::kClassic, sample_at(1), fd_tx, sample_frames, 10), 0u);  // wrong E2E bank
  Profile p;
  EXPECT_TRUE(parse_profile("classic", p));
  EXPECT_EQ(p, Profile::kClassic);
  EXPECT_FALSE(parse_profile("can", p));
  EXPECT_STREQ(to_string(Profile::kFd), "fd");
}

}  // namespace
}  // namespace flexarm::can
