/*
 * The parameter store of the STM32F405 port: the HAL's nv_read/nv_write pages
 * on two flash sectors, so that a power cut at any point of a save loses
 * nothing.
 *
 * Layout.  Each sector starts with a header of four words: magic "NVS1", a
 * generation number g, ~g, and a "complete" word programmed last when the
 * sector was filled by a compaction.  After it come records, appended in
 * order: a word with the record magic and the page number, a word with the
 * length in bytes, the data (padded to words with 0xFF), and a CRC-32
 * (ecu_crc32) of all of it, programmed last.  The free space after the last
 * record is erased (0xFFFFFFFF).
 *
 * Which copy counts.  At mount the store takes the complete sector with the
 * highest generation as the active one and indexes the newest record with a
 * valid CRC of each page.  A record that fails its CRC as the last one (a cut
 * while it was programmed) is ignored, and the sector takes no more appends;
 * one that fails with records after it has decayed: its page is reported
 * (bad_pages, NVS_ERR_CORRUPT), not rolled back silently to an older record.
 *
 * Sets.  nvstore_commit appends a commit record (page 0xCC, no data): reads
 * return each page as of the last commit, so a save of several pages that is
 * cut before its commit leaves the whole previous set.  A sector without any
 * commit record (a store written page by page) counts every write.
 *
 * Save (nv_write of one page).  The record is appended to the active sector
 * if it fits and the free space is clean.  Otherwise the other sector is
 * erased, gets a header with generation g+1, a copy of the newest record of
 * every other page, the new record, and only then its "complete" word: until
 * that word is programmed the old sector stays the active one, unchanged.
 * Every word is programmed once, on an erased location.
 *
 * A cut during the write of a page therefore leaves that page at its old or
 * its new value and every other page as it was (tests/stm32/test_nvstore.c
 * cuts the power at every step of a save on a model of the flash interface).
 * Erases happen only at compaction, once every (sector size / record size)
 * page writes: about 60 writes of a 256-byte page per 16 KiB sector.
 */
#ifndef STM32_NVSTORE_H
#define STM32_NVSTORE_H

#include <stdint.h>

#define NVS_PAGES 12u         /*!< HAL nv_pages: ECU_PAGE_COUNT */
#define NVS_PAGE_SIZE 256u    /*!< HAL nv_page_size: largest record payload */

#define NVS_OK 0
#define NVS_ERR_ARG (-1)
#define NVS_ERR_BLANK (-2)      /*!< no record of the page */
#define NVS_ERR_FLASH (-3)      /*!< an erase or a program failed */
#define NVS_ERR_CORRUPT (-4)    /*!< the page's newest record decayed (its CRC fails): no older value is returned */

typedef struct {
    uint32_t addr[2];         /*!< base addresses of the two sectors */
    uint32_t sector[2];       /*!< their sector numbers (for the erase) */
    uint32_t size;            /*!< bytes per sector (both the same) */
    int32_t active;           /*!< index of the active sector, -1: none yet */
    uint32_t gen;             /*!< its generation */
    uint32_t free_off;        /*!< offset of the first free word in the active sector */
    uint32_t dirty;           /*!< the active sector takes no more appends */
    uint32_t spare_failed;    /*!< a compaction into the other sector failed (worn): not retried
                                   until the next mount, so a Save fails fast instead of erasing
                                   16 KiB once per page (each erase stalls the core for up to 0.5 s) */
    uint32_t rec_off[NVS_PAGES]; /*!< offset of the newest valid record of each page, 0: none */
    uint32_t com_off[NVS_PAGES]; /*!< the record of each page in the last committed set (what reads return) */
    uint32_t sets;            /*!< 1: the sector holds commit records (a set is what the last commit saw);
                                   0: every page write is its own commit (no nvstore_commit yet) */
    uint32_t bad_pages;       /*!< pages whose newest committed record failed its CRC although records
                                   follow it (decay, not a cut): nvstore_read refuses them until the
                                   page is written again */
    uint32_t uncommitted;     /*!< pages written since the last commit */
    /* counters */
    uint32_t appends, compactions, erases, flash_errors, bad_records;
} nvstore_t;

/** Mount the store on two sectors (addresses, numbers, size in bytes). */
int nvstore_mount(nvstore_t *s, uint32_t addr_a, uint32_t sector_a, uint32_t addr_b, uint32_t sector_b,
                  uint32_t size);
/** Copy up to len bytes of page's record in the last committed set into buf (the rest 0xFF).
 *  \return NVS_OK, NVS_ERR_BLANK, NVS_ERR_ARG, NVS_ERR_CORRUPT (the record decayed: bad_pages) */
int nvstore_read(const nvstore_t *s, uint32_t page, void *buf, uint32_t len);
/** Store len bytes as page's new value. \return NVS_OK, NVS_ERR_ARG, NVS_ERR_FLASH (the old value is kept;
 *  after a failed compaction every write that needs one fails at once, with no erase, until the next mount) */
int nvstore_write(nvstore_t *s, uint32_t page, const void *buf, uint32_t len);
/** The pages written since the last commit become the set reads return (a commit record appended:
 *  a cut before it leaves the whole previous set). \return NVS_OK, NVS_ERR_ARG, NVS_ERR_FLASH */
int nvstore_commit(nvstore_t *s);

#endif /* STM32_NVSTORE_H */
