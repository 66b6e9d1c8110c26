#pragma once
// The flight cycle's seam as records of little-endian 8-byte words (int64, uint64 or IEEE-754
// float64): what a host hands a cycle that runs elsewhere (the Cortex-M7 image under QEMU,
// fsw/image_cycle.hpp; `pil replay`'s files, target/pil_format.hpp) and what comes back. One
// codec, used by both ends, so the two cannot drift: a cycle driven through these records gives
// the bits the in-process cycle gives.
//
//   policy record (kPolicyWords): kPolicyMagic, hold_ticks, recover_ticks, freeze_ticks, then
//       max_abs and max_step of each sensor group in SensorGroup's order: the run's [safety].
//   maneuver record (kManeuverWords), right after the policy: kManeuverMagic, the segment count
//       (0: the paper's circle), then kMaxSegments segments of kSegmentWords (kind, start_s,
//       duration_s, from[3], to[3], omega_rad_s, blend_s; unused ones zero): the run's
//       [[scenario.segment]] (core/control/scenario.hpp).
//   input record (kInputWords): the operation (Op), then for kStep the CycleInput: tick, data
//       (CycleInput::Data), age.complete, age.oldest_tick, age.peer_lost, peer_restarted, the
//       sample's tick and t_s, its 19 channels in core/sample_channels.hpp's order; for kRestart
//       the tick; for kSetPolicy hold_ticks in the tick's word, recover_ticks in oldest_tick's.
//   output record (kOutputWords), after every operation: the command (tick, t_s, tau_Nm[3],
//       fm_N[2], uj_N, its ActuatorMode: the kCommandWords of `pil replay`'s comparison), then
//       command_out, the output's mode, the cycle's mode, the event count, two events (tick,
//       from, to, cause, verdict, channel), the verdict and its channel, controller_ran, the
//       controller's own command (kCommandWords), the controller's telemetry record, the mode
//       manager's and the sample monitor's counters (their visit_fields order).
// Freestanding: no I/O, no allocation.

#include <cstddef>
#include <cstdint>

#include "core/cycle/flight_cycle.hpp"

namespace flexarm::cycle_records {

using Word = std::uint64_t;

enum class Op : std::uint64_t { kStep = 1, kRestart = 2, kBootSafe = 3, kSetPolicy = 4 };

constexpr Word kPolicyMagic = 0x314C4F5058454C46ull;  // "FLEXPOL1"
constexpr std::size_t kPolicyWords = 26;
static_assert(kPolicyWords == 4 + 2 * kSensorGroups, "the policy record's layout");

constexpr Word kManeuverMagic = 0x314E414D58454C46ull;  // "FLEXMAN1"
constexpr std::size_t kSegmentWords = 11;
constexpr std::size_t kManeuverWords = 2 + kMaxSegments * kSegmentWords;

constexpr std::size_t kInputHeadWords = 9;  // op ... the sample's t_s
constexpr std::size_t kInputWords = 28;
static_assert(kInputWords == kInputHeadWords + kSampleChannels, "the input record's layout");

constexpr std::size_t kCommandWords = 9;
constexpr std::size_t kEventWords = 6;
constexpr std::size_t kTelemetryWords = 32;
constexpr std::size_t kModeStatsWords = 10;
constexpr std::size_t kMonitorStatsWords = 5;
// Offsets in the output record.
constexpr std::size_t kOutCommandOut = kCommandWords;
constexpr std::size_t kOutMode = kOutCommandOut + 1;
constexpr std::size_t kOutCycleMode = kOutMode + 1;
constexpr std::size_t kOutEventCount = kOutCycleMode + 1;
constexpr std::size_t kOutEvents = kOutEventCount + 1;
constexpr std::size_t kOutVerdict = kOutEvents + 2 * kEventWords;
constexpr std::size_t kOutControllerRan = kOutVerdict + 2;
constexpr std::size_t kOutControllerCommand = kOutControllerRan + 1;
constexpr std::size_t kOutTelemetry = kOutControllerCommand + kCommandWords;
constexpr std::size_t kOutModeStats = kOutTelemetry + kTelemetryWords;
constexpr std::size_t kOutMonitorStats = kOutModeStats + kModeStatsWords;
constexpr std::size_t kOutputWords = 84;
static_assert(kOutputWords == kOutMonitorStats + kMonitorStatsWords, "the output record's layout");

// Everything an output record carries, decoded.
struct CycleRecord {
  CycleOutput output;
  Mode mode = Mode::kNormal;  // the cycle's (after a boot in the safe state, before any step)
  ActuatorCommand controller_command;
  ControllerTelemetry telemetry;
  ModeStats mode_stats;
  MonitorStats monitor_stats;
};

void encode_policy(const SafetyPolicy& p, Word (&w)[kPolicyWords]);
// False if w is not a policy record, or not a valid policy.
bool decode_policy(const Word (&w)[kPolicyWords], SafetyPolicy& p);

void encode_maneuver(const Maneuver& m, Word (&w)[kManeuverWords]);
// False if w is not a maneuver record, or its count, a kind or a number is out of range.
bool decode_maneuver(const Word (&w)[kManeuverWords], Maneuver& m);

void encode_input(Op op, const CycleInput& in, Word (&w)[kInputWords]);
void encode_set_policy(std::int64_t hold_ticks, std::int64_t recover_ticks, Word (&w)[kInputWords]);
// False for an unknown operation or an out-of-range enumerator.
bool decode_input(const Word (&w)[kInputWords], Op& op, CycleInput& in);

// The cycle's state after an operation (its output, mode, records and counters).
void encode_output(const FlightCycle& cycle, Word (&w)[kOutputWords]);
// False for an out-of-range enumerator or event count.
bool decode_output(const Word (&w)[kOutputWords], CycleRecord& r);

}  // namespace flexarm::cycle_records
