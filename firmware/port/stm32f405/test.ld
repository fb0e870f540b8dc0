/*
 * Test images of the STM32F405 port (the closed loop with the plant in
 * process): the whole 1 MiB of flash and the 128 KiB of SRAM1 + SRAM2.  Not
 * product images: no budget, no parameter store sectors.
 */
MEMORY
{
    FLASH0 (rx)  : ORIGIN = 0x08000000, LENGTH = 16K
    FLASH (rx)   : ORIGIN = 0x08004000, LENGTH = 1008K
    RAM (rwx)    : ORIGIN = 0x20000000, LENGTH = 128K
    CCM (rw)     : ORIGIN = 0x10000000, LENGTH = 64K
}
__stack_size__ = 0x4000;
__nv_start__ = 0;
__nv_end__ = 0;
INCLUDE sections.ld
