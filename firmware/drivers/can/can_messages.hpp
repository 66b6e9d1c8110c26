#pragma once
// SensorSample and ActuatorCommand as the frames of the arm's CAN nodes, packed and unpacked
// with the C code that cantools generates from the DBC files (flexarm.dbc: CAN FD, 1 kHz;
// flexarm_classic.dbc: classical CAN, 250 Hz), E2E-protected (e2e.hpp). docs/can.md has the
// frames, the signal encodings and their quantization.
//
// The cycle (CANopen style): the flight computer sends SYNC k; every sensor node answers with
// its state at t_k (pack_sample: all node frames of one sample, as the SIL plant emulates all
// nodes); the flight computer collects them (SampleAssembler), computes command k and sends it
// (pack_command); the actuator nodes collect it (CommandAssembler) and hold it over
// [t_k, t_k+1). t_s is not transmitted: it is tick / rate at the receiver, as in the firmware.
// FD frames carry the low 16 bits of their tick (TickLow), so a frame of another tick is
// recognized; classical frames are attributed to the tick of the last SYNC.
//
// FD: every physical value is an IEEE float32 (relative error <= 2^-24, NaN and Inf carried).
// Classical: scaled integers; a value outside its DBC range is clamped (Status bit 0), a
// non-finite value is sent as 0 with Status bit 1 and the receiver restores NaN for the whole
// frame, so that the firmware's finite check still rejects the sample.
// Nothing here allocates.

#include <cstddef>
#include <cstdint>

#include "core/interfaces.hpp"
#include "drivers/can/can_frame.hpp"
#include "drivers/can/can_profile.hpp"
#include "drivers/can/e2e.hpp"
#include "flexarm_can_dbc.hpp"  // generated from the DBC files: ids, frame and signal metadata

namespace flexarm::can {

enum class Profile : std::uint8_t { kFd, kClassic };
const ProfileSpec& profile_spec(Profile p);
const char* to_string(Profile p);
bool parse_profile(const char* name, Profile& out);  // "fd" or "classic"

// CANopen-style node ids, the NodeIds of the DBC (kFc = 1, kJd1..3, kBase, kSgu, kPiezo, kGrip =
// 8): heartbeat COB-ID dbc::kHeartbeatBase + id, state and command frames one of
// dbc::kPdoFunctionCodes + id.
using Node = dbc::Node;
inline constexpr std::uint32_t heartbeat_id(Node n) { return dbc::kHeartbeatBase + static_cast<std::uint32_t>(n); }
enum class NmtState : std::uint8_t { kBootUp = 0, kStopped = 4, kOperational = 5, kPreOperational = 127 };
// kTickDone: lockstep SIL only, EGSE's "the emulated nodes have answered SYNC k" (ends the
// flight computer's wait for tick k deterministically, whatever frames were lost).
enum class RunCommand : std::uint8_t { kStart = 0, kStop = 1, kTickDone = 2 };

// Status bits of node and command frames (Status signal).
inline constexpr std::uint8_t kStatusClamped = 0x1;    // a value was clamped to its signal range (classical)
inline constexpr std::uint8_t kStatusNonFinite = 0x2;  // a value was NaN/Inf, sent as 0 (classical)

inline constexpr std::size_t kMaxSampleFrames = dbc::kMaxSampleFrames;    // FD 6, classical 10
inline constexpr std::size_t kMaxCommandFrames = dbc::kMaxCommandFrames;  // FD 1, classical 3
std::size_t sample_frame_count(Profile p);
std::size_t command_frame_count(Profile p);
// Id of the i-th node frame of a sample / command (i < *_frame_count).
std::uint32_t sample_frame_id(Profile p, std::size_t i);
std::uint32_t command_frame_id(Profile p, std::size_t i);

// E2E transmit state of one sender: a rolling counter per frame id of the profile.
class E2eTx {
 public:
  explicit E2eTx(Profile p);
  // Stamps counter and CRC into f; false if f.id is not a frame of the profile or its length differs.
  bool protect(CanFrame& f);
  Profile profile() const { return profile_; }

