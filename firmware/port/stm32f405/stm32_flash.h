/*
 * Erase and program of the STM32F405's embedded flash (RM0090 3.5, 3.6, 3.9).
 *
 *   stm32_flash_unlock  KEY1, KEY2 into FLASH_KEYR (3.5.1); LOCK must clear
 *   stm32_flash_erase   sector erase: wait BSY, SER + SNB, STRT, wait BSY (3.6.3)
 *   stm32_flash_program one 32-bit word: wait BSY, PG with PSIZE x32, write the
 *                       word at its address, wait BSY (3.6.4)
 *   stm32_flash_lock    LOCK (3.9.5)
 *
 * Every wait on BSY is bounded (a poll count); an error flag of FLASH_SR
 * (3.9.4), a timeout, or a word that does not read back as written fails the
 * call.  The CPU stalls on flash reads while an erase or a program runs
 * (single bank): the caller's time budget must allow a sector erase.
 */
#ifndef STM32_FLASH_H
#define STM32_FLASH_H

#include <stdint.h>

#define STM32_FLASH_OK 0
#define STM32_FLASH_ERR_LOCKED (-1)   /*!< the unlock sequence did not clear LOCK */
#define STM32_FLASH_ERR_TIMEOUT (-2)  /*!< BSY did not clear within the bound */
#define STM32_FLASH_ERR_OP (-3)       /*!< FLASH_SR reported an error (WRPERR, PGSERR, ...) */
#define STM32_FLASH_ERR_VERIFY (-4)   /*!< the word read back differs */
#define STM32_FLASH_ERR_ARG (-5)

/** Polls of BSY: a sector erase takes up to seconds for the 128 KiB sectors (datasheet);
 *  at 168 MHz one poll is >= 4 cycles, so 200 million polls are >= 4.7 s. */
#define STM32_FLASH_ERASE_POLLS 200000000u
/** A word program takes ~16 us (datasheet): 100 000 polls are > 2 ms even at 168 MHz. */
#define STM32_FLASH_PROG_POLLS 100000u

int stm32_flash_unlock(void);
void stm32_flash_lock(void);
int stm32_flash_erase(uint32_t sector);
int stm32_flash_program(uint32_t addr, uint32_t word);

#endif /* STM32_FLASH_H */
