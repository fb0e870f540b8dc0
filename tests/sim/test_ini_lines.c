/*
 * The INI reader of every parameter file (sim/ini_lines.h): its rules, each
 * against a hand-written file and the entries or the error it must give.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/ini_lines.h"

/* what the handler saw: "section|key|value|line;" per entry */
typedef struct {
    char log[8192];
    int stop_at; /* return 0 at this entry (1-based); 0: never */
    int n;
} seen_t;

static int record(void *user, const char *section, const char *key, const char *value, int line)
{
    seen_t *s = (seen_t *)user;
    size_t len = strlen(s->log);
    (void)snprintf(s->log + len, sizeof s->log - len, "%s|%s|%s|%d;", section, key, value, line);
    s->n++;
    return s->stop_at == 0 || s->n < s->stop_at;
}

static int parse(const char *text, seen_t *s, char *err, size_t errlen)
{
    memset(s, 0, sizeof *s);
    err[0] = '\0';
    return eha_ini_parse_buffer("f.ini", text, strlen(text), record, s, NULL, err, errlen);
}

static void expect_error(const char *text, const char *needle)
{
    seen_t s;
    char err[512];
    int rc = parse(text, &s, err, sizeof err);
    print_message("  -> %s\n", err);
    assert_int_equal(rc, EHA_INI_ERR_SYNTAX);
    assert_non_null(strstr(err, needle));
}

static void test_ini_parse_should_give_entries_in_order_with_their_lines(void **state)
{
    seen_t s;
    char err[256];
    (void)state;
    assert_int_equal(parse("; comment\n# comment\n\n[a]\nk = v\n  x.y-z_1 =  two words  ; note\n[b]\nk=\n"
                           "n = 1;2\n",
                           &s, err, sizeof err),
                     EHA_INI_OK);
    /* the same key in two sections is two keys; ';' without a blank before it is part of the value */
    assert_string_equal(s.log, "a|k|v|5;a|x.y-z_1|two words|6;b|k||8;b|n|1;2|9;");
}

static void test_ini_parse_should_read_crlf_a_bom_and_a_last_line_without_newline(void **state)
{
    seen_t s;
    char err[256];
    (void)state;
    assert_int_equal(parse("\xEF\xBB\xBF[a]\r\nk = v\r\nm = w", &s, err, sizeof err), EHA_INI_OK);
    assert_string_equal(s.log, "a|k|v|2;a|m|w|3;");
}

static void test_ini_parse_should_refuse_continuation_lines(void **state)
{
    (void)state;
    /* libinih (Debian, multi-line on) took "118.388" as a second value of kp */
    expect_error("[pid]\nkp = 11.8388\n  118.388\n", "f.ini:3: '118.388': an indented line without 'key ='");
    expect_error("[load]\npoints = 0:0 0.5:0 0.5:2000\n\t1.0:2000 1.0:0\n", "f.ini:3:");
}

static void test_ini_parse_should_refuse_repeated_keys_and_sections_with_both_lines(void **state)
{
    (void)state;
    expect_error("[pid]\nkp = 1\nki = 2\nkp = 3\n", "f.ini:4: [pid] kp: repeated key (first at line 2)");
    expect_error("[a]\nk = 1\n[b]\n[a]\nm = 2\n", "f.ini:4: [a]: repeated section header (first at line 1)");
}

static void test_ini_parse_should_refuse_what_is_not_key_equals_value(void **state)
{
    (void)state;
    expect_error("k = 1\n[a]\n", "f.ini:1: k: a key before the first [section]");
    expect_error("[a]\nkp: 5\n", "f.ini:2: 'kp: 5': expected 'key = value'");
    expect_error("[a]\n= 5\n", "f.ini:2: [a]: a line '= value' without a key");
    expect_error("[a]\nk p = 5\n", "f.ini:2: [a] k p: ' ' in a key name");
    expect_error("[a\n", "f.ini:1: a section header without ']'");
    expect_error("[a] junk\n", "f.ini:1: [a]: text after the section header");
    expect_error("[]\n", "f.ini:1: an empty section name");
    expect_error("[a b]\n", "f.ini:1: [a b]: ' ' in a section name");
}

