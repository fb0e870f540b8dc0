/* The INI reader (sim/ini_lines.h). */
#include "sim/ini_lines.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* where the lines come from: a file or a buffer */
typedef struct {
    FILE *f;
    const char *text;
    size_t len, pos;
} src_t;

static int src_getc(src_t *s)
{
    if (s->f != NULL) {
        return fgetc(s->f);
    }
    if (s->pos >= s->len) {
        return EOF;
    }
    return (unsigned char)s->text[s->pos++];
}

typedef struct {
    char name[EHA_INI_NAME_MAX + 1];
    int line;
} sec_seen_t;

typedef struct {
    int section;  /* index into sections */
    char key[EHA_INI_NAME_MAX + 1];
    int line;
} key_seen_t;

typedef struct {
    const char *name; /* the file, for messages */
    char *err;
    size_t errlen;
    int line;
    int n_sec, n_key;
    int cur;          /* current section, -1 before the first */
    sec_seen_t sec[EHA_INI_MAX_SECTIONS];
    key_seen_t key[EHA_INI_MAX_KEYS];
    char buf[EHA_INI_LINE_MAX + 2];
} reader_t;

/* Format a message into err[errlen] if the caller gave a buffer (a macro, not a
 * varargs function: C99 variadic macros keep the format checkable). */
#define say(r, ...)                                                              \
    do {                                                                         \
        if ((r)->err != NULL && (r)->errlen > 0u) {                              \
            (void)snprintf((r)->err, (r)->errlen, __VA_ARGS__);                  \
        }                                                                        \
    } while (0)

static int is_blank(char c)
{
    return c == ' ' || c == '\t';
}

static int is_name_char(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '.' || c == '-';
}

static char *rstrip(char *s)
{
    size_t n = strlen(s);
    while (n > 0u && is_blank(s[n - 1u])) {
        s[--n] = '\0';
    }
    return s;
}

/* cut an inline comment: a ';' after a blank */
static void cut_comment(char *s)
{
    char *p;
    for (p = s; *p != '\0'; p++) {
        if (*p == ';' && p > s && is_blank(p[-1])) {
            *p = '\0';
            return;
        }
    }
}

/* the name's first bad character, or NULL if it is a valid name */
static const char *bad_name_char(const char *s)
{
    for (; *s != '\0'; s++) {
        if (!is_name_char(*s)) {
            return s;
        }
    }
    return NULL;
}

/* one line without its end: 1 (read), 0 (end of input), -1 (error in r->err) */
static int read_line(reader_t *r, src_t *s)
{
    size_t n = 0;
    int c = src_getc(s);
    if (c == EOF) {
        return 0;
    }
    r->line++;
    while (c != EOF && c != '\n') {
        if (c == '\0') {
            say(r, "%s:%d: a NUL character (this is not a text file)", r->name, r->line);
            return -1;
        }
        if (n >= EHA_INI_LINE_MAX + 1u) {
            say(r, "%s:%d: the line is longer than %d characters (the reader's limit)", r->name, r->line,
                EHA_INI_LINE_MAX);
            return -1;
        }
        r->buf[n++] = (char)c;
        c = src_getc(s);
    }
    if (n > 0u && r->buf[n - 1u] == '\r') {
        n--; /* CR LF */
    }
    if (n > EHA_INI_LINE_MAX) {
        say(r, "%s:%d: the line is longer than %d characters (the reader's limit)", r->name, r->line,
            EHA_INI_LINE_MAX);
        return -1;
    }
    r->buf[n] = '\0';
    return 1;
}

