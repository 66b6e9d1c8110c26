#include "target/board.hpp"

extern "C" {
extern std::uint32_t __stack_top[], __stack_bottom[];
void SysTick_Handler();
}

namespace flexarm::target {
namespace {

struct SysTickRegs {
  std::uint32_t csr, rvr, cvr, calib;
};
constexpr std::uintptr_t kSysTick = 0xE000E010u;
constexpr std::uint32_t kCsrEnable = 1u, kCsrTickInt = 2u, kCsrProcessorClock = 4u;

volatile SysTickRegs& systick() { return *reinterpret_cast<volatile SysTickRegs*>(kSysTick); }

volatile std::uint32_t g_frames = 0;  // SysTick interrupts taken since systick_start()

// Semihosting operations (ARM "Semihosting for AArch32 and AArch64", version 2).
enum Op : std::uint32_t {
  kSysOpen = 0x01, kSysClose = 0x02, kSysWrite0 = 0x04, kSysWrite = 0x05, kSysRead = 0x06,
  kSysGetCmdline = 0x15, kSysExitExtended = 0x20,
};
constexpr std::uint32_t kAdpStoppedApplicationExit = 0x20026u;

std::int32_t semihost(Op op, const void* arg) {
  register std::uint32_t r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return static_cast<std::int32_t>(r0);
}

std::uint32_t word(const void* p) { return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(p)); }

std::uint32_t length(const char* s) {
  std::uint32_t n = 0;
  while (s[n] != '\0') ++n;
  return n;
}

}  // namespace

void systick_start() {
  g_frames = 0;
  systick().rvr = kCountsPerTick - 1u;
  systick().cvr = 0u;
  systick().csr = kCsrEnable | kCsrTickInt | kCsrProcessorClock;
}

std::uint32_t systick_frames() { return g_frames; }

std::uint32_t systick_value() { return systick().cvr; }

std::uintptr_t stack_top() { return reinterpret_cast<std::uintptr_t>(__stack_top); }
std::uintptr_t stack_bottom() { return reinterpret_cast<std::uintptr_t>(__stack_bottom); }

void stack_paint() {
  const std::uintptr_t sp = stack_pointer();
  for (volatile std::uint32_t* w = __stack_bottom; reinterpret_cast<std::uintptr_t>(w) < sp;) *w++ = kStackPaint;
}

std::uintptr_t stack_low_water() {
  const volatile std::uint32_t* w = __stack_bottom;
  while (reinterpret_cast<std::uintptr_t>(w) < stack_top() && *w == kStackPaint) ++w;
  return reinterpret_cast<std::uintptr_t>(w);
}

std::uintptr_t stack_pointer() {
  std::uintptr_t sp = 0;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  return sp;
}

namespace semihosting {

int open(const char* path, Mode mode) {
  const std::uint32_t block[3] = {word(path), static_cast<std::uint32_t>(mode), length(path)};
  return semihost(kSysOpen, block);
}

bool read_exact(int handle, void* buf, std::size_t n, std::size_t& got) {
  const std::uint32_t block[3] = {static_cast<std::uint32_t>(handle), word(buf), static_cast<std::uint32_t>(n)};
  const std::int32_t not_read = semihost(kSysRead, block);  // the bytes not read: n at the end of the file
  if (not_read < 0 || static_cast<std::size_t>(not_read) > n) return false;
  got = n - static_cast<std::size_t>(not_read);
  return true;
}

bool write_all(int handle, const void* buf, std::size_t n) {
  const std::uint32_t block[3] = {static_cast<std::uint32_t>(handle), word(buf), static_cast<std::uint32_t>(n)};
  return semihost(kSysWrite, block) == 0;  // the bytes not written
}

void close(int handle) {
  const std::uint32_t block[1] = {static_cast<std::uint32_t>(handle)};
  semihost(kSysClose, block);
}

void write0(const char* text) { semihost(kSysWrite0, text); }

bool command_line(char* buf, std::size_t size) {
  std::uint32_t block[2] = {word(buf), static_cast<std::uint32_t>(size)};
  return semihost(kSysGetCmdline, block) == 0;
}

void exit(int code) {
  const std::uint32_t block[2] = {kAdpStoppedApplicationExit, static_cast<std::uint32_t>(code)};
  semihost(kSysExitExtended, block);
  for (;;) {
  }
}

}  // namespace semihosting
}  // namespace flexarm::target

extern "C" void SysTick_Handler() { flexarm::target::g_frames = flexarm::target::g_frames + 1u; }