 private:
  Profile profile_;
  E2eSender senders_[kMaxProfileFrames];
};

// E2E receive state for every frame id of a profile (SYNC, heartbeats, run control, ...).
class E2eRx {
 public:
  explicit E2eRx(Profile p, std::int64_t max_age_ticks = 1);
  // E2E verdict of a frame received during tick; *known = false (and kWrongLength) for ids
  // that are not frames of the profile.
  E2eVerdict check(const CanFrame& f, std::int64_t tick, bool* known = nullptr);
  E2eReceiver* receiver(std::uint32_t id);
  std::uint64_t unknown_ids() const { return unknown_; }
  E2eCounters totals() const;

 private:
  Profile profile_;
  E2eReceiver rx_[kMaxProfileFrames];
  std::uint64_t unknown_ = 0;
};

// --- transmit --------------------------------------------------------------------------------

// The node frames of sample s (tick s.tick), E2E-protected: FD JD1..3_STATE, BASE_STATE,
// SGU_STATE, GRIP_STATE; classical JD1..3_STATE, BASE_POS/ATT/VEL, SGU_ETA/RATE, GRIP_STATE/HOOK.
// Returns the number of frames written, 0 if cap is too small.
std::size_t pack_sample(Profile p, const SensorSample& s, E2eTx& tx, CanFrame* out, std::size_t cap);
// The command frames of c (tick c.tick): FD ACT_CMD; classical CMD_TAU12, CMD_TAU3_UJ, CMD_FM.
std::size_t pack_command(Profile p, const ActuatorCommand& c, E2eTx& tx, CanFrame* out, std::size_t cap);
// SYNC k (0 <= tick < 2^32), a heartbeat, run control. False if a value does not fit.
bool pack_sync(Profile p, std::int64_t tick, E2eTx& tx, CanFrame& out);
bool pack_heartbeat(Profile p, Node node, NmtState state, std::uint8_t status, E2eTx& tx, CanFrame& out);
// token: the run's identity in the handshake (run_token of the run id; 0 for runs by hand).
bool pack_run_control(Profile p, RunCommand cmd, std::int64_t tick, E2eTx& tx, CanFrame& out, std::uint8_t token = 0);

// --- receive ---------------------------------------------------------------------------------

// Field decoders of the frames above (no E2E check: see E2eRx); false if f is not such a frame.
bool unpack_sync(Profile p, const CanFrame& f, std::int64_t& tick);
bool unpack_heartbeat(Profile p, const CanFrame& f, Node& node, NmtState& state, std::uint8_t& status);
bool unpack_run_control(Profile p, const CanFrame& f, RunCommand& cmd, std::int64_t& tick,
                        std::uint8_t* token = nullptr);
// The 8 bits of a run id RUN_CONTROL carries (all of its bytes folded): a frame of another run
// is refused unless its token collides (1 in 256; the E2E counter and the tick checks remain).
constexpr std::uint8_t run_token(std::int64_t run_id) {
  std::uint64_t v = static_cast<std::uint64_t>(run_id);
  std::uint8_t t = 0;
  for (int i = 0; i < 8; ++i, v >>= 8) t = static_cast<std::uint8_t>(t ^ (v & 0xFFu));
  return t;
}

enum class RxResult : std::uint8_t {
  kAccepted,     // E2E ok, of the current tick: stored
  kE2eRejected,  // failed the E2E check (the verdict: last_verdict())
  kWrongTick,    // E2E ok, but its TickLow is not the current tick's (FD): not used
  kNoTick,       // no tick begun yet (no SYNC): not used
  kNotMine,      // not a frame this assembler collects
};

struct AssemblerCounters {
  std::uint64_t accepted = 0;
  std::uint64_t e2e_rejected = 0;
  std::uint64_t wrong_tick = 0;
  std::uint64_t no_tick = 0;
  std::uint64_t clamped = 0;     // accepted frames with Status bit 0 (classical)
  std::uint64_t non_finite = 0;  // accepted frames with Status bit 1: their values are NaN
  std::uint64_t completed = 0;   // ticks whose every frame was accepted
};

// What SampleAssembler and CommandAssembler share: collects the frames of one tick into a T
// (SensorSample or ActuatorCommand, at most MaxFrames frames), each E2E-checked by its own
// receiver. Instantiated in can_messages.cpp for the two types below only.
template <typename T, std::size_t MaxFrames>
class FrameAssembler {
 public:
  // SYNC k was sent / received: collect the frames of tick k. The value restarts from zero, or
  // with keep_values keeps the fields of frames not (yet) received this tick: their last
  // accepted data, whose age data_tick(i) gives.
  void begin_tick(std::int64_t tick, bool keep_values = false);
  RxResult accept(const CanFrame& f);
  bool complete() const { return tick_ >= 0 && have_ == all_; }
  std::uint32_t missing_mask() const { return all_ & ~have_; }  // bit i: the i-th frame (*_frame_id(p, i))
  E2eVerdict last_verdict() const { return last_verdict_; }
  const AssemblerCounters& counters() const { return counters_; }
  const E2eReceiver& receiver(std::size_t i) const { return rx_[i]; }
  // Tick of the last frame i whose data the assembler took (E2E ok and of its tick), -1 if
  // none: the age of the data it holds. (The receiver's last_ok_tick() also counts frames that
  // passed E2E but were of another tick, whose data was not used.)
  std::int64_t data_tick(std::size_t i) const { return data_tick_[i]; }
  std::size_t frame_count() const { return n_; }
  // E2E staleness of every frame at tick (counted by the receivers): frames that are stale.
  std::size_t check_fresh(std::int64_t tick);
  // The sender restarted (its run begins again, its E2E counters from zero): nothing it sent
  // before is held (no value, no age) and its next frame of each id is taken as a first one.
  // The counters stay.
  void forget_sender();