/* "[name]": 0, or -1 with the message */
static int on_section(reader_t *r, char *s)
{
    char *end = strchr(s, ']');
    const char *bad;
    int i;
    if (end == NULL) {
        say(r, "%s:%d: a section header without ']'", r->name, r->line);
        return -1;
    }
    *end = '\0';
    cut_comment(end + 1);
    if (rstrip(end + 1)[0] != '\0') {
        say(r, "%s:%d: [%s]: text after the section header: '%s'", r->name, r->line, s + 1, end + 1);
        return -1;
    }
    s++;
    if (s[0] == '\0') {
        say(r, "%s:%d: an empty section name '[]'", r->name, r->line);
        return -1;
    }
    if (strlen(s) > EHA_INI_NAME_MAX) {
        say(r, "%s:%d: a section name longer than %d characters", r->name, r->line, EHA_INI_NAME_MAX);
        return -1;
    }
    bad = bad_name_char(s);
    if (bad != NULL) {
        say(r, "%s:%d: [%s]: '%c' in a section name (letters, digits, '_', '.', '-')", r->name, r->line, s, *bad);
        return -1;
    }
    for (i = 0; i < r->n_sec; i++) {
        if (strcmp(r->sec[i].name, s) == 0) {
            say(r, "%s:%d: [%s]: repeated section header (first at line %d): give each section once",
                r->name, r->line, s, r->sec[i].line);
            return -1;
        }
    }
    if (r->n_sec >= EHA_INI_MAX_SECTIONS) {
        say(r, "%s:%d: [%s]: more than %d sections", r->name, r->line, s, EHA_INI_MAX_SECTIONS);
        return -1;
    }
    memcpy(r->sec[r->n_sec].name, s, strlen(s) + 1u);
    r->sec[r->n_sec].line = r->line;
    r->cur = r->n_sec++;
    return 0;
}

/* "key = value": 1 (go on), 0 (the handler stopped), -1 (error in r->err) */
static int on_key(reader_t *r, char *s, int indented, eha_ini_handler_t handler, void *user)
{
    char *eq = strchr(s, '=');
    char *val;
    const char *bad;
    const char *sec;
    int i;
    if (eq == NULL) {
        cut_comment(s);
        if (indented) {
            say(r, "%s:%d: '%s': an indented line without 'key =' (continuation lines are not read: "
                   "give the whole value on the key's line)", r->name, r->line, rstrip(s));
        } else {
            say(r, "%s:%d: '%s': expected 'key = value', '[section]' or a comment", r->name, r->line, rstrip(s));
        }
        return -1;
    }
    *eq = '\0';
    rstrip(s);
    val = eq + 1;
    while (is_blank(*val)) {
        val++;
    }
    if (r->cur < 0) {
        say(r, "%s:%d: %s: a key before the first [section]", r->name, r->line, s);
        return -1;
    }
    sec = r->sec[r->cur].name;
    if (s[0] == '\0') {
        say(r, "%s:%d: [%s]: a line '= value' without a key", r->name, r->line, sec);
        return -1;
    }
    if (strlen(s) > EHA_INI_NAME_MAX) {
        say(r, "%s:%d: [%s]: a key longer than %d characters", r->name, r->line, sec, EHA_INI_NAME_MAX);
        return -1;
    }
    bad = bad_name_char(s);
    if (bad != NULL) {
        say(r, "%s:%d: [%s] %s: '%c' in a key name (letters, digits, '_', '.', '-')", r->name, r->line, sec, s,
            *bad);
        return -1;
    }
    for (i = 0; i < r->n_key; i++) {
        if (r->key[i].section == r->cur && strcmp(r->key[i].key, s) == 0) {
            say(r, "%s:%d: [%s] %s: repeated key (first at line %d): give each key once", r->name, r->line, sec,
                s, r->key[i].line);
            return -1;
        }
    }
    if (r->n_key >= EHA_INI_MAX_KEYS) {
        say(r, "%s:%d: [%s] %s: more than %d keys", r->name, r->line, sec, s, EHA_INI_MAX_KEYS);
        return -1;
    }
    r->key[r->n_key].section = r->cur;
    memcpy(r->key[r->n_key].key, s, strlen(s) + 1u);
    r->key[r->n_key].line = r->line;
    r->n_key++;
    cut_comment(val);
    rstrip(val);
    return handler(user, sec, s, val, r->line) != 0 ? 1 : 0;
}

