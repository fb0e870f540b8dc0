/*
 * Two-sector flash parameter store (stm32_nvstore.h).
 */
#include "stm32_nvstore.h"

#include <string.h>

#include "ecu_params.h"
#include "stm32_flash.h"
#include "stm32_reg.h"

#define SEC_MAGIC 0x3153564Eu      /* "NVS1" */
#define SEC_COMPLETE 0x00C0FFEEu   /* programmed last by a compaction */
#define SEC_HDR_BYTES 16u
#define REC_MAGIC 0x43455200u      /* "\0REC" | page in the low byte */
#define REC_OVERHEAD 12u           /* magic word, length word, CRC word */
#define REC_COMMIT 0xCCu           /* the page number of a commit record (no data) */
#define ERASED 0xFFFFFFFFu

static uint32_t rd(uint32_t addr)
{
    return STM32_RD(addr);
}

static uint32_t words_of(uint32_t len)
{
    return (len + 3u) / 4u;
}

/* CRC-32 of the record at addr (magic, length, data words) as the store computes it */
static uint32_t rec_crc(uint32_t addr, uint32_t nwords)
{
    uint32_t crc = 0u, i;
    for (i = 0; i < nwords; i++) {
        const uint32_t w = rd(addr + 4u * i);
        uint8_t b[4];
        b[0] = (uint8_t)w;
        b[1] = (uint8_t)(w >> 8);
        b[2] = (uint8_t)(w >> 16);
        b[3] = (uint8_t)(w >> 24);
        crc = ecu_crc32(crc, b, 4u);
    }
    return crc;
}

/* 1 if sector i holds a valid header (complete when need_complete) */
static int sec_valid(const nvstore_t *s, uint32_t i, uint32_t *gen)
{
    const uint32_t a = s->addr[i];
    const uint32_t g = rd(a + 4u);
    if (rd(a) != SEC_MAGIC || rd(a + 8u) != ~g || rd(a + 12u) != SEC_COMPLETE) {
        return 0;
    }
    *gen = g;
    return 1;
}

/* Index the records of the active sector: the newest of each page, the set of the last commit,
 * and the pages whose record decayed (a bad CRC with records after it). */
static void scan(nvstore_t *s)
{
    const uint32_t a = s->addr[s->active];
    uint32_t off = SEC_HDR_BYTES, bad = 0u, bad_com = 0u, last_bad = 0u;
    memset(s->rec_off, 0, sizeof s->rec_off);
    memset(s->com_off, 0, sizeof s->com_off);
    s->dirty = 0u;
    s->sets = 0u;
    while (off + REC_OVERHEAD <= s->size) {
        const uint32_t w0 = rd(a + off), len = rd(a + off + 4u);
        uint32_t nw, page;
        if (w0 == ERASED) {
            break; /* free space */
        }
        page = w0 & 0xFFu;
        if ((w0 & ~0xFFu) != REC_MAGIC || (page >= NVS_PAGES && page != REC_COMMIT) || len > NVS_PAGE_SIZE ||
            off + REC_OVERHEAD + 4u * words_of(len) > s->size) {
            s->dirty = 1u; /* a header cut short: its length is unknown, stop appending here */
            s->bad_records++;
            break;
        }
        if (last_bad != 0u) {
            bad |= last_bad; /* a record follows the bad one: it decayed, it was not cut */
            last_bad = 0u;
        }
        nw = 2u + words_of(len);
        if (rd(a + off + 4u * nw) == rec_crc(a + off, nw)) {
            if (page == REC_COMMIT) {
                memcpy(s->com_off, s->rec_off, sizeof s->com_off);
                bad_com = bad;
                s->sets = 1u;
            } else {
                s->rec_off[page] = off;
                bad &= ~(1u << page); /* a newer value of the page */
            }
        } else {
            s->bad_records++; /* cut short (the last record) or decayed (records follow) */
            s->dirty = 1u;
            last_bad = (page < NVS_PAGES) ? (1u << page) : 0u;
        }
        off += 4u * (nw + 1u);
    }
    s->free_off = off;
    if (s->sets) {
        /* the writes after the last commit belong to a save that did not finish: not counted */
        memcpy(s->rec_off, s->com_off, sizeof s->rec_off);
        s->bad_pages = bad_com;
    } else {
        memcpy(s->com_off, s->rec_off, sizeof s->com_off);
        s->bad_pages = bad;
    }
    /* the free space must really be erased */
    for (; off < s->size && s->dirty == 0u; off += 4u) {
        if (rd(a + off) != ERASED) {
            s->dirty = 1u;
        }
    }
}

