/*
 * GPIO pin set-up of the STM32F405 port (RM0090 8.4): alternate function and
 * analog mode.  The port clock must be on (RCC_AHB1ENR).
 */
#ifndef STM32_GPIO_H
#define STM32_GPIO_H

#include <stdint.h>

#include "stm32_reg.h"
#include "stm32f405.h"

static inline void stm32_gpio_mode(uint32_t port, uint32_t pin, uint32_t mode)
{
    const uint32_t b = GPIO_BASE(port);
    STM32_WR(GPIO_MODER(b), (STM32_RD(GPIO_MODER(b)) & ~(0x3u << (2u * pin))) | (mode << (2u * pin)));
}

static inline void stm32_gpio_af(uint32_t port, uint32_t pin, uint32_t af)
{
    const uint32_t b = GPIO_BASE(port);
    const uint32_t reg = pin < 8u ? GPIO_AFRL(b) : GPIO_AFRH(b);
    const uint32_t sh = 4u * (pin & 7u);
    STM32_WR(reg, (STM32_RD(reg) & ~(0xFu << sh)) | (af << sh));
    STM32_WR(GPIO_OSPEEDR(b), STM32_RD(GPIO_OSPEEDR(b)) | (0x2u << (2u * pin))); /* fast */
    stm32_gpio_mode(port, pin, GPIO_MODE_AF);
}

#endif /* STM32_GPIO_H */
