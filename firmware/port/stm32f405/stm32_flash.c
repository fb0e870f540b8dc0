/*
 * Flash erase and program sequences (stm32_flash.h), RM0090 3.5 and 3.6.
 */
#include "stm32_flash.h"

#include "stm32_reg.h"
#include "stm32f405.h"

static int wait_idle(uint32_t polls)
{
    uint32_t i, sr = 0u;
    for (i = 0; i < polls; i++) {
        sr = STM32_RD(FLASH_SR);
        if ((sr & FLASH_SR_BSY) == 0u) {
            break;
        }
    }
    if ((sr & FLASH_SR_BSY) != 0u) {
        return STM32_FLASH_ERR_TIMEOUT;
    }
    if ((sr & FLASH_SR_ERRORS) != 0u) {
        STM32_WR(FLASH_SR, sr & FLASH_SR_ERRORS); /* rc_w1: clear for the next operation */
        return STM32_FLASH_ERR_OP;
    }
    return STM32_FLASH_OK;
}

int stm32_flash_unlock(void)
{
    if ((STM32_RD(FLASH_CR) & FLASH_CR_LOCK) != 0u) {
        STM32_WR(FLASH_KEYR, FLASH_KEY1);
        STM32_WR(FLASH_KEYR, FLASH_KEY2);
    }
    if ((STM32_RD(FLASH_CR) & FLASH_CR_LOCK) != 0u) {
        return STM32_FLASH_ERR_LOCKED;
    }
    /* clear flags left by an earlier operation (rc_w1) */
    STM32_WR(FLASH_SR, FLASH_SR_EOP | FLASH_SR_ERRORS);
    return STM32_FLASH_OK;
}

void stm32_flash_lock(void)
{
    STM32_WR(FLASH_CR, FLASH_CR_LOCK);
}

int stm32_flash_erase(uint32_t sector)
{
    int rc;
    if (sector > 11u) {
        return STM32_FLASH_ERR_ARG;
    }
    rc = wait_idle(STM32_FLASH_PROG_POLLS);
    if (rc != STM32_FLASH_OK) {
        return rc;
    }
    STM32_WR(FLASH_CR, FLASH_CR_PSIZE_X32 | FLASH_CR_SER | FLASH_CR_SNB(sector));
    STM32_WR(FLASH_CR, FLASH_CR_PSIZE_X32 | FLASH_CR_SER | FLASH_CR_SNB(sector) | FLASH_CR_STRT);
    rc = wait_idle(STM32_FLASH_ERASE_POLLS);
    STM32_WR(FLASH_CR, 0u);
    return rc;
}

int stm32_flash_program(uint32_t addr, uint32_t word)
{
    int rc;
    if ((addr & 3u) != 0u) {
        return STM32_FLASH_ERR_ARG;
    }
    rc = wait_idle(STM32_FLASH_PROG_POLLS);
    if (rc != STM32_FLASH_OK) {
        return rc;
    }
    STM32_WR(FLASH_CR, FLASH_CR_PSIZE_X32 | FLASH_CR_PG);
    STM32_WR(addr, word);
    rc = wait_idle(STM32_FLASH_PROG_POLLS);
    STM32_WR(FLASH_CR, 0u);
    if (rc == STM32_FLASH_OK && STM32_RD(addr) != word) {
        rc = STM32_FLASH_ERR_VERIFY;
    }
    return rc;
}
