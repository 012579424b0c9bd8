/*
 * IWR6843 MSS (Cortex-R4F) memory map, research notes formats_and_peers.md section 3.3
 * (TI SDK 68xx linker files: TCMA PROG_RAM 512 KB at 0, TCMB 192 KB at 0x0800_0000,
 * L3 shared RAM 6 x 128 KB = 768 KB at 0x5100_0000 as seen by the R4F).
 *
 * Every output section is assigned to one region, so the link fails with "region ... overflowed"
 * when code, data, stack or the L3 buffers outgrow the chip: the budget is the build's.
 */
MEMORY
{
  TCMA (rwx) : ORIGIN = 0x00000000, LENGTH = 512K
  TCMB (rw)  : ORIGIN = 0x08000000, LENGTH = 192K
  L3   (rw)  : ORIGIN = 0x51000000, LENGTH = 768K
}

ENTRY(mdrone_reset)

/* Main (SVC-mode) stack; the simulator's fill pattern measures how much of it is used.
 * Setting an estimator up moves its ~22 KB struct through the stack (about 71 KB at peak for
 * the point cloud); a frame needs far less (14 KB). The result block sits right above it, at
 * 0x0800_0000 + _stack_size. */
_stack_size = 128K;

SECTIONS
{
  /* TCMA: vectors at 0, code, read-only data, the .data load image. */
  .vectors ORIGIN(TCMA) :
  {
    KEEP(*(.vectors))
  } > TCMA

  .text :
  {
    *(.text .text.*)
  } > TCMA

  .rodata : ALIGN(8)
  {
    KEEP(*(.mdrone.entries))
    *(.rodata .rodata.*)
  } > TCMA

  .ARM.extab : ALIGN(4)
  {
    *(.ARM.extab .ARM.extab.*)
  } > TCMA

  .ARM.exidx : ALIGN(4)
  {
    *(.ARM.exidx .ARM.exidx.*)
  } > TCMA

  /* TCMB: the stack first, so that an overflow runs off the bottom of TCMB into unmapped
   * space (an abort on the chip, a budget violation in the simulator) instead of silently
   * into .bss; then the result block at a fixed address, data, bss. */
  .stack ORIGIN(TCMB) (NOLOAD) :
  {
    _stack_bottom = .;
    . += _stack_size;
    _stack_top = .;
  } > TCMB

  .result (NOLOAD) : ALIGN(8)
  {
    KEEP(*(.mdrone.result))
  } > TCMB

  .data : ALIGN(8)
  {
    _sdata = .;
    *(.data .data.*)
    . = ALIGN(8);
    _edata = .;
  } > TCMB AT > TCMA
  _sidata = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(8)
  {
    _sbss = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(8);
    _ebss = .;
  } > TCMB

  /* L3: the radar cube (written by the ADC DMA, here the simulator) and the range cube,
   * zeroed at start-up; then read-only data loaded with the image (a model blob), never
   * zeroed. */
  .l3 (NOLOAD) : ALIGN(8)
  {
    _sl3 = .;
    *(.l3 .l3.*)
    . = ALIGN(8);
    _el3 = .;
  } > L3

  .l3_rodata : ALIGN(8)
  {
    *(.l3_rodata .l3_rodata.*)
  } > L3
}

ASSERT(ADDR(.result) == ORIGIN(TCMB) + _stack_size, "the result block must sit right above the stack");
ASSERT(ADDR(.vectors) == 0, "the exception vectors must sit at address 0");
