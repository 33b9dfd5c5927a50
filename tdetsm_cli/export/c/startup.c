/* The start-up of the test program on qemu-system-arm's MPS2 boards (mps2.ld has the memory):
   the vector table, the reset handler, which enables the FPU and enters newlib's rdimon crt0
   (_start: .bss, semihosting I/O, argv, main, exit), and the clock test_law.c reads.

   The clock: the SysTick on the processor clock, 25 MHz on both boards, in QEMU's virtual
   time, which qemu-system-arm -icount shift=0 (make test's command) advances by 1 ns an
   instruction.  A tick is then 40 executed instructions (1e9 / td_tick_rate()): test_law's
   "ticks per step" times 40 is instructions per step, the mean resolved below a tick by the
   steps' varying phase, the most rounded up to a tick.  They include the calls' own, 22 to
   27 instructions (law_step's arguments, and td_ticks' after and before its read).  Between
   two td_ticks() at most 2^24 ticks, 0.67 s (the counter's wrap is undone by the modular
   difference).  No interrupt: nothing but the code measured runs in between. */
#include <stdint.h>

#define REG(address) (*(volatile uint32_t*)(address))
#define CPACR REG(0xE000ED88u) /* coprocessor access: CP10, CP11 are the FPU */
#define SYST_CSR REG(0xE000E010u)
#define SYST_RVR REG(0xE000E014u)
#define SYST_CVR REG(0xE000E018u)
#define CFSR REG(0xE000ED28u) /* configurable fault status */
#define HFSR REG(0xE000ED2Cu) /* hard fault status */
#define SYSTICK_HZ 25e6       /* the boards' processor clock in QEMU (hw/arm/mps2.c) */

extern uint32_t __stack[], __data_start__[], __data_end__[], __data_load__[]; /* mps2.ld */
void _start(void);                                                            /* crt0 */

void Reset_Handler(void);
void _stack_init(void);
void td_fault(void);
void td_fault_report(const uint32_t* frame);
unsigned long td_ticks(void);
double td_tick_rate(void);

typedef union {
  void (*handler)(void);
  uint32_t* stack;
} td_vector;

/* The core's exceptions; no peripheral interrupt is enabled.  Any fault ends the run. */
__attribute__((section(".vectors"), used)) static const td_vector vectors[16] = {
    {.stack = __stack},    {.handler = Reset_Handler},
    {.handler = td_fault}, /* NMI */
    {.handler = td_fault}, {.handler = td_fault},
    {.handler = td_fault}, {.handler = td_fault},
    {.handler = 0},        {.handler = 0},
    {.handler = 0},        {.handler = 0},
    {.handler = td_fault}, /* SVC */
    {.handler = td_fault}, {.handler = 0},
    {.handler = td_fault}, {.handler = td_fault}, /* SysTick: not enabled */
};

void Reset_Handler(void) {
  const uint32_t* from = __data_load__;
  uint32_t* to = __data_start__;
  CPACR |= 0xFu << 20; /* CP10, CP11: full access, before any floating-point instruction */
  __asm__ volatile("dsb\n\tisb" ::: "memory");
  while (to < __data_end__) *to++ = *from++;
  SYST_RVR = 0xFFFFFFu; /* the longest period, 2^24 counts */
  SYST_CVR = 0u;
  SYST_CSR = 5u; /* enabled, on the processor clock, no interrupt */
  _start();
  for (;;) continue; /* exit does not return */
}

/* crt0 calls this just after it moves the stack pointer where the debugger's SYS_HEAPINFO
   says (QEMU: the top of the board's largest RAM, not mps2.ld's): back to __stack. */
__attribute__((naked)) void _stack_init(void) {
  __asm__ volatile(
      "ldr r0, =__stack\n\t"
      "mov sp, r0\n\t"
      "bx lr\n\t"
      ".ltorg");
}

static void semihost(uint32_t op, const void* arg) {
  register uint32_t r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
}

static char* hex(char* p, uint32_t x) {
  int shift;
  for (shift = 28; shift >= 0; shift -= 4) *p++ = "0123456789abcdef"[(x >> shift) & 0xFu];
  return p;
}

/* The exception's number, the faulting pc and the fault status on the debugger's console,
   then the run ends with an error: qemu-system-arm exits with status 1. */
void td_fault_report(const uint32_t* frame) {
  static const char* const label[] = {"test_law: exception ", ", pc ", ", cfsr ", ", hfsr "};
  uint32_t ipsr, value[4];
  char text[96], *p = text;
  int i;
  const char* s;
  __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
  value[0] = ipsr & 0x1FFu;
  value[1] = frame[6];
  value[2] = CFSR;
  value[3] = HFSR;
  for (i = 0; i < 4; ++i) {
    for (s = label[i]; *s;) *p++ = *s++;
    p = hex(p, value[i]);
  }
  *p++ = '\n';
  *p = '\0';
  semihost(0x04u, text);           /* SYS_WRITE0 */
  semihost(0x18u, (void*)0x20023); /* SYS_EXIT: ADP_Stopped_RunTimeErrorUnknown */
  for (;;) continue;
}

__attribute__((naked)) void td_fault(void) { /* the stacked frame, of msp or psp */
  __asm__ volatile(
      "tst lr, #4\n\t"
      "ite eq\n\t"
      "mrseq r0, msp\n\t"
      "mrsne r0, psp\n\t"
      "b td_fault_report");
}

unsigned long td_ticks(void) {
  static uint32_t last;
  static unsigned long ticks;
  const uint32_t now = SYST_CVR;
  ticks += (last - now) & 0xFFFFFFu; /* it counts down, from 2^24 - 1 to 0 */
  last = now;
  return ticks;
}

double td_tick_rate(void) { return SYSTICK_HZ; }
