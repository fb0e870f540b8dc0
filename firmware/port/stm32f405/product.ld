/*
 * Product image of the STM32F405 port.  Flash sectors (RM0090 3.3, Table 5):
 * sector 0 (16 KiB) holds the vector table and the first part of the code;
 * sectors 1 and 2 (16 KiB each) are the parameter store's two sectors
 * (stm32_flash_store.h), kept out of the image so that flashing a new image
 * with OpenOCD leaves them alone; the code continues in sector 3 (16 KiB) and
 * sector 4 (64 KiB).  The regions ARE the budgets of the issue: 16 KiB in
 * sector 0 plus 48 KiB from sector 3 on = 64 KiB of flash, and 16 KiB of
 * SRAM1 for .data + .bss + stack, so an image over a budget does not link.
 * Input sections fill FLASH0 first and spill into FLASH
 * (--enable-non-contiguous-regions, mk/stm32.mk).  The CCM (64 KiB at
 * 0x10000000, data only) is left free.
 */
MEMORY
{
    FLASH0 (rx)  : ORIGIN = 0x08000000, LENGTH = 16K
    NVSTORE (r)  : ORIGIN = 0x08004000, LENGTH = 32K
    FLASH (rx)   : ORIGIN = 0x0800C000, LENGTH = 48K
    RAM (rwx)    : ORIGIN = 0x20000000, LENGTH = 16K
    CCM (rw)     : ORIGIN = 0x10000000, LENGTH = 64K
}
__stack_size__ = 0x800;
__nv_start__ = ORIGIN(NVSTORE);
__nv_end__ = ORIGIN(NVSTORE) + LENGTH(NVSTORE);
INCLUDE sections.ld
