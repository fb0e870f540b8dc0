/*
 * The INI reader of every parameter file of the project (host only): the plant
 * parameter files, the SIL's scenario files and its controller parameter files.
 * Our own reader, not libinih: Debian's libinih has its options compiled in (a
 * 200-character line limit, multi-line values from indented lines, the last of
 * a repeated key taken silently, ':' as a second delimiter), and none of them
 * can be changed at run time.  The rules (docs/sil_reference.md, "INI files"):
 *
 * - one entry a line: "[section]", "key = value", a comment (the first non-blank
 *   character ';' or '#') or a blank line; a ';' after a blank starts a comment
 *   to the end of the line; blanks around names and values are dropped;
 * - names (sections, keys) are letters, digits, '_', '.' and '-';
 * - no continuation lines: an indented line is read like any other line, so an
 *   indented value without "key =" is an error;
 * - a key before the first [section], a repeated [section] header and a repeated
 *   key of a section are errors naming both lines;
 * - at most EHA_INI_LINE_MAX characters a line, EHA_INI_NAME_MAX a name and
 *   EHA_INI_MAX_KEYS keys and EHA_INI_MAX_SECTIONS sections a file, each with an error;
 *   a NUL character is an error; a UTF-8 byte order mark and CR LF line ends are read;
 * - numbers (eha_ini_number) are decimal: [+-]digits[.digits][(e|E)[+-]digits].
 *
 * Errors are "file:line: [section] key: what is wrong" (the parts that exist).
 */
#ifndef EHA_INI_LINES_H
#define EHA_INI_LINES_H

#include <stddef.h>

#define EHA_INI_LINE_MAX 4095     /* characters a line, without the line end */
#define EHA_INI_NAME_MAX 127      /* characters a section or key name */
#define EHA_INI_MAX_KEYS 256      /* keys a file */
#define EHA_INI_MAX_SECTIONS 64   /* [section] headers a file */

enum {
    EHA_INI_OK = 0,
    EHA_INI_ERR_OPEN = -1,    /* the file cannot be opened (errno is kept; err is not written) */
    EHA_INI_ERR_SYNTAX = -2,  /* the file breaks a rule above: err says where and why */
    EHA_INI_ERR_HANDLER = -3  /* the handler returned 0 (it wrote its own message) */
};

/* Called once per key in file order: non-zero to go on, 0 to stop (EHA_INI_ERR_HANDLER). */
typedef int (*eha_ini_handler_t)(void *user, const char *section, const char *key, const char *value, int line);

/*
 * Reads the file at path: EHA_INI_OK or one of the errors above, with the
 * message in err[errlen] (may be NULL) for EHA_INI_ERR_SYNTAX.  *lines_read (may
 * be NULL) receives the number of lines read.
 */
int eha_ini_parse(const char *path, eha_ini_handler_t handler, void *user, int *lines_read, char *err,
                  size_t errlen);

/* The same on len bytes of text (need not end in a NUL); name stands for the file in messages. */
int eha_ini_parse_buffer(const char *name, const char *text, size_t len, eha_ini_handler_t handler, void *user,
                         int *lines_read, char *err, size_t errlen);

/*
 * A decimal number at s ([+-]digits[.digits][(e|E)[+-]digits], at least one
 * digit of mantissa; no hex, no inf or nan): the character after it, with the
 * value (+-HUGE_VAL on overflow: check isfinite) in *out; NULL if s does not
 * start with one.
 */
const char *eha_ini_scan_number(const char *s, double *out);

/* The whole string s as a decimal number (as eha_ini_scan_number): 1, or 0 if it is not one. */
int eha_ini_number(const char *s, double *out);

#endif /* EHA_INI_LINES_H */
