/*
 * The --nv store file of the virtual ECU (nv_file.h).
 */
#include "nv_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int nv_file_load(const char *path, uint8_t *pages, uint8_t *written, uint32_t n_pages, uint32_t page_size,
                 char *err, size_t errlen)
{
    const long want = (long)n_pages * (long)(1u + page_size);
    FILE *f;
    long size;
    uint32_t p;
    if (path == NULL || pages == NULL || written == NULL) {
        (void)snprintf(err, errlen, "nv_file_load: NULL argument");
        return -1;
    }
    f = fopen(path, "rb");
    if (f == NULL) {
        if (errno == ENOENT) {
            return 1;
        }
        (void)snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return -1;
    }
    if (fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        (void)snprintf(err, errlen, "%s: cannot read: %s", path, strerror(errno));
        fclose(f);
        return -1;
    }
    if (size != want) {
        (void)snprintf(err, errlen, "%s: %ld bytes, a store of %u pages of %u bytes has %ld: not this build's store",
                       path, size, (unsigned)n_pages, (unsigned)page_size, want);
        fclose(f);
        return -1;
    }
    for (p = 0; p < n_pages; p++) {
        unsigned char flag;
        if (fread(&flag, 1, 1, f) != 1 || fread(pages + (size_t)p * page_size, 1, page_size, f) != page_size ||
            flag > 1u) {
            (void)snprintf(err, errlen, "%s: page %u: %s", path, (unsigned)p,
                           ferror(f) ? strerror(errno) : "bad page flag (not a store file)");
            fclose(f);
            return -1;
        }
        written[p] = flag;
    }
    fclose(f);
    return 0;
}

static int write_all(int fd, const void *buf, size_t n)
{
    const unsigned char *b = (const unsigned char *)buf;
    while (n > 0u) {
        const ssize_t w = write(fd, b, n);
        if (w < 0) {
            if (errno == EINTR) {
                continue;
            }
            return -1;
        }
        b += w;
        n -= (size_t)w;
    }
    return 0;
}

int nv_file_store(const char *path, const uint8_t *pages, const uint8_t *written, uint32_t n_pages,
                  uint32_t page_size, char *err, size_t errlen)
{
    char tmp[4096], dir[4096];
    const char *slash;
    int fd, dfd;
    uint32_t p;
    if (path == NULL || pages == NULL || written == NULL) {
        (void)snprintf(err, errlen, "nv_file_store: NULL argument");
        return -1;
    }
    if (snprintf(tmp, sizeof tmp, "%s.tmp.XXXXXX", path) >= (int)sizeof tmp) {
        (void)snprintf(err, errlen, "%s: path too long", path);
        return -1;
    }
    /* the temporary file in the same directory: rename() does not cross file systems */
    fd = mkstemp(tmp);
    if (fd < 0) {
        (void)snprintf(err, errlen, "%s: cannot create a temporary file: %s", path, strerror(errno));
        return -1;
    }
    for (p = 0; p < n_pages; p++) {
        const unsigned char flag = written[p] ? 1u : 0u;
        if (write_all(fd, &flag, 1u) != 0 || write_all(fd, pages + (size_t)p * page_size, page_size) != 0) {
            break;
        }
    }
    if (p != n_pages || fsync(fd) != 0) {
        (void)snprintf(err, errlen, "%s: cannot write %s: %s", path, tmp, strerror(errno));
        (void)close(fd);
        (void)unlink(tmp);
        return -1;
    }
    if (close(fd) != 0 || rename(tmp, path) != 0) {
        (void)snprintf(err, errlen, "%s: cannot replace the file: %s", path, strerror(errno));
        (void)unlink(tmp);
        return -1;
    }
    /* make the rename durable: fsync the directory that holds the entry */
    slash = strrchr(path, '/');
    if (slash == NULL) {
        (void)snprintf(dir, sizeof dir, ".");
    } else if (slash == path) {
        (void)snprintf(dir, sizeof dir, "/");
    } else {
        (void)snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
    }
    dfd = open(dir, O_RDONLY | O_DIRECTORY);
    if (dfd < 0 || fsync(dfd) != 0) {
        (void)snprintf(err, errlen, "%s: written, but the directory %s could not be synced: %s", path, dir,
                       strerror(errno));
        if (dfd >= 0) {
            (void)close(dfd);
        }
        return -1;
    }
    (void)close(dfd);
    return 0;
}
