#pragma once
// Who a message comes from (docs/sil.md, "Identity"): every LCM message of the run carries the
// run's id (chosen by the runner, `--run-id`; 0 for processes started by hand) and the boot
// epoch of the process that sent it (drawn at boot, so a restarted process has a new one).
// Receivers count and ignore messages of another run, and their own looped back; a peer's new
// epoch is a restart. Neither enters what the run computes (log_digest leaves both out).

#include <cstdint>

namespace flexarm {

struct RunIdentity {
  std::int64_t run_id = 0;
  std::int32_t epoch = 0;
};

// A fresh boot epoch (init time: reads the OS's random source; never 0).
std::int32_t new_boot_epoch();

template <typename Msg>
void stamp(Msg& m, const RunIdentity& id) {
  m.run_id = id.run_id;
  m.epoch = id.epoch;
}

// The peer a receiver follows: learnt from its first message of this run. A message with
// another epoch is a restart only if it announces one (a process starting: the plant's sample
// of tick 0, the firmware's boot heartbeat); otherwise it is suspect (a corrupted epoch) and
// ignored, so one flipped bit never passes for a restart.
class PeerIdentity {
 public:
  enum class Verdict : std::uint8_t { kPeer, kForeign, kOwn, kRestarted, kSuspect };
  explicit PeerIdentity(const RunIdentity& self) : self_(self) {}
  // The verdict on a message's identity; a restart is reported once, then followed.
  Verdict check(std::int64_t run_id, std::int32_t epoch, bool announces_start = false) {
    if (run_id != self_.run_id) return Verdict::kForeign;
    if (self_.epoch != 0 && epoch == self_.epoch) return Verdict::kOwn;  // 0: no epoch (tests, the harness)
    if (peer_epoch_ == 0) peer_epoch_ = epoch;
    if (epoch == peer_epoch_) return Verdict::kPeer;
    if (!announces_start) return Verdict::kSuspect;
    peer_epoch_ = epoch;
    return Verdict::kRestarted;
  }
  std::int32_t peer_epoch() const { return peer_epoch_; }
  const RunIdentity& self() const { return self_; }

 private:
  RunIdentity self_;
  std::int32_t peer_epoch_ = 0;
};

}  // namespace flexarm
