/*
 * HAL of the STM32F405 port (firmware/hal/hal.h).
 *
 *   time base    TIM5, 32 bits at 1 MHz, free running: time_us
 *   control task TIM2 update interrupt at task.period_us (stm32_task.h)
 *   watchdog     IWDG, reloaded at the end of a completed task only (stm32_task.h)
 *   reset cause  RCC_CSR flags (IWDGRSTF, SFTRSTF, PORRSTF, ...), cleared after reading
 *   NV store     flash sectors 1 and 2: a log of records committed per set (stm32_nvstore.h)
 *   status       the console (USART2), on change
 *   CAN          bxCAN CAN1 (bxcan.h), filters from the protocol's master ids
 *   clock state  stm32_clock_init's source and failures (clock_state: Diagnostics page 5)
 *   sensor/motor board_io.h: TIM3 encoder in, DAC speed out (board_io_stm32.c);
 *                the QEMU images link the loopback instead
 */
#ifndef HAL_STM32_H
#define HAL_STM32_H

#include <stdint.h>

#include "bxcan.h"
#include "hal.h"
#include "stm32_clock.h"
#include "stm32_fault.h"
#include "stm32_nvstore.h"
#include "stm32_task.h"

typedef struct {
    stm32_clock_t clock;      /*!< what stm32_clock_init found */
    stm32_task_t task;        /*!< control task and watchdog rule */
    nvstore_t nv;             /*!< parameter store */
    uint32_t reset_csr;       /*!< RCC_CSR at start (reset flags) */
    ecu_reset_cause_t reset_cause; /*!< what reset_cause reports (stm32_reset_decode) */
    uint32_t fault_exc, fault_pc;  /*!< the exception and PC of the fault that reset the MCU (0: none) */
    uint32_t nv_refused;      /*!< nv_write refused: the motor was commanded to move */
    uint32_t nv_mounted;      /*!< 1: nv points at flash */
    bxcan_t can;              /*!< CAN1 */
    int can_status;           /*!< bxcan_init's result (BXCAN_ERR_NOT_STARTED before) */
    uint8_t last_mode;
    uint16_t last_fault;
} stm32_board_t;

#define STM32_CAN_NOT_STARTED (-100)
#define STM32_CAN_CLOCK_REFUSED (-101) /*!< not started: the clock is not the crystal */

/** Clock, console, time base, reset cause, store; fills the HAL table. \return 0, -1 */
int stm32_board_init(stm32_board_t *b, ecu_hal_t *hal, int use_flash_store);

/** CAN1: clocks, pins PB8/PB9, bxcan_init with the protocol's filters for node, interrupts;
 *  only on the crystal (HSE): on the internal oscillator the node stays off the bus.
 *  \return bxcan_init's status, STM32_CAN_CLOCK_REFUSED (the HAL's can_send fails until BXCAN_OK) */
int stm32_board_can_start(stm32_board_t *b, uint32_t node);

/** The clock stm32_clock_init found, as the HAL's clock_state reports it (Diagnostics page 5).
 *  \return ECU_HAL_OK, ECU_HAL_ERR_ARG */
int stm32_clock_state(const stm32_clock_t *clk, ecu_clock_state_t *st);

#endif /* HAL_STM32_H */
