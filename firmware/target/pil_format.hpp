#pragma once
// The files of the processor-in-the-loop replay (`tools/flexarm pil replay`; its reader and
// writer: tools/flexarm_py/target/replay.py). Little-endian 8-byte words throughout: int64,
// uint64 or IEEE-754 float64.
//
//   samples file:  the policy record: kPolicyMagic, hold_ticks, recover_ticks, freeze_ticks
//                  (int64), then max_abs and max_step of each sensor group in SensorGroup's
//                  order (float64): the run's [safety] (core/cycle/safety_policy.hpp), written
//                  by flexarm_pil_policy (tools/ground) from the run's configuration: 26 words;
//                  then one record per sample: tick (int64), t_s, then the 19 channels of
//                  core/sample_channels.hpp in their order (float64): 21 words
//   commands file: a header: kHeaderMagic, the compiled AVSC gain's design hash, the design
//                  hash of the image's controller parameters (uint64);
//                  one record per sample: tick (int64), t_s, tau_Nm[3], fm_N[2], uj_N
//                  (float64), mode (int64): 9 words;
//                  a trailer: kTrailerMagic, then the Trailer fields (uint64)

#include <cstddef>
#include <cstdint>

#include "core/cycle/safety_policy.hpp"
#include "core/sample_channels.hpp"

namespace flexarm::target::pil {

constexpr std::size_t kPolicyWords = 4 + 2 * kSensorGroups;
constexpr std::size_t kSampleWords = 2 + kSampleChannels;
constexpr std::size_t kCommandWords = 9;
constexpr std::uint64_t kHeaderMagic = 0x314C495058454C46ull;   // "FLEXPIL1"
constexpr std::uint64_t kTrailerMagic = 0x31444E4558454C46ull;  // "FLEXEND1"
constexpr std::uint64_t kPolicyMagic = 0x314C4F5058454C46ull;   // "FLEXPOL1"

struct Trailer {
  std::uint64_t magic = kTrailerMagic;
  std::uint64_t steps = 0;
  std::uint64_t counts_total = 0;      // SysTick counts (kCoreClockHz) inside the steps
  std::uint64_t counts_max = 0;        // of one step
  std::uint64_t counts_min = 0;
  std::uint64_t overruns = 0;          // steps longer than one 1 kHz frame (counted modulo a frame)
  std::uint64_t core_clock_hz = 0;     // the SysTick clock
  std::uint64_t stack_size = 0;        // bytes
  std::uint64_t stack_used = 0;        // high-water mark while stepping, from the top
  std::uint64_t step_stack = 0;        // of those, below the stepping loop's frame
};

// Exit codes of the image (semihosting SYS_EXIT_EXTENDED), with the meanings of every
// program's table (platform/exit_codes.hpp, which the board support may not include;
// tests/py/test_exit_codes.py holds the values equal).
constexpr int kExitOk = 0;
constexpr int kExitBadInput = 2;  // kExitBadConfiguration: no command line, a file that cannot be opened, read or written
constexpr int kExitFault = 9;     // kExitCrashed: an exception the image does not handle (startup.cpp)

}  // namespace flexarm::target::pil