 protected:
  // rate_hz: control rate for t_s = tick / rate_hz; max_age_ticks: E2E staleness bound.
  FrameAssembler(Profile p, double rate_hz, std::int64_t max_age_ticks);
  const T& value() const { return value_; }

 private:
  Profile profile_;
  double rate_hz_;
  std::size_t n_;
  std::int64_t tick_ = -1;
  std::uint32_t all_;
  std::uint32_t have_ = 0;
  T value_{};
  E2eReceiver rx_[MaxFrames];
  std::int64_t data_tick_[MaxFrames];
  E2eVerdict last_verdict_ = E2eVerdict::kOk;
  AssemblerCounters counters_{};
};
extern template class FrameAssembler<SensorSample, kMaxSampleFrames>;
extern template class FrameAssembler<ActuatorCommand, kMaxCommandFrames>;

// Collects the node frames of one tick into a SensorSample (the flight computer's side).
class SampleAssembler : public FrameAssembler<SensorSample, kMaxSampleFrames> {
 public:
  SampleAssembler(Profile p, double rate_hz, std::int64_t max_age_ticks = 1)
      : FrameAssembler(p, rate_hz, max_age_ticks) {}
  const SensorSample& sample() const { return value(); }
};

// Collects the command frames of one tick into an ActuatorCommand (the actuator nodes' side).
// mode: kSafe if any frame of the tick says SAFE (or an undefined mode).
class CommandAssembler : public FrameAssembler<ActuatorCommand, kMaxCommandFrames> {
 public:
  CommandAssembler(Profile p, double rate_hz, std::int64_t max_age_ticks = 1)
      : FrameAssembler(p, rate_hz, max_age_ticks) {}
  const ActuatorCommand& command() const { return value(); }
};

}  // namespace flexarm::can
