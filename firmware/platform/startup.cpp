// Cortex-M startup for the example firmware (mps2.ld): vector table, Reset_Handler, fault handlers.
// No newlib crt0 (linked with -nostartfiles): Reset_Handler enables the FPU when the code uses it,
// copies .data, zeroes .bss, paints the stack, runs the .preinit_array/.init_array constructors
// itself and passes main's return value to underfoot_fw_exit. Destructors of static objects never
// run (__aeabi_atexit below registers nothing, so no atexit table is linked either).
// Builds for ARMv7E-M (cortex-m4, hard float) and ARMv6-M (cortex-m0plus, Thumb-1 only).
#include <cstddef>
#include <cstdint>

#include "platform.hpp"

using Handler = void (*)();

// Symbols of mps2.ld. Declared as arrays of words so no pointer cast raises the alignment.
extern "C" {
// NOLINTBEGIN(bugprone-reserved-identifier)
extern std::uint32_t __stack_top[];
extern std::uint32_t __stack_limit[];
extern std::uint32_t __data_start__[];
extern std::uint32_t __data_end__[];
extern const std::uint32_t __data_load__[];
extern std::uint32_t __bss_start__[];
extern std::uint32_t __bss_end__[];
extern const Handler __preinit_array_start[];
extern const Handler __preinit_array_end[];
extern const Handler __init_array_start[];
extern const Handler __init_array_end[];
// NOLINTEND(bugprone-reserved-identifier)

void Reset_Handler();
void Default_Handler();
void NMI_Handler();
void HardFault_Handler();
void MemManage_Handler();
void BusFault_Handler();
void UsageFault_Handler();
void SVC_Handler();
void DebugMon_Handler();
void PendSV_Handler();
void SysTick_Handler();
int __aeabi_atexit(void* object, void (*destructor)(void*), void* dso_handle);
}

// main itself, under another name: ISO C++ forbids calling ::main (-Wpedantic).
extern "C" int underfoot_app_main() __asm__("main");

namespace {

std::size_t Words(const void* begin, const void* end) {
  return (reinterpret_cast<std::uintptr_t>(end) - reinterpret_cast<std::uintptr_t>(begin)) / 4U;
}

std::uintptr_t StackPointer() {
  std::uintptr_t sp = 0;
  __asm__ volatile("mov %0, sp" : "=r"(sp));  // MOV from a high register: valid Thumb-1
  return sp;
}

void RunConstructors(const Handler* begin, const Handler* end) {
  const std::size_t n = static_cast<std::size_t>(end - begin);
  for (std::size_t i = 0; i < n; ++i) begin[i]();
}

}  // namespace

// Fault and unexpected-interrupt handler: "FAULT <ipsr>\n" straight to the sink (the line buffer may
// be half full or be what faulted), then exit code 3. IPSR 2 = NMI, 3 = HardFault, 16+n = IRQ n.
extern "C" void Default_Handler() {
  std::uint32_t ipsr = 0;
  __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
  char line[24] = "FAULT ";
  std::size_t n = 6;
  n += underfoot::fw::detail::FormatUint(line + n, ipsr);
  line[n++] = '\n';
  line[n] = '\0';
  underfoot::fw::detail::SinkWrite(line, n);
  underfoot::fw::detail::SinkExit(3);
}

extern "C" void HardFault_Handler() { Default_Handler(); }

// The other exceptions are weak: a firmware defines e.g. SysTick_Handler to take it over.
#define UNDERFOOT_WEAK_HANDLER __attribute__((weak, alias("Default_Handler")))
extern "C" void NMI_Handler() UNDERFOOT_WEAK_HANDLER;
extern "C" void MemManage_Handler() UNDERFOOT_WEAK_HANDLER;
extern "C" void BusFault_Handler() UNDERFOOT_WEAK_HANDLER;
extern "C" void UsageFault_Handler() UNDERFOOT_WEAK_HANDLER;
extern "C" void SVC_Handler() UNDERFOOT_WEAK_HANDLER;
extern "C" void DebugMon_Handler() UNDERFOOT_WEAK_HANDLER;
extern "C" void PendSV_Handler() UNDERFOOT_WEAK_HANDLER;
extern "C" void SysTick_Handler() UNDERFOOT_WEAK_HANDLER;
#undef UNDERFOOT_WEAK_HANDLER

// Static objects' destructors are never run on the target: register nothing. Without this,
// libsupc++'s __aeabi_atexit links newlib's atexit table for every static object with a destructor.
extern "C" int __aeabi_atexit(void* /*object*/, void (* /*destructor*/)(void*), void* /*dso_handle*/) { return 0; }
extern "C" {
void* __dso_handle = nullptr;  // NOLINT(bugprone-reserved-identifier): normally from crtbegin.o
}

extern "C" void Reset_Handler() {
#if defined(__ARM_FP)
  // CP10 and CP11 full access (CPACR bits 20-23) before the first floating-point instruction.
  volatile std::uint32_t& cpacr = *reinterpret_cast<volatile std::uint32_t*>(0xE000ED88U);
  cpacr = cpacr | (0xFU << 20);
  __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
  const std::size_t data_words = Words(__data_start__, __data_end__);
  for (std::size_t i = 0; i < data_words; ++i) __data_start__[i] = __data_load__[i];
  const std::size_t bss_words = Words(__bss_start__, __bss_end__);
  for (std::size_t i = 0; i < bss_words; ++i) __bss_start__[i] = 0U;

  // Paint the free stack up to 256 bytes below this frame; StackBytesUsed() later finds the
  // deepest word that no longer holds the pattern.
  const std::uintptr_t paint_end = (StackPointer() - 256U) & ~std::uintptr_t{3};
  const auto limit = reinterpret_cast<std::uintptr_t>(__stack_limit);
  const std::size_t paint_words = paint_end > limit ? (paint_end - limit) / 4U : 0U;
  volatile std::uint32_t* const stack = __stack_limit;
  for (std::size_t i = 0; i < paint_words; ++i) stack[i] = underfoot::fw::detail::kStackPaint;
  underfoot::fw::detail::g_stack_paint_end = paint_end;

  RunConstructors(__preinit_array_start, __preinit_array_end);
  RunConstructors(__init_array_start, __init_array_end);
  underfoot_fw_exit(underfoot_app_main());
}

// Cortex-M vector table at address 0: the initial stack pointer, the 15 system exception vectors
// (0 = reserved; MemManage, BusFault, UsageFault and DebugMon are reserved on ARMv6-M and never
// taken there), then 32 external interrupts, all to Default_Handler.
struct VectorTable {
  const void* initial_sp;
  Handler exceptions[15];
  Handler interrupts[32];
};

extern "C" {
// NOLINTNEXTLINE(bugprone-reserved-identifier)
extern const VectorTable g_underfoot_vectors;
__attribute__((section(".isr_vector"), used)) constinit const VectorTable g_underfoot_vectors = {
    __stack_top,
    {Reset_Handler, NMI_Handler, HardFault_Handler, MemManage_Handler, BusFault_Handler, UsageFault_Handler, nullptr,
     nullptr, nullptr, nullptr, SVC_Handler, DebugMon_Handler, nullptr, PendSV_Handler, SysTick_Handler},
    {Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
     Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
     Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
     Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
     Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
     Default_Handler, Default_Handler},
};
}
