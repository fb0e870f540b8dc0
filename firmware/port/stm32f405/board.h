/*
 * The board of the STM32F405 port: an ODrive v3.x-class motor controller
 * (STM32F405RG, LQFP64, 1 MiB flash, 8 MHz crystal on HSE).
 *
 * Pins of this port (alternate function numbers from the STM32F405 datasheet's
 * alternate-function table; RM0090 8.3.2 for the AF multiplexer):
 *
 *   CAN1  RX PB8, TX PB9 (AF9)      the CAN connector of ODrive v3.x boards
 *   USART2 TX PA2, RX PA3 (AF7)      console, 115200 8N1
 *   encoder A PB4, B PB5 (TIM3 CH1/CH2, AF2)   quadrature position sensor
 *   speed command DAC1_OUT1 PA4 (analog)        0..VREF = -u_max..+u_max
 *   drive enable PB12 (push-pull output)        high = the drive follows the DAC
 *
 * The CAN pins are the ODrive v3.x's; the others are this port's choice:
 * check them against the schematic of the board you flash (docs/porting.md).
 */
#ifndef STM32_BOARD_H
#define STM32_BOARD_H

#define BOARD_NAME "odrive-v3-class (STM32F405RG, HSE 8 MHz)"
#define BOARD_HSE_HZ 8000000u

#define BOARD_GPIO_A 0u
#define BOARD_GPIO_B 1u

#define BOARD_CAN_RX_PORT BOARD_GPIO_B
#define BOARD_CAN_RX_PIN 8u
#define BOARD_CAN_TX_PORT BOARD_GPIO_B
#define BOARD_CAN_TX_PIN 9u
#define BOARD_CAN_AF 9u
#define BOARD_CAN_BITRATE 500000u

#define BOARD_CON_TX_PORT BOARD_GPIO_A
#define BOARD_CON_TX_PIN 2u
#define BOARD_CON_RX_PORT BOARD_GPIO_A
#define BOARD_CON_RX_PIN 3u
#define BOARD_CON_AF 7u
#define BOARD_CON_BAUD 115200u

#define BOARD_ENC_A_PORT BOARD_GPIO_B
#define BOARD_ENC_A_PIN 4u
#define BOARD_ENC_B_PORT BOARD_GPIO_B
#define BOARD_ENC_B_PIN 5u
#define BOARD_ENC_AF 2u

#define BOARD_DAC_PORT BOARD_GPIO_A
#define BOARD_DAC_PIN 4u

/* Drive enable (active high).  The board must hold the drive disabled while the pin is
 * high-impedance (reset, boot): a pull-down on the enable input (docs/porting.md, "What the
 * board must provide").  PA4 is high-impedance too until board_io_safe() presets the DAC at
 * mid-scale (0 rpm) at the start of Reset_Handler: a drive that reads 0 V as full reverse must
 * not be enabled then, and the enable line is what guarantees it. */
#define BOARD_DRV_EN_PORT BOARD_GPIO_B
#define BOARD_DRV_EN_PIN 12u

/* Parameter store: flash sectors 1 and 2 (16 KiB each, RM0090 3.3 Table 5),
 * between the vector table's sector 0 and the code from sector 3 on. */
#define BOARD_NV_SECTOR_A 1u
#define BOARD_NV_SECTOR_B 2u

/* Watchdog timeout (IWDG, LSI): above the longest tick, a save that erases a
 * 16 KiB sector (docs/porting.md). */
#define BOARD_IWDG_TIMEOUT_MS 1500u

#endif /* STM32_BOARD_H */
