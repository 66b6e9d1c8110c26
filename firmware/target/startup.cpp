// Startup of the Cortex-M7 image: the vector table, the reset handler (FPU on, .data copied,
// .bss zeroed, the stack painted), the fault handlers. Linker symbols: mps2_an500.ld.

#include <cstdint>

#include "target/board.hpp"
#include "target/pil_format.hpp"

extern "C" {
extern std::uint32_t __data_start[], __data_end[], __data_load[], __bss_start[], __bss_end[];
extern std::uint32_t __stack_top[];

[[noreturn]] void Reset_Handler();
[[noreturn]] void Fault_Handler();
void SysTick_Handler();
}

namespace {

using Handler = void (*)();

// The ARMv7-M exception table: the initial stack pointer, then the 15 system exceptions. No
// peripheral interrupt is enabled, so the table ends there.
struct VectorTable {
  std::uint32_t* initial_sp;
  Handler exceptions[15];
};

constexpr std::uintptr_t kCpacr = 0xE000ED88u;  // Coprocessor Access Control Register
constexpr std::uint32_t kCp10Cp11Full = 0xFu << 20;

}  // namespace

__attribute__((section(".isr_vector"), used)) const VectorTable g_vectors = {
    __stack_top,
    {
        Reset_Handler,    // Reset
        Fault_Handler,    // NMI
        Fault_Handler,    // HardFault
        Fault_Handler,    // MemManage
        Fault_Handler,    // BusFault
        Fault_Handler,    // UsageFault
        nullptr, nullptr, nullptr, nullptr,
        Fault_Handler,    // SVCall
        Fault_Handler,    // DebugMonitor
        nullptr,
        Fault_Handler,    // PendSV
        SysTick_Handler,  // SysTick
    }};

extern "C" void Reset_Handler() {
  // The FPU before anything may touch it: CP10 and CP11 full access, then the barriers.
  *reinterpret_cast<volatile std::uint32_t*>(kCpacr) |= kCp10Cp11Full;
  __asm__ volatile("dsb\n\tisb" ::: "memory");

  const std::uint32_t* src = __data_load;
  for (std::uint32_t* dst = __data_start; dst < __data_end;) *dst++ = *src++;
  for (std::uint32_t* dst = __bss_start; dst < __bss_end;) *dst++ = 0u;

  flexarm::target::stack_paint();  // stack_low_water() reads it back

  target_main();
}

extern "C" void Fault_Handler() {
  flexarm::target::semihosting::write0("flexarm-m7: fault (an exception the image does not handle)\n");
  flexarm::target::semihosting::exit(flexarm::target::pil::kExitFault);
}