static int parse(reader_t *r, src_t *s, eha_ini_handler_t handler, void *user, int *lines_read)
{
    int rc = EHA_INI_OK;
    r->line = 0;
    r->n_sec = r->n_key = 0;
    r->cur = -1;
    for (;;) {
        char *p;
        int got = read_line(r, s);
        if (got <= 0) {
            rc = (got < 0) ? EHA_INI_ERR_SYNTAX : EHA_INI_OK;
            break;
        }
        p = r->buf;
        if (r->line == 1 && (unsigned char)p[0] == 0xEFu && (unsigned char)p[1] == 0xBBu &&
            (unsigned char)p[2] == 0xBFu) {
            p += 3; /* UTF-8 byte order mark */
        }
        while (is_blank(*p)) {
            p++;
        }
        if (*p == '\0' || *p == ';' || *p == '#') {
            continue;
        }
        if (*p == '[') {
            if (on_section(r, p) != 0) {
                rc = EHA_INI_ERR_SYNTAX;
                break;
            }
            continue;
        }
        got = on_key(r, p, p != r->buf, handler, user);
        if (got <= 0) {
            rc = (got < 0) ? EHA_INI_ERR_SYNTAX : EHA_INI_ERR_HANDLER;
            break;
        }
    }
    if (lines_read != NULL) {
        *lines_read = r->line;
    }
    return rc;
}

/* The reader's tables (about 47 kB, on the stack of these host-only functions: no heap, no static). */
int eha_ini_parse_buffer(const char *name, const char *text, size_t len, eha_ini_handler_t handler, void *user,
                         int *lines_read, char *err, size_t errlen)
{
    reader_t r;
    src_t s;
    if (name == NULL || (text == NULL && len > 0u) || handler == NULL) {
        return EHA_INI_ERR_OPEN;
    }
    r.name = name;
    r.err = err;
    r.errlen = errlen;
    s.f = NULL;
    s.text = text;
    s.len = len;
    s.pos = 0;
    return parse(&r, &s, handler, user, lines_read);
}

int eha_ini_parse(const char *path, eha_ini_handler_t handler, void *user, int *lines_read, char *err,
                  size_t errlen)
{
    reader_t r;
    src_t s;
    int rc;
    if (path == NULL || handler == NULL) {
        errno = EINVAL;
        return EHA_INI_ERR_OPEN;
    }
    s.f = fopen(path, "rb");
    if (s.f == NULL) {
        return EHA_INI_ERR_OPEN;
    }
    r.name = path;
    r.err = err;
    r.errlen = errlen;
    s.text = NULL;
    s.len = s.pos = 0;
    rc = parse(&r, &s, handler, user, lines_read);
    if (rc == EHA_INI_OK && ferror(s.f)) {
        say(&r, "%s:%d: read error", path, r.line);
        rc = EHA_INI_ERR_SYNTAX;
    }
    (void)fclose(s.f);
    return rc;
}

const char *eha_ini_scan_number(const char *s, double *out)
{
    const char *c = s;
    char buf[128];
    size_t n;
    int digits = 0;
    if (s == NULL || out == NULL) {
        return NULL;
    }
    if (*c == '+' || *c == '-') {
        ++c;
    }
    while (*c >= '0' && *c <= '9') {
        ++c;
        ++digits;
    }
    if (*c == '.') {
        ++c;
        while (*c >= '0' && *c <= '9') {
            ++c;
            ++digits;
        }
    }
    if (digits == 0) {
        return NULL;
    }
    if (*c == 'e' || *c == 'E') {
        const char *e = c + 1;
        int ed = 0;
        if (*e == '+' || *e == '-') {
            ++e;
        }
        while (*e >= '0' && *e <= '9') {
            ++e;
            ++ed;
        }
        if (ed == 0) {
            return NULL; /* "1e" or "1e+": not a number */
        }
        c = e;
    }
    /* strtod on a copy of exactly the scanned span: it reads no further */
    n = (size_t)(c - s);
    if (n >= sizeof buf) {
        return NULL;
    }
    memcpy(buf, s, n);
    buf[n] = '\0';
    *out = strtod(buf, NULL); /* overflow: +-HUGE_VAL, for the caller's isfinite() */
    return c;
}

int eha_ini_number(const char *s, double *out)
{
    double x = 0.0;
    const char *end = eha_ini_scan_number(s, &x);
    if (end == NULL || *end != '\0') {
        return 0;
    }
    *out = x;
    return 1;
}
