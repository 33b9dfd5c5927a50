/* The test program's memory on qemu-system-arm's MPS2 boards, mps2-an386 (Cortex-M4) and
   mps2-an500 (Cortex-M7) alike (QEMU 7.2, hw/arm/mps2.c): code and constants in ZBT SSRAM1
   at 0x00000000, data, heap and stack in SSRAM2/3 at 0x20000000, 4 MB each (each mirrored in
   the next 4 MB: nothing may run past them).  The loader puts every section at its load
   address, as an MPS2's MCC does in SSRAM1; startup.c's Reset_Handler copies .data into RAM.

   With newlib's rdimon (--specs=rdimon.specs): crt0 zeroes .bss (__bss_start__,
   __bss_end__); malloc's heap grows from end up to the stack pointer (_sbrk), the stack down
   from __stack, the top of RAM (startup.c's _stack_init keeps it there: the debugger's
   SYS_HEAPINFO would move it to QEMU's largest RAM, which is elsewhere on each board).  The
   golden file is read sample by sample: stdio's buffers are the heap's only use. */
ENTRY(Reset_Handler)

MEMORY
{
  CODE (rx) : ORIGIN = 0x00000000, LENGTH = 4M
  RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = 256K; /* reserved below __stack: at least this much is left to the stack */
HEAP_SIZE = 256K;  /* at least this much is left to the heap */

SECTIONS
{
  .text :
  {
    KEEP(*(.vectors)) /* startup.c: at 0, where the core reads its stack and reset vector */
    *(.text .text.* .gnu.linkonce.t.*)
    KEEP(*(.init))
    KEEP(*(.fini))
    *crtbegin.o(.ctors)
    *crtbegin?.o(.ctors)
    *(EXCLUDE_FILE(*crtend?.o *crtend.o) .ctors)
    *(SORT(.ctors.*))
    *(.ctors)
    *crtbegin.o(.dtors)
    *crtbegin?.o(.dtors)
    *(EXCLUDE_FILE(*crtend?.o *crtend.o) .dtors)
    *(SORT(.dtors.*))
    *(.dtors)
    *(.rodata .rodata.* .gnu.linkonce.r.*)
    KEEP(*(.eh_frame*))
  } > CODE

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > CODE

  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > CODE

  .preinit_array :
  {
    PROVIDE_HIDDEN(__preinit_array_start = .);
    KEEP(*(.preinit_array))
    PROVIDE_HIDDEN(__preinit_array_end = .);
  } > CODE

  .init_array :
  {
    PROVIDE_HIDDEN(__init_array_start = .);
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    PROVIDE_HIDDEN(__init_array_end = .);
  } > CODE

  .fini_array :
  {
    PROVIDE_HIDDEN(__fini_array_start = .);
    KEEP(*(SORT(.fini_array.*)))
    KEEP(*(.fini_array))
    PROVIDE_HIDDEN(__fini_array_end = .);
  } > CODE

  .data : ALIGN(8)
  {
    __data_start__ = .;
    *(.data .data.* .gnu.linkonce.d.*)
    . = ALIGN(8);
    __data_end__ = .;
  } > RAM AT > CODE
  __data_load__ = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(8)
  {
    __bss_start__ = .;
    *(.bss .bss.* .gnu.linkonce.b.*)
    *(COMMON)
    . = ALIGN(8);
    __bss_end__ = .;
  } > RAM

  . = ALIGN(8);
  end = .; /* the heap's start (_sbrk) */
  __end__ = .;

  __stack = ORIGIN(RAM) + LENGTH(RAM); /* the initial stack pointer, 8-byte aligned */
  __StackLimit = __stack - STACK_SIZE;
  ASSERT(end + HEAP_SIZE <= __StackLimit, "mps2.ld: no room left in RAM for heap and stack")
}
