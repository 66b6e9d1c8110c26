#pragma once
// Conversions between the plain loop structs (interfaces.hpp, controller telemetry) and
// their LCM messages, and the channel names. Field-by-field copies: no allocation.

#include <flexarm/actuator_cmd_t.hpp>
#include <flexarm/ctrl_telemetry_batch_t.hpp>
#include <flexarm/ctrl_telemetry_t.hpp>
#include <flexarm/mode_event_t.hpp>
#include <flexarm/sensor_sample_t.hpp>
#include <flexarm/timing_batch_t.hpp>

#include "core/control/composite_controller.hpp"
#include "core/cycle/flight_cycle.hpp"
#include "core/interfaces.hpp"
#include "core/sample_channels.hpp"

namespace flexarm {

constexpr const char* kChannelSample = "FLEXARM_SAMPLE";
constexpr const char* kChannelCommand = "FLEXARM_COMMAND";
constexpr const char* kChannelTelemetry = "FLEXARM_TELEMETRY";
constexpr const char* kChannelTruth = "FLEXARM_TRUTH";
constexpr const char* kChannelRunInfo = "FLEXARM_RUN_INFO";
constexpr const char* kChannelTiming = "FLEXARM_TIMING";
constexpr const char* kChannelRunControl = "FLEXARM_RUN_CONTROL";
constexpr const char* kChannelMode = "FLEXARM_MODE";
// Where the run's logger keeps well-formed messages of another run (never used, kept as evidence).
constexpr const char* kChannelForeign = "FLEXARM_FOREIGN";
// The LCM network of a run: multicast that never leaves the host (TTL 0).
constexpr const char* kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0";

// Where the identity (run_identity.hpp) lies in every encoded message of the run: the first
// fields after LCM's 8-byte type hash, run_id (8 bytes) and epoch (4). What compares what a run
// computed (log_digest, replay) leaves these bytes out.
constexpr int kIdentityOffset = 8;
constexpr int kIdentityBytes = 12;

// The encoded bytes carry run_id where the identity lies (a message that failed to decode
// may still be the run's own, corrupted; bytes of any other sender are not).
inline bool carries_run_id(const std::uint8_t* data, std::uint32_t size, std::int64_t run_id) {
  if (size < static_cast<std::uint32_t>(kIdentityOffset + 8)) return false;
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | data[kIdentityOffset + i];
  return static_cast<std::int64_t>(v) == run_id;
}

// Control cycles per telemetry / timing batch message at most: the capacity of the arrays of
// ctrl_telemetry_batch_t and timing_batch_t (lcm_types/), which stay the one source.
constexpr int kMaxTelemetryBatch = 10;
static_assert(sizeof(ctrl_telemetry_batch_t::records) / sizeof(ctrl_telemetry_batch_t::records[0]) == kMaxTelemetryBatch &&
                  sizeof(timing_batch_t::records) / sizeof(timing_batch_t::records[0]) == kMaxTelemetryBatch,
              "kMaxTelemetryBatch is the capacity of the LCM batch messages");

// The sample's fields by the one table (core/sample_channels.hpp): a field the LCM type lacks,
// or of another length, does not compile.
inline void to_lcm(const SensorSample& s, sensor_sample_t& m) {
  m.tick = s.tick;
  m.t_s = s.t_s;
  copy_sample_fields(m, s);
  m.status_flags = 0;
}

inline void from_lcm(const sensor_sample_t& m, SensorSample& s) {
  s.tick = m.tick;
  s.t_s = m.t_s;
  copy_sample_fields(s, m);
}

inline void to_lcm(const ActuatorCommand& c, actuator_cmd_t& m) {
  m.tick = c.tick;
  m.t_s = c.t_s;
  for (int i = 0; i < 3; ++i) m.tau_Nm[i] = c.tau_Nm[i];
  for (int i = 0; i < 2; ++i) m.fm_N[i] = c.fm_N[i];
  m.uj_N = c.uj_N;
  m.mode = static_cast<int32_t>(c.mode);
  m.status_flags = 0;
}

inline void from_lcm(const actuator_cmd_t& m, ActuatorCommand& c) {
  c.tick = m.tick;
  c.t_s = m.t_s;
  for (int i = 0; i < 3; ++i) c.tau_Nm[i] = m.tau_Nm[i];
  for (int i = 0; i < 2; ++i) c.fm_N[i] = m.fm_N[i];
  c.uj_N = m.uj_N;
  c.mode = m.mode == actuator_cmd_t::MODE_SAFE ? ActuatorMode::kSafe : ActuatorMode::kNormal;
}

inline void to_lcm(const ControllerParams& p, const ControllerTelemetry& t, ctrl_telemetry_t& m) {
  m.tick = t.tick;
  m.t_s = p.scenario.tick_time(t.tick);
  for (int i = 0; i < 3; ++i) {
    m.xc[i] = t.xc(i);
    m.xc_des[i] = t.xc_des(i);
    m.err[i] = t.err(i);
    m.err_dot[i] = t.err_dot(i);
    m.s[i] = t.s(i);
    m.u1[i] = t.u1(i);
    m.f1_hat[i] = t.f1_hat(i);
    m.tau_tracking[i] = t.tau_tracking(i);
    m.tau_avsc[i] = t.tau_avsc(i);
  }
  for (int i = 0; i < 2; ++i) m.fm_unsat[i] = t.fm_unsat(i);
  m.grip_integral = t.grip_integral_Ns;
  m.law = p.law == TrackingLaw::kSmc ? int32_t{ctrl_telemetry_t::LAW_SMC} : int32_t{ctrl_telemetry_t::LAW_NTSMC};
  switch (p.switching.kind) {
    case SwitchingKind::kSgn: m.switching = ctrl_telemetry_t::SW_SGN; break;
    case SwitchingKind::kSat: m.switching = ctrl_telemetry_t::SW_SAT; break;
    case SwitchingKind::kFuzzy: m.switching = ctrl_telemetry_t::SW_FUZZY; break;
  }
  m.saturated = t.saturated;
}

static_assert(static_cast<int>(Mode::kNormal) == mode_event_t::MODE_NORMAL &&
                  static_cast<int>(Mode::kHold) == mode_event_t::MODE_HOLD &&
                  static_cast<int>(Mode::kSafe) == mode_event_t::MODE_SAFE &&
                  static_cast<int>(Mode::kRecovering) == mode_event_t::MODE_RECOVERING,
              "Mode is numbered as mode_event_t's MODE_*");
static_assert(static_cast<int>(ModeCause::kBadOutput) == mode_event_t::CAUSE_BAD_OUTPUT &&
                  static_cast<int>(ModeCause::kImplausible) == mode_event_t::CAUSE_IMPLAUSIBLE &&
                  static_cast<int>(ModeCause::kGoodData) == mode_event_t::CAUSE_GOOD_DATA &&
                  static_cast<int>(ModeCause::kPeerRestart) == mode_event_t::CAUSE_PEER_RESTART &&
                  static_cast<int>(ModeCause::kRestarted) == mode_event_t::CAUSE_RESTARTED,
              "ModeCause is numbered as mode_event_t's CAUSE_*");
static_assert(static_cast<int>(Plausibility::kFrozen) == mode_event_t::PLAUS_FROZEN &&
                  static_cast<int>(Plausibility::kNonFinite) == mode_event_t::PLAUS_NON_FINITE,
              "Plausibility is numbered as mode_event_t's PLAUS_*");

// The flight cycle's mode event (source: the flight software), identity left as it is.
inline void to_lcm(const ModeEvent& e, mode_event_t& m) {
  m.tick = e.change.tick;
  m.source = mode_event_t::SOURCE_FIRMWARE;
  m.from_mode = static_cast<int8_t>(e.change.from);
  m.to_mode = static_cast<int8_t>(e.change.to);
  m.cause = static_cast<int8_t>(e.change.cause);
  m.plausibility = static_cast<int8_t>(e.verdict.what);
  m.channel = static_cast<int8_t>(e.verdict.channel);
}

}  // namespace flexarm
