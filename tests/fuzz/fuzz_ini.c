/*
 * libFuzzer target of the INI reader of every parameter file
 * (host_sim/src/ini_lines.c) and of the loaders behind it: the SIL's scenario
 * files (host_sim/sil/scenario.c), its controller parameter files
 * (host_sim/sil/ctl_params.c) and the plant parameter files
 * (host_sim/src/eha_params_ini.c).  Run by `make fuzz-ini` (mk/can.mk): a short
 * run in `make test`, a long one in `make fuzz`.
 *
 * The input is the file.  The harness checks the reader's contract on it:
 * - the call returns one of its statuses, and a syntax error has a message that
 *   starts with "name:line: " where line is the last line read;
 * - every entry has a known section (a valid name) and a valid key name, its
 *   value has no blank at either end and no NUL, its line is within the lines
 *   read and not before the previous entry's, and no (section, key) comes twice;
 * - the same text read twice gives the same entries (no hidden state).
 * Then the same bytes, as a file, go through the three loaders, whose errors
 * must start with the file's name (no crash, no leak, no undefined behaviour:
 * ASan and UBSan are on).
 */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sim/eha_params_ini.h"
#include "sim/ini_lines.h"
#include "ctl_params.h"
#include "scenario.h"

#define FZ_MAX_ENTRIES EHA_INI_MAX_KEYS

typedef struct {
    int n;
    int last_line;
    uint32_t hash; /* of every entry, in order */
    char sec[FZ_MAX_ENTRIES][EHA_INI_NAME_MAX + 1];
    char key[FZ_MAX_ENTRIES][EHA_INI_NAME_MAX + 1];
} fz_seen_t;

static int valid_name(const char *s)
{
    size_t n = strlen(s);
    if (n == 0u || n > EHA_INI_NAME_MAX) {
        return 0;
    }
    for (; *s != '\0'; s++) {
        const char c = *s;
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
              c == '.' || c == '-')) {
            return 0;
        }
    }
    return 1;
}

static uint32_t fnv(uint32_t h, const char *s)
{
    for (; *s != '\0'; s++) {
        h = (h ^ (uint8_t)*s) * 16777619u;
    }
    return (h ^ 0xffu) * 16777619u;
}

static int check_entry(void *user, const char *section, const char *key, const char *value, int line)
{
    fz_seen_t *s = (fz_seen_t *)user;
    size_t vlen = strlen(value);
    int i;
    if (!valid_name(section) || !valid_name(key)) {
        abort();
    }
    if (vlen > 0u && (value[0] == ' ' || value[0] == '\t' || value[vlen - 1u] == ' ' || value[vlen - 1u] == '\t')) {
        abort();
    }
    if (vlen > EHA_INI_LINE_MAX || line < 1 || line < s->last_line || s->n >= FZ_MAX_ENTRIES) {
        abort();
    }
    for (i = 0; i < s->n; i++) {
        if (strcmp(s->sec[i], section) == 0 && strcmp(s->key[i], key) == 0) {
            abort(); /* a repeated key reached the handler */
        }
    }
    memcpy(s->sec[s->n], section, strlen(section) + 1u);
    memcpy(s->key[s->n], key, strlen(key) + 1u);
    s->n++;
    s->last_line = line;
    s->hash = fnv(fnv(fnv(s->hash, section), key), value);
    return 1;
}

static void read_buffer(const uint8_t *data, size_t size, fz_seen_t *s, int *rc, int *lines, char *err,
                        size_t errlen)
{
    memset(s, 0, sizeof *s);
    s->hash = 2166136261u;
    err[0] = '\0';
    *rc = eha_ini_parse_buffer("fz.ini", (const char *)data, size, check_entry, s, lines, err, errlen);
}

static void check_loaders(const uint8_t *data, size_t size)
{
    char path[64], err[512];
    FILE *f;
    sil_scenario_t *sc;
    sil_ctl_params_t cp;
    eha_params_t pp;
    int k;
    (void)snprintf(path, sizeof path, "/tmp/fuzz_ini_%ld.ini", (long)getpid());
    f = fopen(path, "wb");
    if (f == NULL) {
        return;
    }
    if (size > 0u && fwrite(data, 1u, size, f) != size) {
        (void)fclose(f);
        return;
    }
    (void)fclose(f);
    sc = (sil_scenario_t *)malloc(sizeof *sc);
    if (sc != NULL) {
        err[0] = '\0';
        if (sil_scenario_load(path, sc, err, sizeof err) != 0 && strncmp(err, path, strlen(path)) != 0) {
            abort();
        }
        free(sc);
    }
    for (k = 0; k < (int)SIL_CTL_COUNT; k++) {
        err[0] = '\0';
        if (sil_ctl_params_load(path, (sil_ctl_kind_t)k, &cp, err, sizeof err) != 0 &&
            strncmp(err, path, strlen(path)) != 0) {
            abort();
        }
    }
    err[0] = '\0';
    if (eha_params_load_ini(path, &pp, err, sizeof err) != EHA_OK && strncmp(err, path, strlen(path)) != 0) {
        abort();
    }
    (void)unlink(path);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_seen_t a, b;
    char err[512], err2[512];
    int rc, rc2, lines = -1, lines2 = -1;
    read_buffer(data, size, &a, &rc, &lines, err, sizeof err);
    if (rc != EHA_INI_OK && rc != EHA_INI_ERR_SYNTAX) {
        abort(); /* the handler never stops, the buffer is never NULL */
    }
    if (lines < 0 || a.last_line > lines) {
        abort();
    }
    if (rc == EHA_INI_ERR_SYNTAX) {
        char where[64];
        (void)snprintf(where, sizeof where, "fz.ini:%d: ", lines);
        if (strncmp(err, where, strlen(where)) != 0) {
            abort();
        }
    }
    read_buffer(data, size, &b, &rc2, &lines2, err2, sizeof err2);
    if (rc2 != rc || lines2 != lines || a.n != b.n || a.hash != b.hash || strcmp(err, err2) != 0) {
        abort();
    }
    check_loaders(data, size);
    return 0;
}
