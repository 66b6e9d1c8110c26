/* Linker script of the Cortex-M7 image for Arm's MPS2+ board with the AN500 FPGA image (QEMU's
 * mps2-an500). Memory map of AN500 (Arm Application Note AN500; QEMU hw/arm/mps2.c):
 *   0x00000000 .. 0x003fffff  ZBT SSRAM1, 4 MB: the code memory, where the board boots from
 *                             (the vector table at 0, VTOR = 0); here it plays the flash
 *   0x20000000 .. 0x203fffff  ZBT SSRAM2 & 3, 4 MB: the data memory
 * (the 16 MB PSRAM at 0x60000000 is not used). .data is loaded in FLASH and copied to RAM at
 * reset, .bss is zeroed there, the stack is the top of RAM. docs/target.md: what a real board
 * changes here. */

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

__stack_size = 16K;

ENTRY(Reset_Handler)

SECTIONS
{
  .isr_vector : ALIGN(4)
  {
    KEEP(*(.isr_vector))
  } > FLASH

  .text : ALIGN(4)
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
  } > FLASH

  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

  /* No static constructors: the startup runs none (a flight image initialises in order, in code). */
  .init_array : { *(.preinit_array*) *(.init_array*) } > FLASH
  ASSERT(SIZEOF(.init_array) == 0, "static constructors in the image: the startup does not run them")

  .data : ALIGN(8)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(8);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(8)
  {
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(8);
    __bss_end = .;
  } > RAM

  __stack_top = ORIGIN(RAM) + LENGTH(RAM);
  __stack_bottom = __stack_top - __stack_size;
  ASSERT(__bss_end <= __stack_bottom, "RAM overflow: .data and .bss run into the stack")

  /DISCARD/ : { *(.comment) *(.ARM.attributes.discarded) }
}
