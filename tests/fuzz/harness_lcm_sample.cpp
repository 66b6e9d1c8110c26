// Fuzz harness: a FLEXARM_SAMPLE message as the firmware receives it. The bytes go to the
// real receive handler LcmLink::on_sample (decode sensor_sample_t, from_lcm, validate_sample,
// counters), on a fresh link, as LCM would deliver them.
// Properties: every message is counted exactly once, as received and as accepted or
// rejected; an accepted sample is finite, of its time stamp, and re-encodes to exactly the
// bytes received; the same message again is rejected (duplicate), and changes nothing.

#include <cstring>

#include "core/control/scenario.hpp"
#include "drivers/lcm/lcm_messages.hpp"
#include "fsw/lcm_link.hpp"
#include "fsw/sample_validation.hpp"
#include "fuzz_target.hpp"

namespace flexarm::fuzz {

bool fuzz_one(const std::uint8_t* data, std::size_t size) {
  if (size > (1u << 16)) return false;  // beyond LCM's own datagram limits
  static LcmBus bus;                    // never opened: the handlers only decode and count
  const double rate_hz = ScenarioParams{}.rate_hz;  // the paper scenario's rate
  LcmLink link(bus, rate_hz);
  const auto n = static_cast<std::uint32_t>(size);
  LcmLink::on_sample(kChannelSample, data, n, &link);
  const LcmLinkStats first = link.stats();
  FUZZ_CHECK(first.samples_received == 1);
  FUZZ_CHECK(first.rejected_samples == 0 || first.rejected_samples == 1);
  FUZZ_CHECK(first.lost_samples == 0 && first.superseded_samples == 0);
  const bool accepted = first.rejected_samples == 0;
  FUZZ_CHECK(accepted == (first.last_tick >= 0));
  if (!accepted) return false;

  // What the controller will see: decoded independently, it is the handler's sample.
  sensor_sample_t m;
  FUZZ_CHECK(m.decode(data, 0, static_cast<int>(n)) == static_cast<int>(n));
  const SensorSample& s = link.sample();
  FUZZ_CHECK(s.tick == m.tick && s.tick == first.last_tick);
  FUZZ_CHECK(all_finite(s));
  FUZZ_CHECK(validate_sample(s, -1, rate_hz) == SampleVerdict::kAccept);
  static std::uint8_t again[1 << 16];
  FUZZ_CHECK(m.getEncodedSize() == static_cast<int>(n));
  FUZZ_CHECK(m.encode(again, 0, static_cast<int>(n)) == static_cast<int>(n));
  FUZZ_CHECK(std::memcmp(again, data, n) == 0);

  // The same message twice: a duplicate, rejected, nothing else changes.
  LcmLink::on_sample(kChannelSample, data, n, &link);
  const LcmLinkStats& second = link.stats();
  FUZZ_CHECK(second.samples_received == 2 && second.rejected_samples == 1);
  FUZZ_CHECK(second.last_tick == first.last_tick && second.lost_samples == 0);
  return true;
}

}  // namespace flexarm::fuzz