static void test_ini_parse_should_take_lines_up_to_the_limit_and_refuse_longer_ones(void **state)
{
    static char text[2 * EHA_INI_LINE_MAX];
    seen_t s;
    char err[256];
    size_t n;
    (void)state;
    /* [a]\nk = xxx...: the second line exactly EHA_INI_LINE_MAX characters (4 + the value) */
    strcpy(text, "[a]\nk = ");
    n = strlen(text);
    memset(text + n, 'x', EHA_INI_LINE_MAX - 4);
    text[n + EHA_INI_LINE_MAX - 4] = '\0';
    strcat(text, "\r\n");
    assert_int_equal(parse(text, &s, err, sizeof err), EHA_INI_OK);
    assert_int_equal(s.n, 1);
    assert_int_equal((int)strlen(s.log), (int)strlen("a|k||2;") + EHA_INI_LINE_MAX - 4);
    /* one character more */
    text[n + EHA_INI_LINE_MAX - 4] = 'x';
    text[n + EHA_INI_LINE_MAX - 3] = '\n';
    text[n + EHA_INI_LINE_MAX - 2] = '\0';
    expect_error(text, "f.ini:2: the line is longer than 4095 characters");
}

static void test_ini_parse_should_refuse_a_nul_and_count_the_keys(void **state)
{
    static char text[EHA_INI_MAX_KEYS * 16 + 64];
    seen_t s;
    char err[256];
    int i;
    (void)state;
    assert_int_equal(eha_ini_parse_buffer("f.ini", "[a]\nk = 1\0\n", 11, record, &s, NULL, err, sizeof err),
                     EHA_INI_ERR_SYNTAX);
    assert_non_null(strstr(err, "f.ini:2: a NUL character"));
    strcpy(text, "[a]\n");
    for (i = 0; i < EHA_INI_MAX_KEYS; i++) {
        const size_t len = strlen(text);
        (void)snprintf(text + len, sizeof text - len, "k%d = 1\n", i);
    }
    assert_int_equal(parse(text, &s, err, sizeof err), EHA_INI_OK);
    strcat(text, "one_more = 1\n");
    expect_error(text, "more than 256 keys");
}

static void test_ini_parse_should_stop_when_the_handler_says_so(void **state)
{
    seen_t s;
    char err[64];
    int lines = 0;
    (void)state;
    memset(&s, 0, sizeof s);
    s.stop_at = 2;
    assert_int_equal(eha_ini_parse_buffer("f.ini", "[a]\nk = 1\nm = 2\nn = 3\n", 22, record, &s, &lines, err,
                                          sizeof err),
                     EHA_INI_ERR_HANDLER);
    assert_int_equal(s.n, 2);
    assert_int_equal(lines, 3);
    assert_int_equal(eha_ini_parse("/nonexistent/x.ini", record, &s, NULL, err, sizeof err), EHA_INI_ERR_OPEN);
    assert_int_equal(eha_ini_parse_buffer("f.ini", NULL, 1, record, &s, NULL, err, sizeof err), EHA_INI_ERR_OPEN);
}

static void test_ini_number_should_take_decimal_numbers_only(void **state)
{
    static const char *const good[] = { "0", "-1.5", "+2", ".5", "5.", "1e3", "1E-3", "2.5e+2" };
    static const double good_v[] = { 0.0, -1.5, 2.0, 0.5, 5.0, 1e3, 1e-3, 250.0 };
    static const char *const bad[] = { "", "0x10", "inf", "nan", "1e", "1e+", ".", "-", "1,5", "1 2", " 1",
                                       "1.5kg", "1_000" };
    double x;
    size_t i;
    (void)state;
    for (i = 0; i < sizeof good / sizeof good[0]; i++) {
        x = -99.0;
        assert_int_equal(eha_ini_number(good[i], &x), 1);
        assert_true(x == good_v[i]);
    }
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        x = -99.0;
        assert_int_equal(eha_ini_number(bad[i], &x), 0);
        assert_true(x == -99.0); /* untouched */
    }
    assert_int_equal(eha_ini_number("1e999", &x), 1); /* the caller's isfinite() refuses it */
    assert_true(isinf(x));
    assert_string_equal(eha_ini_scan_number("0.5:2000", &x), ":2000");
    assert_true(x == 0.5);
    assert_null(eha_ini_scan_number(NULL, &x));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ini_parse_should_give_entries_in_order_with_their_lines),
        cmocka_unit_test(test_ini_parse_should_read_crlf_a_bom_and_a_last_line_without_newline),
        cmocka_unit_test(test_ini_parse_should_refuse_continuation_lines),
        cmocka_unit_test(test_ini_parse_should_refuse_repeated_keys_and_sections_with_both_lines),
        cmocka_unit_test(test_ini_parse_should_refuse_what_is_not_key_equals_value),
        cmocka_unit_test(test_ini_parse_should_take_lines_up_to_the_limit_and_refuse_longer_ones),
        cmocka_unit_test(test_ini_parse_should_refuse_a_nul_and_count_the_keys),
        cmocka_unit_test(test_ini_parse_should_stop_when_the_handler_says_so),
        cmocka_unit_test(test_ini_number_should_take_decimal_numbers_only),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
