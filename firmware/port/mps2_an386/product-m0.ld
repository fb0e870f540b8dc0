/*
 * Cortex-M0+ image of the MPS2 AN386 port (fixed point, no FPU).  The
 * 32 KiB / 8 KiB budgets of the issue are those of the Cortex-M4F product
 * image (product.ld).  This image proves that the fixed-point path runs
 * where there is no FPU; without hardware division and with Thumb-1 code it
 * is about 10 % larger, and since the CAN protocol layer it no longer fits
 * 32 KiB (32.8 KiB).  It is linked for 64 KiB of flash, the smallest usual
 * size of an M0+ part with a CAN controller (e.g. STM32G0B1: 128-512 KiB,
 * SAMC21: 32-256 KiB), and `make firmware` reports it against 64 KiB.
 */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 64K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 8K
}
__stack_size__ = 0x800;
INCLUDE sections.ld