int nvstore_mount(nvstore_t *s, uint32_t addr_a, uint32_t sector_a, uint32_t addr_b, uint32_t sector_b,
                  uint32_t size)
{
    uint32_t ga = 0u, gb = 0u;
    int va, vb;
    if (s == 0 || size < 1024u || (size & 3u) != 0u || addr_a == addr_b) {
        return NVS_ERR_ARG;
    }
    memset(s, 0, sizeof *s);
    s->addr[0] = addr_a;
    s->addr[1] = addr_b;
    s->sector[0] = sector_a;
    s->sector[1] = sector_b;
    s->size = size;
    va = sec_valid(s, 0u, &ga);
    vb = sec_valid(s, 1u, &gb);
    if (va && vb) {
        s->active = ((int32_t)(gb - ga) > 0) ? 1 : 0; /* the newer generation, wrap-safe */
    } else if (va) {
        s->active = 0;
    } else if (vb) {
        s->active = 1;
    } else {
        s->active = -1; /* a new store: every page blank */
        return NVS_OK;
    }
    s->gen = (s->active == 0) ? ga : gb;
    scan(s);
    return NVS_OK;
}

int nvstore_read(const nvstore_t *s, uint32_t page, void *buf, uint32_t len)
{
    uint8_t *out = (uint8_t *)buf;
    uint32_t a, rec_len, i;
    if (s == 0 || buf == 0 || page >= NVS_PAGES || len > NVS_PAGE_SIZE) {
        return NVS_ERR_ARG;
    }
    if ((s->bad_pages & (1u << page)) != 0u) {
        return NVS_ERR_CORRUPT;
    }
    if (s->active < 0 || s->com_off[page] == 0u) {
        return NVS_ERR_BLANK;
    }
    a = s->addr[s->active] + s->com_off[page];
    rec_len = rd(a + 4u);
    for (i = 0; i < len; i++) {
        out[i] = (i < rec_len) ? (uint8_t)(rd(a + 8u + (i & ~3u)) >> (8u * (i & 3u))) : 0xFFu;
    }
    return NVS_OK;
}

/* Program one record at off of sector i: magic, length, data, CRC last. */
static int put_record(nvstore_t *s, uint32_t i, uint32_t off, uint32_t page, const uint8_t *data, uint32_t len)
{
    const uint32_t a = s->addr[i] + off, nw = words_of(len);
    uint32_t k, crc = 0u;
    uint8_t b[4];
    int rc = STM32_FLASH_OK;
    uint32_t w[2];
    w[0] = REC_MAGIC | page;
    w[1] = len;
    for (k = 0; k < 2u + nw && rc == STM32_FLASH_OK; k++) {
        uint32_t word;
        if (k < 2u) {
            word = w[k];
        } else {
            uint32_t j;
            word = 0u;
            for (j = 0; j < 4u; j++) {
                const uint32_t idx = 4u * (k - 2u) + j;
                word |= (uint32_t)(idx < len ? data[idx] : 0xFFu) << (8u * j);
            }
        }
        b[0] = (uint8_t)word;
        b[1] = (uint8_t)(word >> 8);
        b[2] = (uint8_t)(word >> 16);
        b[3] = (uint8_t)(word >> 24);
        crc = ecu_crc32(crc, b, 4u);
        rc = stm32_flash_program(a + 4u * k, word);
    }
    if (rc == STM32_FLASH_OK) {
        rc = stm32_flash_program(a + 4u * (2u + nw), crc);
    }
    return rc;
}

/* Copy the record at src_off of the active sector to sector i at off. */
static int copy_record(nvstore_t *s, uint32_t i, uint32_t off, uint32_t src_off, uint32_t *len_out)
{
    const uint32_t src = s->addr[s->active] + src_off;
    const uint32_t nw = 3u + words_of(rd(src + 4u));
    uint32_t k;
    int rc = STM32_FLASH_OK;
    for (k = 0; k < nw && rc == STM32_FLASH_OK; k++) {
        rc = stm32_flash_program(s->addr[i] + off + 4u * k, rd(src + 4u * k));
    }
    *len_out = 4u * nw;
    return rc;
}

/* Program a commit record at off of sector i. */
static int put_commit(nvstore_t *s, uint32_t i, uint32_t off)
{
    static const uint8_t none[1] = { 0u };
    return put_record(s, i, off, REC_COMMIT, none, 0u);
}

/* Into the other sector: the last committed set (and its commit record when the store counts
 * sets), the pages written since (not committed yet), then page's new record if data != 0. */
