// Fuzz harness: a FLEXARM_SAMPLE message as the firmware receives it. The bytes go to the
// real receive handler LcmLink::on_sample (E2E CRC, decode sensor_sample_t, identity,
// from_lcm, sequence checks, counters), on a fresh link, as LCM would deliver them: once as
// they are (so the CRC path is fuzzed) and once sealed with a valid CRC (so the fuzzer gets
// past it, as faults.md says it must), then the sample monitor on what was accepted.
// Properties: every message is counted exactly once, as received and as accepted or
// rejected; unsealed bytes pass only with a valid CRC; an accepted sample is of its time
// stamp and re-encodes to exactly the bytes received; what the monitor calls good is finite
// and within its limits; the same message again is rejected (duplicate), and changes nothing.

#include <cmath>
#include <cstring>

#include "core/control/scenario.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "drivers/lcm/message_crc.hpp"
#include "core/cycle/sample_monitor.hpp"
#include "fsw/lcm_link.hpp"
#include "fsw/sample_validation.hpp"
#include "fuzz_target.hpp"

namespace flexarm::fuzz {

bool fuzz_one(const std::uint8_t* raw, std::size_t size) {
  if (size > (1u << 16)) return false;  // beyond LCM's own datagram limits
  static LcmBus bus;                    // never opened: the handlers only decode and count
  const double rate_hz = ScenarioParams{}.rate_hz;  // the paper scenario's rate
  const auto n = static_cast<std::uint32_t>(size);
  {
    LcmLink as_is(bus, rate_hz);
    LcmLink::on_sample(kChannelSample, raw, n, &as_is);
    FUZZ_CHECK(as_is.stats().rejected_samples == 1 || message_crc_ok(raw, static_cast<int>(n)));
  }
  static std::uint8_t data[1 << 16];
  std::memcpy(data, raw, size);
  if (n > static_cast<std::uint32_t>(kCrcBytes)) write_message_crc(data, static_cast<int>(n));
  LcmLink link(bus, rate_hz);
  LcmLink::on_sample(kChannelSample, data, n, &link);
  const LcmLinkStats first = link.stats();
  FUZZ_CHECK(first.samples_received == 1);
  FUZZ_CHECK(first.rejected_samples == 0 || first.rejected_samples == 1);
  FUZZ_CHECK(first.lost_samples == 0 && first.superseded_samples == 0);
  const bool accepted = first.rejected_samples == 0;
  FUZZ_CHECK(accepted == (first.last_tick >= 0));
  if (!accepted) return false;

  // What the controller will see: decoded independently, it is the handler's sample.
  sensor_sample_t m{};
  FUZZ_CHECK(m.decode(data, 0, static_cast<int>(n)) == static_cast<int>(n));
  const SensorSample& s = link.sample();
  FUZZ_CHECK(s.tick == m.tick && s.tick == first.last_tick);
  FUZZ_CHECK(check_sequence(s, -1, rate_hz) == SampleVerdict::kAccept);
  const SafetyPolicy safety;
  SampleMonitor monitor(safety, rate_hz);
  if (monitor.check(s).good()) {
    FUZZ_CHECK(all_finite(s));
    for (int c = 0; c < kSampleChannels; ++c) FUZZ_CHECK(std::fabs(sample_channel(s, c)) < 1e9);
  }
  static std::uint8_t again[1 << 16];
  FUZZ_CHECK(m.getEncodedSize() == static_cast<int>(n));
  FUZZ_CHECK(m.encode(again, 0, static_cast<int>(n)) == static_cast<int>(n));
  FUZZ_CHECK(std::memcmp(again, data, n) == 0);

  // The same message twice. Lockstep: a copy (the plant's retransmission), counted, not a
  // second sample; nothing is answered (no command was sent) and nothing else changes.
  LcmLink::on_sample(kChannelSample, data, n, &link);
  const LcmLinkStats& second = link.stats();
  FUZZ_CHECK(second.samples_received == 1 && second.duplicate_samples == 1 && second.rejected_samples == 0);
  FUZZ_CHECK(second.last_tick == first.last_tick && second.lost_samples == 0 && second.commands_resent == 0);
  // Real time: a duplicate, rejected.
  LcmLink rt(bus, rate_hz, 2.0, RunIdentity{}, /*lockstep=*/false);
  LcmLink::on_sample(kChannelSample, data, n, &rt);
  LcmLink::on_sample(kChannelSample, data, n, &rt);
  FUZZ_CHECK(rt.stats().samples_received == 2 && rt.stats().rejected_samples == 1 && rt.stats().duplicate_samples == 0);
  return true;
}

}  // namespace flexarm::fuzz
