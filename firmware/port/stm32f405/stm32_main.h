/*
 * The product's start-up (main_stm32.c), callable on its own: main() runs it and then the
 * control loop; the register-model tests run it alone (tests/stm32/test_boot.c).
 */
#ifndef STM32_MAIN_H
#define STM32_MAIN_H

#include <stdint.h>

#include "ecu_app.h"
#include "hal_stm32.h"

/**
 * The start-up, in this order: the IWDG (BOARD_IWDG_TIMEOUT_MS, before anything that can wait:
 * a hang in a later step ends in a watchdog reset), the board (safe outputs, clock, console,
 * reset cause, time base, store), the application (the parameter load), CAN, the control timer.
 * No step reloads the IWDG: the timeout covers them all (docs/stm32f405.md, "The control task
 * and the watchdog"); the first reload is the first healthy task's.
 * \param period_us the control period the application runs at (out)
 * \return 0, or main's exit status (2 the application refused its start, 3 no timer)
 */
int stm32_main_start(uint32_t *period_us);
/** The application and the board stm32_main_start set up. */
ecu_app_t *stm32_main_app(void);
stm32_board_t *stm32_main_board(void);

#endif /* STM32_MAIN_H */