static int compact(nvstore_t *s, uint32_t page, const uint8_t *data, uint32_t len)
{
    const uint32_t dst = (s->active == 0) ? 1u : 0u;
    const uint32_t gen = (s->active < 0) ? 1u : s->gen + 1u;
    uint32_t off = SEC_HDR_BYTES, p, rec_off[NVS_PAGES], com_off[NVS_PAGES];
    int rc;
    memset(rec_off, 0, sizeof rec_off);
    memset(com_off, 0, sizeof com_off);
    s->compactions++;
    rc = stm32_flash_erase(s->sector[dst]);
    s->erases++;
    if (rc == STM32_FLASH_OK) {
        rc = stm32_flash_program(s->addr[dst], SEC_MAGIC);
    }
    if (rc == STM32_FLASH_OK) {
        rc = stm32_flash_program(s->addr[dst] + 4u, gen);
    }
    if (rc == STM32_FLASH_OK) {
        rc = stm32_flash_program(s->addr[dst] + 8u, ~gen);
    }
    for (p = 0; p < NVS_PAGES && rc == STM32_FLASH_OK; p++) {
        uint32_t n = 0u;
        if (s->active < 0 || s->com_off[p] == 0u || (s->bad_pages & (1u << p)) != 0u ||
            (!s->sets && p == page && data != 0)) {
            continue;
        }
        com_off[p] = off;
        rec_off[p] = off;
        rc = copy_record(s, dst, off, s->com_off[p], &n);
        off += n;
    }
    if (rc == STM32_FLASH_OK && s->sets) {
        rc = put_commit(s, dst, off);
        off += REC_OVERHEAD;
    }
    for (p = 0; p < NVS_PAGES && rc == STM32_FLASH_OK; p++) {
        uint32_t n = 0u;
        if (s->active < 0 || s->rec_off[p] == s->com_off[p] || s->rec_off[p] == 0u || (p == page && data != 0)) {
            continue;
        }
        rec_off[p] = off;
        rc = copy_record(s, dst, off, s->rec_off[p], &n);
        off += n;
    }
    if (rc == STM32_FLASH_OK && data != 0) {
        rec_off[page] = off;
        if (!s->sets) {
            com_off[page] = off;
        }
        rc = put_record(s, dst, off, page, data, len);
        off += REC_OVERHEAD + 4u * words_of(len);
    }
    if (rc == STM32_FLASH_OK) {
        rc = stm32_flash_program(s->addr[dst] + 12u, SEC_COMPLETE); /* the switch-over */
    }
    if (rc != STM32_FLASH_OK) {
        return rc; /* the old sector is still the active one, untouched */
    }
    s->active = (int32_t)dst;
    s->gen = gen;
    s->free_off = off;
    s->dirty = 0u; /* the decayed records were not copied: their pages stay in bad_pages */
    memcpy(s->rec_off, rec_off, sizeof rec_off);
    memcpy(s->com_off, com_off, sizeof com_off);
    return STM32_FLASH_OK;
}

int nvstore_write(nvstore_t *s, uint32_t page, const void *buf, uint32_t len)
{
    const uint32_t need = REC_OVERHEAD + 4u * words_of(len);
    int rc;
    if (s == 0 || buf == 0 || page >= NVS_PAGES || len > NVS_PAGE_SIZE) {
        return NVS_ERR_ARG;
    }
    rc = stm32_flash_unlock();
    if (rc == STM32_FLASH_OK) {
        if (s->active >= 0 && s->dirty == 0u && s->free_off + need <= s->size) {
            const uint32_t off = s->free_off;
            s->free_off += need; /* a failed append leaves a bad record: no more appends after it */
            rc = put_record(s, (uint32_t)s->active, off, page, (const uint8_t *)buf, len);
            if (rc == STM32_FLASH_OK) {
                s->rec_off[page] = off;
                if (!s->sets) {
                    s->com_off[page] = off;
                }
                s->appends++;
            } else {
                s->dirty = 1u;
            }
        } else if (s->spare_failed != 0u) {
            rc = STM32_FLASH_ERR_OP; /* the other sector failed its compaction: no erase again */
        } else {
            rc = compact(s, page, (const uint8_t *)buf, len);
            if (rc != STM32_FLASH_OK) {
                s->spare_failed = 1u;
            }
        }
    }
    stm32_flash_lock();
    if (rc != STM32_FLASH_OK) {
        s->flash_errors++;
        return NVS_ERR_FLASH;
    }
    s->uncommitted |= 1u << page;
    if (!s->sets) {
        s->bad_pages &= ~(1u << page); /* counted at once: a new value of the page */
    }
    return NVS_OK;
}

int nvstore_commit(nvstore_t *s)
{
    int rc;
    if (s == 0) {
        return NVS_ERR_ARG;
    }
    rc = stm32_flash_unlock();
    if (rc == STM32_FLASH_OK) {
        if (s->active >= 0 && s->dirty == 0u && s->free_off + REC_OVERHEAD <= s->size) {
            const uint32_t off = s->free_off;
            s->free_off += REC_OVERHEAD;
            rc = put_commit(s, (uint32_t)s->active, off);
            if (rc != STM32_FLASH_OK) {
                s->dirty = 1u;
            }
        } else if (s->spare_failed != 0u) {
            rc = STM32_FLASH_ERR_OP;
        } else {
            s->sets = 1u; /* the compaction writes the set so far and its commit record */
            rc = compact(s, 0u, 0, 0u);
            if (rc != STM32_FLASH_OK) {
                s->spare_failed = 1u;
            } else {
                /* compact() copied the committed set, its commit, then the new pages: commit them */
                const uint32_t off = s->free_off;
                s->free_off += REC_OVERHEAD;
                rc = put_commit(s, (uint32_t)s->active, off);
            }
        }
    }
    stm32_flash_lock();
    if (rc != STM32_FLASH_OK) {
        s->flash_errors++;
        return NVS_ERR_FLASH;
    }
    s->sets = 1u;
    memcpy(s->com_off, s->rec_off, sizeof s->com_off);
    s->bad_pages &= ~s->uncommitted; /* rewritten pages are good again; the others stay reported */
    s->uncommitted = 0u;
    return NVS_OK;
}
