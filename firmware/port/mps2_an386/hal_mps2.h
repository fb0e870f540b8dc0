/*
 * HAL of the MPS2 AN386 port (Cortex-M4F; QEMU -M mps2-an386).
 *
 * What the board provides and how:
 *   time base    SysTick at the control period, interrupt driven; time_us is
 *                the tick count times the period plus the sub-period count
 *   watchdog     CMSDK APB watchdog (interrupt, then reset on the second timeout)
 *   reset cause  a marker in RAM that is not initialised at start-up (.noinit),
 *                set by the watchdog's NMI just before the reset
 *   NV store     8 pages of 256 bytes at 0x00010000, above the flash region of
 *                either image (32 KiB M4F, 64 KiB M0+) (on the AN386, and in QEMU, this is RAM: the contents
 *                survive a reset but not a power cycle; a real board maps
 *                these functions to flash or EEPROM, see docs/porting.md)
 *   status       the mode and fault are printed on the console when they change
 *   sensor/motor board_io.h: a real board reads its position sensor and sets
 *                its motor drive there; this port's QEMU build has a loopback
 *                (the motor speed integrated into a position) so that the
 *                image runs the whole loop without hardware
 */
#ifndef HAL_MPS2_H
#define HAL_MPS2_H

#include <stdint.h>

#include "hal.h"

/* Fill the HAL table; the time base and the watchdog start with mps2_start(). */
int mps2_hal_init(ecu_hal_t *hal);
/* Program SysTick for period_us and enable its interrupt (priority: lowest). */
int mps2_timebase_start(uint32_t period_us);
/* Start the watchdog with a timeout of about timeout_ms (0: leave it off). */
int mps2_watchdog_start(uint32_t timeout_ms);
/* Number of SysTick periods elapsed since the last call (0: wait for the next one). */
uint32_t mps2_ticks_pending(void);
/* Sleep until the next interrupt. */
void mps2_wait_for_interrupt(void);

#endif /* HAL_MPS2_H */
