/*
 * Product image of the MPS2 AN386 port.  The memory regions ARE the budgets:
 * 64 KiB of flash and 8 KiB of RAM for .data + .bss + stack, so an image
 * that exceeds a budget does not link.  The flash budget was 32 KiB until the
 * reference limiter and the refusal reasons (issue 25) took the image past it;
 * 64 KiB is the budget of the STM32F405 port and the smallest usual flash of a
 * Cortex-M4F part with CAN (docs/firmware.md).  The AN386 itself has
 * 4 MiB at 0x0 and 4 MiB at 0x20000000 (QEMU maps both); the product uses
 * only the bottom of each.  The stack size comes from the worst-path stack
 * report (build/arm/stack_report.txt) plus margin: see docs/firmware.md.
 */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 64K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 8K
}
__stack_size__ = 0x800;
INCLUDE sections.ld
