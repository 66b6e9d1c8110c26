#pragma once
// The files of the processor-in-the-loop image (`tools/flexarm pil replay` writes and reads them
// as files: tools/flexarm_py/target/replay.py; `flexarm_firmware --cycle-image` as named pipes:
// fsw/image_cycle.hpp). Little-endian 8-byte words throughout: int64, uint64 or IEEE-754 float64.
// The records are the flight cycle's seam (core/cycle/cycle_records.hpp):
//
//   samples file:  the policy record (the run's [safety], written by flexarm_pil_policy in
//                  tools/ground from the run's configuration, or by the firmware), then one
//                  input record per operation (a tick's input, a restart, a boot in the safe state)
//   commands file: a header: kHeaderMagic, the compiled AVSC gain's design hash, the design
//                  hash of the image's controller parameters (uint64), the input and the output
//                  records' sizes in words; one output record per input record; a trailer:
//                  kTrailerMagic, then the Trailer fields (uint64)

#include <cstddef>
#include <cstdint>

#include "core/cycle/cycle_records.hpp"

namespace flexarm::target::pil {

constexpr std::size_t kHeaderWords = 5;
constexpr std::uint64_t kHeaderMagic = 0x314C495058454C46ull;   // "FLEXPIL1"
constexpr std::uint64_t kTrailerMagic = 0x31444E4558454C46ull;  // "FLEXEND1"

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
