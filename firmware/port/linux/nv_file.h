/*
 * The virtual ECU's non-volatile store in a file (--nv FILE), with the same
 * promise as the STM32 port's flash store: a crash or a kill at any moment
 * loses no Save that completed, and never leaves a half-written store.
 *
 * Format: for each page, one flag byte (1: written, 0: blank) and the page's
 * bytes; n_pages * (1 + page_size) bytes in all.
 *
 * nv_file_store() writes the whole store by atomic replacement: a temporary
 * file in the same directory (mkstemp), write, fsync, rename over FILE (POSIX
 * rename is atomic: a reader sees the old file or the new one), then fsync
 * of the directory so that the rename itself survives a power cut.  The port
 * calls it after every tick in which the application wrote a page (a Save).
 */
#ifndef NV_FILE_H
#define NV_FILE_H

#include <stddef.h>
#include <stdint.h>

/**
 * Load FILE into pages (n_pages x page_size bytes) and written (n_pages flags).
 * \param err, errlen a message for the caller when the result is -1
 * \return 0 loaded; 1 FILE does not exist (a new store: pages untouched);
 *         -1 FILE exists but cannot be read or is not a store of this size
 *         (pages untouched: the caller should not overwrite it)
 */
int nv_file_load(const char *path, uint8_t *pages, uint8_t *written, uint32_t n_pages, uint32_t page_size,
                 char *err, size_t errlen);

/** Replace FILE atomically with the store. \return 0, or -1 with a message in err (FILE unchanged) */
int nv_file_store(const char *path, const uint8_t *pages, const uint8_t *written, uint32_t n_pages,
                  uint32_t page_size, char *err, size_t errlen);

#endif /* NV_FILE_H */
