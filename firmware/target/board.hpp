#pragma once
// Board support of the Cortex-M7 image on the MPS2+ AN500 (QEMU mps2-an500): the 1 kHz
// SysTick, its count as the time base, the painted stack, ARM semihosting for the host's
// files. Everything here is board- or debugger-specific; docs/target.md says what a real board
// replaces (the core, firmware/core/, stays as it is).

#include <cstddef>
#include <cstdint>

namespace flexarm::target {

// SysTick runs from the processor clock: 25 MHz SYSCLK on the AN500.
constexpr std::uint32_t kCoreClockHz = 25'000'000u;
constexpr std::uint32_t kTickHz = 1000u;                   // one control frame
constexpr std::uint32_t kCountsPerTick = kCoreClockHz / kTickHz;

// Starts SysTick at kTickHz with its interrupt (the frame counter).
void systick_start();
// The frames begun since systick_start() (SysTick interrupts taken).
std::uint32_t systick_frames();
// The SysTick down-counter: kCountsPerTick - 1 at the start of a frame, 0 at its end.
std::uint32_t systick_value();
// The counts from `from` to `to`, two systick_value()s less than one frame apart.
constexpr std::uint32_t systick_elapsed(std::uint32_t from, std::uint32_t to) {
  return from >= to ? from - to : from + kCountsPerTick - to;
}

// The stack, [stack_bottom, stack_top): painted with kStackPaint at reset.
constexpr std::uint32_t kStackPaint = 0xC5C5C5C5u;
std::uintptr_t stack_top();
std::uintptr_t stack_bottom();
// Paints the stack below the caller's frame (at reset, and again before a measured section).
void stack_paint();
// Lowest address below which the paint is intact: the stack's high-water mark.
std::uintptr_t stack_low_water();
// The current stack pointer.
std::uintptr_t stack_pointer();

// ARM semihosting (the debugger's, here QEMU's, host file system and exit).
namespace semihosting {
enum class Mode : std::uint32_t { kReadBinary = 1, kWriteBinary = 5 };
int open(const char* path, Mode mode);  // the handle, or -1
bool read_exact(int handle, void* buf, std::size_t n, std::size_t& got);  // false: a host error
bool write_all(int handle, const void* buf, std::size_t n);
void close(int handle);
void write0(const char* text);  // to the host's console
// The command line the host passed (QEMU: -semihosting-config ...,arg=A,arg=B gives "A B").
bool command_line(char* buf, std::size_t size);
[[noreturn]] void exit(int code);
}  // namespace semihosting

}  // namespace flexarm::target

// The application entry, called by the reset handler once RAM and the FPU are set up.
[[noreturn]] void target_main();
