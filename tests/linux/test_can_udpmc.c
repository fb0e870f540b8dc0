/*
 * The Linux port's CAN transports without a bus: the udp_multicast codec
 * against python-can 4.6.1's wire format (the 157 bytes its pack_message
 * writes for Message(arbitration_id=0x123, data=[1,2,3],
 * is_extended_id=False, timestamp=1.5); tests/python/test_can_udpmc_interop.py
 * checks them against python-can itself), the strict decoder, the counting
 * of dropped datagrams, the filters and the spec parser; on real loopback
 * multicast sockets, the kernel's drop count (SO_RXQ_OVFL, SO_MEMINFO) and the
 * receive buffer.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>
#include <msgpack.h>

#include <sys/socket.h>

#include <asm/socket.h>      /* SO_MEMINFO */
#include <linux/sock_diag.h> /* SK_MEMINFO_DROPS */

#include "can_port.h"
#include "can_udpmc_codec.h"

static const char VECTOR_HEX[] =
    "8ba974696d657374616d70cb3ff8000000000000ae6172626974726174696f6e5f6964cd0123ae69735f657874656e6465645f6964"
    "c2af69735f72656d6f74655f6672616d65c2ae69735f6572726f725f6672616d65c2a76368616e6e656cc0a3646c6303a46461"
    "7461c403010203a569735f6664c2ae626974726174655f737769746368c2b56572726f725f73746174655f696e64696361746f"
    "72c2";

static size_t unhex(const char *s, uint8_t *out, size_t cap)
{
    size_t n = 0;
    while (s[0] != '\0' && s[1] != '\0' && n < cap) {
        unsigned v;
        assert_int_equal(sscanf(s, "%2x", &v), 1);
        out[n++] = (uint8_t)v;
        s += 2;
    }
    return n;
}

static size_t vector(uint8_t *out)
{
    const size_t n = unhex(VECTOR_HEX, out, 256);
    assert_int_equal(n, 157);
    return n;
}

static ecu_can_frame_t example_frame(void)
{
    ecu_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = 0x123u;
    f.len = 3u;
    f.data[0] = 1u;
    f.data[1] = 2u;
    f.data[2] = 3u;
    return f;
}

/* ---- a datagram builder (msgpack-c into a heap buffer; tests only) ---------- */
enum { V_F64, V_F32, V_UINT, V_NEG, V_BOOL, V_NIL, V_STR, V_BIN, V_ARRAY };
typedef struct {
    const char *key;
    int kind;
    double f;
    uint64_t u;
    int64_t i;
    const char *s;
    const uint8_t *b;
    size_t n;
} field_t;

/* the 11 fields python-can writes for the example frame */
static size_t std_fields(field_t *f)
{
    static const uint8_t d[3] = { 1, 2, 3 };
    size_t n = 0;
    memset(f, 0, 16 * sizeof *f);
    f[n].key = "timestamp"; f[n].kind = V_F64; f[n].f = 1.5; n++;
    f[n].key = "arbitration_id"; f[n].kind = V_UINT; f[n].u = 0x123; n++;
    f[n].key = "is_extended_id"; f[n].kind = V_BOOL; f[n].u = 0; n++;
    f[n].key = "is_remote_frame"; f[n].kind = V_BOOL; n++;
    f[n].key = "is_error_frame"; f[n].kind = V_BOOL; n++;
    f[n].key = "channel"; f[n].kind = V_NIL; n++;
    f[n].key = "dlc"; f[n].kind = V_UINT; f[n].u = 3; n++;
    f[n].key = "data"; f[n].kind = V_BIN; f[n].b = d; f[n].n = 3; n++;
    f[n].key = "is_fd"; f[n].kind = V_BOOL; n++;
    f[n].key = "bitrate_switch"; f[n].kind = V_BOOL; n++;
    f[n].key = "error_state_indicator"; f[n].kind = V_BOOL; n++;
    return n;
}

static field_t *field(field_t *f, size_t n, const char *key)
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (strcmp(f[i].key, key) == 0) {
            return &f[i];
        }
    }
    fail_msg("no field %s", key);
    return NULL;
}

static size_t build(uint8_t *out, size_t cap, const field_t *f, size_t n)
{
    msgpack_sbuffer sb;
    msgpack_packer pk;
    size_t i, len;
    msgpack_sbuffer_init(&sb);
    msgpack_packer_init(&pk, &sb, msgpack_sbuffer_write);
    msgpack_pack_map(&pk, n);
    for (i = 0; i < n; i++) {
        msgpack_pack_str_with_body(&pk, f[i].key, strlen(f[i].key));
        switch (f[i].kind) {
        case V_F64: msgpack_pack_double(&pk, f[i].f); break;
        case V_F32: msgpack_pack_float(&pk, (float)f[i].f); break;
        case V_UINT: msgpack_pack_uint64(&pk, f[i].u); break;
        case V_NEG: msgpack_pack_int64(&pk, f[i].i); break;
        case V_BOOL: if (f[i].u) { msgpack_pack_true(&pk); } else { msgpack_pack_false(&pk); } break;
        case V_NIL: msgpack_pack_nil(&pk); break;
        case V_STR: msgpack_pack_str_with_body(&pk, f[i].s, strlen(f[i].s)); break;
        case V_BIN: msgpack_pack_bin_with_body(&pk, f[i].b, f[i].n); break;
        case V_ARRAY: msgpack_pack_array(&pk, 1); msgpack_pack_uint8(&pk, 1); break;
        default: fail();
        }
    }
    assert_true(sb.size <= cap);
    memcpy(out, sb.data, sb.size);
    len = sb.size;
    msgpack_sbuffer_destroy(&sb);
    return len;
}

static int decode_fields(const field_t *f, size_t n, ecu_can_frame_t *fr)
{
    uint8_t buf[512];
    const size_t len = build(buf, sizeof buf, f, n);
    return can_udpmc_decode(buf, len, fr, NULL);
}

/* ---- encoder ------------------------------------------------------------------- */

static void test_the_example_frame_should_encode_to_the_157_byte_vector(void **state)
{
    uint8_t want[256], got[CAN_UDPMC_MAX_ENCODED];
    const ecu_can_frame_t f = example_frame();
    size_t n = 0;
    const size_t wn = vector(want);
    (void)state;
    assert_int_equal(can_udpmc_encode(&f, 1.5, got, sizeof got, &n), CAN_UDPMC_OK);
    assert_int_equal(n, wn);
    assert_memory_equal(got, want, wn);
}

static void test_the_builder_should_match_the_vector_too(void **state)
{
    field_t f[16];
    uint8_t want[256], got[512];
    const size_t n = std_fields(f);
    (void)state;
    assert_int_equal(build(got, sizeof got, f, n), vector(want));
    assert_memory_equal(got, want, 157);
}

static void test_the_encoder_should_refuse_frames_it_cannot_send(void **state)
{
    ecu_can_frame_t f = example_frame();
    uint8_t buf[CAN_UDPMC_MAX_ENCODED];
    size_t n = 0;
    (void)state;
    f.len = 9u;
    assert_int_equal(can_udpmc_encode(&f, 0.0, buf, sizeof buf, &n), CAN_UDPMC_ERR_ARG);
    f = example_frame();
    f.id = 0x800u;
    assert_int_equal(can_udpmc_encode(&f, 0.0, buf, sizeof buf, &n), CAN_UDPMC_ERR_ARG);
    f.ext = 1u;
    f.id = 0x20000000u;
    assert_int_equal(can_udpmc_encode(&f, 0.0, buf, sizeof buf, &n), CAN_UDPMC_ERR_ARG);
    f = example_frame();
    assert_int_equal(can_udpmc_encode(&f, 1.5, buf, 156, &n), CAN_UDPMC_ERR_ARG); /* one byte short */
    assert_int_equal(can_udpmc_encode(&f, 1.5, buf, 157, &n), CAN_UDPMC_OK);
    assert_int_equal(can_udpmc_encode(NULL, 0.0, buf, sizeof buf, &n), CAN_UDPMC_ERR_ARG);
}

/* ---- decoder: good datagrams ----------------------------------------------------- */

static void test_the_vector_should_decode_and_round_trip(void **state)
{
    uint8_t v[256], again[CAN_UDPMC_MAX_ENCODED];
    ecu_can_frame_t f, want = example_frame();
    double ts = -1.0;
    size_t n = vector(v), n2 = 0;
    (void)state;
    assert_int_equal(can_udpmc_decode(v, n, &f, &ts), CAN_UDPMC_OK);
    assert_int_equal(f.id, 0x123);
    assert_int_equal(f.ext, 0);
    assert_int_equal(f.len, 3);
    assert_memory_equal(f.data, want.data, 8);
    assert_true(ts == 1.5);
    assert_int_equal(can_udpmc_encode(&f, ts, again, sizeof again, &n2), CAN_UDPMC_OK);
    assert_int_equal(n2, n);
    assert_memory_equal(again, v, n);
}

static void test_every_id_width_and_length_should_round_trip(void **state)
{
    static const uint32_t ids[] = { 0u, 0x7Fu, 0x80u, 0xFFu, 0x100u, 0x7FFu };
    static const uint32_t xids[] = { 0u, 0x800u, 0xFFFFu, 0x10000u, 0x1FFFFFFFu };
    uint8_t buf[CAN_UDPMC_MAX_ENCODED];
    size_t i, len;
    (void)state;
    for (len = 0; len <= 8u; len++) {
        for (i = 0; i < sizeof ids / sizeof ids[0] + sizeof xids / sizeof xids[0]; i++) {
            ecu_can_frame_t f, g;
            size_t n = 0, k;
            double ts = 0.0;
            memset(&f, 0, sizeof f);
            f.ext = (uint8_t)(i >= sizeof ids / sizeof ids[0]);
            f.id = f.ext ? xids[i - sizeof ids / sizeof ids[0]] : ids[i];
            f.len = (uint8_t)len;
            for (k = 0; k < len; k++) {
                f.data[k] = (uint8_t)(0xA0u + k);
            }
            assert_int_equal(can_udpmc_encode(&f, 1700000000.25, buf, sizeof buf, &n), CAN_UDPMC_OK);
            assert_true(n <= CAN_UDPMC_MAX_ENCODED);
            assert_int_equal(can_udpmc_decode(buf, n, &g, &ts), CAN_UDPMC_OK);
            assert_memory_equal(&f, &g, sizeof f);
            assert_true(ts == 1700000000.25);
        }
    }
}

static void test_missing_keys_should_take_the_defaults_of_can_message(void **state)
{
    field_t f[16];
    ecu_can_frame_t fr;
    uint8_t empty_map = 0x80u;
    size_t n = std_fields(f);
    (void)state;
    /* no dlc: len(data) */
    f[6] = f[--n];
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_OK);
    assert_int_equal(fr.len, 3);
    /* no is_extended_id: True (an extended frame) */
    n = std_fields(f);
    f[2] = f[--n];
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_OK);
    assert_int_equal(fr.ext, 1);
    assert_int_equal(fr.id, 0x123);
    /* {} is Message(): extended id 0, no data */
    assert_int_equal(can_udpmc_decode(&empty_map, 1, &fr, NULL), CAN_UDPMC_OK);
    assert_int_equal(fr.ext, 1);
    assert_int_equal(fr.id, 0);
    assert_int_equal(fr.len, 0);
}

static void test_other_accepted_forms(void **state)
{
    field_t f[16];
    ecu_can_frame_t fr;
    size_t n = std_fields(f);
    (void)state;
    field(f, n, "channel")->kind = V_STR;
    field(f, n, "channel")->s = "vcan0";
    field(f, n, "timestamp")->kind = V_F32;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_OK);
    field(f, n, "timestamp")->kind = V_UINT;
    field(f, n, "timestamp")->u = 12;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_OK);
    /* data nil with dlc 0 */
    field(f, n, "data")->kind = V_NIL;
    field(f, n, "dlc")->u = 0;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_OK);
    assert_int_equal(fr.len, 0);
}

static void test_remote_frames_should_carry_a_dlc_and_no_data(void **state)
{
    static const uint8_t none[1] = { 0 };
    field_t f[16];
    ecu_can_frame_t fr, g;
    uint8_t buf[CAN_UDPMC_MAX_ENCODED];
    size_t n = std_fields(f), len = 0;
    (void)state;
    field(f, n, "is_remote_frame")->u = 1; /* python drops a remote frame's data, dlc may be anything <= 8 */
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_OK);
    assert_int_equal(fr.rtr, 1);
    assert_int_equal(fr.len, 3);
    assert_int_equal(fr.data[0], 0);
    field(f, n, "dlc")->u = 8;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_OK);
    assert_int_equal(fr.len, 8);
    field(f, n, "dlc")->u = 9;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    /* the encoder writes what python-can packs for Message(is_remote_frame=True, dlc=3) */
    n = std_fields(f);
    field(f, n, "is_remote_frame")->u = 1;
    field(f, n, "data")->b = none;
    field(f, n, "data")->n = 0;
    {
        uint8_t want[512];
        const size_t wn = build(want, sizeof want, f, n);
        fr = example_frame();
        fr.rtr = 1u;
        assert_int_equal(can_udpmc_encode(&fr, 1.5, buf, sizeof buf, &len), CAN_UDPMC_OK);
        assert_int_equal(len, wn);
        assert_memory_equal(buf, want, wn);
    }
    assert_int_equal(can_udpmc_decode(buf, len, &g, NULL), CAN_UDPMC_OK);
    assert_int_equal(g.rtr, 1);
    assert_int_equal(g.len, 3);
    assert_int_equal(g.id, 0x123);
}

static void test_error_and_fd_frames_should_be_valid_but_unsupported(void **state)
{
    static const uint8_t d12[12] = { 0 };
    field_t f[16];
    ecu_can_frame_t fr;
    size_t n = std_fields(f);
    (void)state;
    field(f, n, "is_error_frame")->u = 1;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_UNSUPPORTED);
    n = std_fields(f);
    field(f, n, "is_fd")->u = 1;
    field(f, n, "bitrate_switch")->u = 1;
    field(f, n, "dlc")->u = 12;
    field(f, n, "data")->b = d12;
    field(f, n, "data")->n = 12;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_UNSUPPORTED);
}

/* ---- decoder: malformed datagrams --------------------------------------------------- */

static void test_every_truncation_of_the_vector_should_be_malformed(void **state)
{
    uint8_t v[256];
    ecu_can_frame_t f;
    const size_t n = vector(v);
    size_t k;
    (void)state;
    for (k = 0; k < n; k++) {
        assert_int_equal(can_udpmc_decode(v, k, &f, NULL), CAN_UDPMC_MALFORMED);
    }
    assert_int_equal(can_udpmc_decode(NULL, 10, &f, NULL), CAN_UDPMC_MALFORMED);
}

static void test_trailing_bytes_and_a_second_object_should_be_malformed(void **state)
{
    uint8_t v[400];
    ecu_can_frame_t f;
    const size_t n = vector(v);
    (void)state;
    v[n] = 0xC0u;
    assert_int_equal(can_udpmc_decode(v, n + 1, &f, NULL), CAN_UDPMC_MALFORMED);
    memcpy(v + n, v, n);
    assert_int_equal(can_udpmc_decode(v, 2 * n, &f, NULL), CAN_UDPMC_MALFORMED);
}

static void test_wrong_types_should_be_malformed(void **state)
{
    static const struct { const char *key; int kind; } bad[] = {
        { "timestamp", V_STR }, { "timestamp", V_NIL }, { "timestamp", V_BOOL }, { "timestamp", V_NEG },
        { "arbitration_id", V_STR }, { "arbitration_id", V_F64 }, { "arbitration_id", V_BOOL },
        { "arbitration_id", V_NEG }, { "arbitration_id", V_NIL },
        { "is_extended_id", V_UINT }, { "is_extended_id", V_NIL }, { "is_extended_id", V_STR },
        { "is_remote_frame", V_UINT }, { "is_error_frame", V_F64 }, { "is_fd", V_NIL },
        { "bitrate_switch", V_STR }, { "error_state_indicator", V_UINT },
        { "channel", V_UINT }, { "channel", V_BOOL }, { "channel", V_ARRAY },
        { "dlc", V_F64 }, { "dlc", V_STR }, { "dlc", V_NEG }, { "dlc", V_BOOL },
        { "data", V_STR }, { "data", V_ARRAY }, { "data", V_UINT },
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        field_t f[16];
        ecu_can_frame_t fr;
        const size_t n = std_fields(f);
        field_t *x = field(f, n, bad[i].key);
        x->kind = bad[i].kind;
        x->s = "3";
        x->f = 3.0;
        x->u = 3;
        x->i = -3;
        if (decode_fields(f, n, &fr) != CAN_UDPMC_MALFORMED) {
            fail_msg("%s as kind %d was accepted", bad[i].key, bad[i].kind);
        }
        assert_int_equal(fr.id, 0); /* zeroed on error */
    }
}

static void test_bad_values_should_be_malformed(void **state)
{
    static const uint8_t d9[9] = { 1, 2, 3, 4, 5, 6, 7, 8, 9 };
    field_t f[16];
    ecu_can_frame_t fr;
    size_t n;
    (void)state;
    /* dlc != len(data) */
    n = std_fields(f);
    field(f, n, "dlc")->u = 4;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    field(f, n, "dlc")->u = 2;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    /* len 9 (and dlc 9) */
    field(f, n, "dlc")->u = 9;
    field(f, n, "data")->b = d9;
    field(f, n, "data")->n = 9;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    /* len 9 without dlc */
    f[6] = f[--n];
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    /* ids out of range */
    n = std_fields(f);
    field(f, n, "arbitration_id")->u = 0x800;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    field(f, n, "is_extended_id")->u = 1;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_OK);
    field(f, n, "arbitration_id")->u = 0x20000000u;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    field(f, n, "arbitration_id")->u = UINT64_MAX;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    /* timestamps */
    n = std_fields(f);
    field(f, n, "timestamp")->f = -1.0;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    field(f, n, "timestamp")->f = (double)INFINITY;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    field(f, n, "timestamp")->f = (double)NAN;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    /* brs / esi without FD, remote + error, remote + FD */
    n = std_fields(f);
    field(f, n, "bitrate_switch")->u = 1;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    n = std_fields(f);
    field(f, n, "error_state_indicator")->u = 1;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    n = std_fields(f);
    field(f, n, "is_remote_frame")->u = 1;
    field(f, n, "is_error_frame")->u = 1;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    field(f, n, "is_error_frame")->u = 0;
    field(f, n, "is_fd")->u = 1;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
    /* FD with dlc 65 */
    n = std_fields(f);
    field(f, n, "is_fd")->u = 1;
    field(f, n, "dlc")->u = 65;
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
}

static void test_unknown_and_repeated_keys_should_be_malformed(void **state)
{
    field_t f[16];
    ecu_can_frame_t fr;
    size_t n = std_fields(f);
    (void)state;
    f[n].key = "check"; /* would collide with Message(check=...) */
    f[n].kind = V_BOOL;
    assert_int_equal(decode_fields(f, n + 1, &fr), CAN_UDPMC_MALFORMED);
    f[n].key = "is_rx";
    assert_int_equal(decode_fields(f, n + 1, &fr), CAN_UDPMC_MALFORMED);
    f[n].key = "Timestamp";
    f[n].kind = V_F64;
    assert_int_equal(decode_fields(f, n + 1, &fr), CAN_UDPMC_MALFORMED);
    f[n] = f[1]; /* arbitration_id twice */
    assert_int_equal(decode_fields(f, n + 1, &fr), CAN_UDPMC_MALFORMED);
    f[1].key = "arbitration_i"; /* a prefix of a key */
    assert_int_equal(decode_fields(f, n, &fr), CAN_UDPMC_MALFORMED);
}

static void test_other_top_level_objects_should_be_malformed(void **state)
{
    static const uint8_t arr[] = { 0x91, 0x01 }, nil[] = { 0xC0 }, num[] = { 0x05 }, never[] = { 0xC1 };
    static const uint8_t int_key[] = { 0x81, 0x01, 0x02 }, bin_key[] = { 0x81, 0xC4, 0x03, 'd', 'l', 'c', 0x00 };
    ecu_can_frame_t f;
    (void)state;
    assert_int_equal(can_udpmc_decode(arr, sizeof arr, &f, NULL), CAN_UDPMC_MALFORMED);
    assert_int_equal(can_udpmc_decode(nil, sizeof nil, &f, NULL), CAN_UDPMC_MALFORMED);
    assert_int_equal(can_udpmc_decode(num, sizeof num, &f, NULL), CAN_UDPMC_MALFORMED);
    assert_int_equal(can_udpmc_decode(never, sizeof never, &f, NULL), CAN_UDPMC_MALFORMED);
    assert_int_equal(can_udpmc_decode(int_key, sizeof int_key, &f, NULL), CAN_UDPMC_MALFORMED);
    assert_int_equal(can_udpmc_decode(bin_key, sizeof bin_key, &f, NULL), CAN_UDPMC_MALFORMED);
}

/* msgpack-c 4.0 allocates count x 24 bytes on a container header: without the
 * guard these abort under ASan ("allocator is out of memory") or allocate
 * gigabytes of address space. */
static void test_huge_container_headers_should_be_refused_before_msgpack(void **state)
{
    static const uint8_t a32[] = { 0x81, 0xA1, 'x', 0xDD, 0xFF, 0xFF, 0xFF, 0xFF };
    static const uint8_t m32[] = { 0xDF, 0x7F, 0xFF, 0xFF, 0xFF };
    static const uint8_t a16[] = { 0xDC, 0xFF, 0xFF, 0x01 };
    static const uint8_t bin32[] = { 0x81, 0xA4, 'd', 'a', 't', 'a', 0xC6, 0xFF, 0xFF, 0xFF, 0xFF };
    static const uint8_t str32[] = { 0x81, 0xDB, 0xFF, 0xFF, 0xFF, 0xFF };
    uint8_t nested[64];
    ecu_can_frame_t f;
    size_t i;
    (void)state;
    assert_int_equal(can_udpmc_decode(a32, sizeof a32, &f, NULL), CAN_UDPMC_MALFORMED);
    assert_int_equal(can_udpmc_decode(m32, sizeof m32, &f, NULL), CAN_UDPMC_MALFORMED);
    assert_int_equal(can_udpmc_decode(a16, sizeof a16, &f, NULL), CAN_UDPMC_MALFORMED);
    assert_int_equal(can_udpmc_decode(bin32, sizeof bin32, &f, NULL), CAN_UDPMC_MALFORMED);
    assert_int_equal(can_udpmc_decode(str32, sizeof str32, &f, NULL), CAN_UDPMC_MALFORMED);
    /* deep nesting: 64 one-element arrays (msgpack-c's stack is 32 deep) */
    for (i = 0; i < sizeof nested; i++) {
        nested[i] = 0x91u;
    }
    assert_int_equal(can_udpmc_decode(nested, sizeof nested, &f, NULL), CAN_UDPMC_MALFORMED);
    nested[sizeof nested - 1] = 0x01u;
    assert_int_equal(can_udpmc_decode(nested, sizeof nested, &f, NULL), CAN_UDPMC_MALFORMED);
}

/* ---- the transport's checks and counters, without sockets ----------------------------- */

static uint32_t rng_state = 0x2545F491u;
static uint32_t rng(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 17;
    rng_state ^= rng_state << 5;
    return rng_state;
}

static void port_for_node(can_port_t *p, uint32_t node)
{
    can_port_filter_t flt[CAN_PORT_MAX_FILTERS];
    const size_t n = port_can_filters(node, flt, CAN_PORT_MAX_FILTERS);
    assert_int_equal(n, 4);
    memset(p, 0, sizeof *p);
    p->fd = -1;
    p->tx_fd = -1;
    memcpy(p->filters, flt, n * sizeof flt[0]);
    p->n_filters = n;
    p->self.sin_family = AF_INET;
    p->self.sin_port = htons(40000);
    p->self.sin_addr.s_addr = htonl(0x7F000001u);
}

static size_t frame_datagram(uint32_t id, int ext, uint8_t *buf)
{
    ecu_can_frame_t f = example_frame();
    size_t n = 0;
    f.id = id;
    f.ext = (uint8_t)ext;
    assert_int_equal(can_udpmc_encode(&f, 2.0, buf, CAN_UDPMC_MAX_ENCODED, &n), CAN_UDPMC_OK);
    return n;
}

static void test_ingest_should_count_every_dropped_datagram(void **state)
{
    can_port_t p;
    ecu_can_frame_t f;
    uint8_t buf[CAN_UDPMC_MAX_DATAGRAM + 1];
    struct sockaddr_in other, self;
    size_t n;
    (void)state;
    port_for_node(&p, 5);
    self = p.self;
    memset(&other, 0, sizeof other);
    other.sin_family = AF_INET;
    other.sin_port = htons(43113);
    other.sin_addr.s_addr = htonl(0x7F000001u);
    /* ours: 0x105 passes; 0x106 (node 6), 0x200, 0x105 extended and 0x105 remote do not */
    n = frame_datagram(0x105, 0, buf);
    assert_int_equal(can_udpmc_ingest(&p, buf, n, &other, &f), ECU_HAL_OK);
    assert_int_equal(f.id, 0x105);
    n = frame_datagram(0x165, 0, buf);
    assert_int_equal(can_udpmc_ingest(&p, buf, n, &other, &f), ECU_HAL_OK);
    n = frame_datagram(0x106, 0, buf);
    assert_int_equal(can_udpmc_ingest(&p, buf, n, &other, &f), ECU_HAL_ERR_EMPTY);
    n = frame_datagram(0x200, 0, buf);
    assert_int_equal(can_udpmc_ingest(&p, buf, n, &other, &f), ECU_HAL_ERR_EMPTY);
    n = frame_datagram(0x105, 1, buf);
    assert_int_equal(can_udpmc_ingest(&p, buf, n, &other, &f), ECU_HAL_ERR_EMPTY);
    {
        ecu_can_frame_t r = example_frame();
        size_t rn = 0;
        r.id = 0x105u;
        r.rtr = 1u; /* a remote frame for our id */
        assert_int_equal(can_udpmc_encode(&r, 0.0, buf, CAN_UDPMC_MAX_ENCODED, &rn), CAN_UDPMC_OK);
        assert_int_equal(can_udpmc_ingest(&p, buf, rn, &other, &f), ECU_HAL_ERR_EMPTY);
    }
    /* our own datagram, looped back */
    n = frame_datagram(0x105, 0, buf);
    assert_int_equal(can_udpmc_ingest(&p, buf, n, &self, &f), ECU_HAL_ERR_EMPTY);
    /* malformed: truncated, and longer than python-can reads */
    assert_int_equal(can_udpmc_ingest(&p, buf, n - 1, &other, &f), ECU_HAL_ERR_EMPTY);
    memset(buf, 0xC0, sizeof buf);
    assert_int_equal(can_udpmc_ingest(&p, buf, sizeof buf, &other, &f), ECU_HAL_ERR_EMPTY);
    assert_int_equal(p.cnt.rx, 2);
    assert_int_equal(p.cnt.filtered, 4);
    assert_int_equal(p.cnt.own, 1);
    assert_int_equal(p.cnt.malformed, 2);
    assert_int_equal(p.cnt.tx, 0);
}

static void test_random_bytes_should_be_dropped_and_counted(void **state)
{
    can_port_t p;
    uint8_t buf[300];
    const uint32_t N = 20000u;
    uint32_t k;
    (void)state;
    port_for_node(&p, 1);
    for (k = 0; k < N; k++) {
        const size_t len = 1u + rng() % sizeof buf;
        ecu_can_frame_t f;
        size_t i;
        for (i = 0; i < len; i++) {
            buf[i] = (uint8_t)rng();
        }
        if (k % 2u == 0u) {
            buf[0] = (uint8_t)(0x80u | (rng() % 16u)); /* a map header: get past the first byte */
        }
        (void)can_udpmc_ingest(&p, buf, len, NULL, &f);
    }
    print_message("random datagrams: %u rx, %u filtered, %u malformed\n", (unsigned)p.cnt.rx,
                  (unsigned)p.cnt.filtered, (unsigned)p.cnt.malformed);
    assert_int_equal(p.cnt.rx + p.cnt.filtered + p.cnt.malformed, N);
    assert_true(p.cnt.malformed >= N - N / 100u);
}

static void test_mutations_of_the_vector_should_never_break_the_decoder(void **state)
{
    uint8_t v[256], m[256];
    const size_t n = vector(v);
    uint32_t k, ok = 0, bad = 0, other = 0;
    (void)state;
    for (k = 0; k < 50000u; k++) {
        ecu_can_frame_t f;
        double ts;
        size_t len = n, j;
        const uint32_t flips = 1u + rng() % 4u;
        int st;
        memcpy(m, v, n);
        for (j = 0; j < flips; j++) {
            m[rng() % n] = (uint8_t)rng();
        }
        if (rng() % 8u == 0u) {
            len = rng() % (n + 1u);
        }
        st = can_udpmc_decode(m, len, &f, &ts);
        if (st == CAN_UDPMC_OK) {
            uint8_t re[CAN_UDPMC_MAX_ENCODED];
            size_t rn = 0;
            assert_true(f.len <= 8u);
            assert_true(f.id < (f.ext ? 0x20000000u : 0x800u));
            assert_int_equal(can_udpmc_encode(&f, ts, re, sizeof re, &rn), CAN_UDPMC_OK);
            ok++;
        } else if (st == CAN_UDPMC_MALFORMED) {
            bad++;
        } else {
            assert_int_equal(st, CAN_UDPMC_UNSUPPORTED);
            other++;
        }
    }
    print_message("mutations: %u valid, %u unsupported, %u malformed\n", (unsigned)ok, (unsigned)other,
                  (unsigned)bad);
    assert_true(bad > 0u && ok > 0u);
}

/* ---- filters, specs, counters ----------------------------------------------------------- */

static void test_node_filters_should_be_the_four_master_to_ecu_ids(void **state)
{
    can_port_filter_t f[CAN_PORT_MAX_FILTERS];
    (void)state;
    assert_int_equal(port_can_filters(1, f, CAN_PORT_MAX_FILTERS), 4);
    assert_int_equal(f[0].id, 0x101);
    assert_int_equal(f[1].id, 0x121);
    assert_int_equal(f[2].id, 0x141);
    assert_int_equal(f[3].id, 0x161);
    assert_int_equal(f[3].mask, 0x7FF);
    assert_int_equal(port_can_filters(31, f, CAN_PORT_MAX_FILTERS), 4);
    assert_int_equal(f[3].id, 0x17F);
    assert_int_equal(port_can_filters(0, f, CAN_PORT_MAX_FILTERS), 0);
    assert_int_equal(port_can_filters(32, f, CAN_PORT_MAX_FILTERS), 0);
    assert_int_equal(port_can_filters(1, f, 3), 0);
    assert_true(can_port_filter_match(f, 0, 0x7FF));       /* no filters: everything */
    (void)port_can_filters(2, f, CAN_PORT_MAX_FILTERS);
    assert_true(can_port_filter_match(f, 4, 0x142));
    assert_false(can_port_filter_match(f, 4, 0x141));
    f[0].id = 0x100;
    f[0].mask = 0x700;                                     /* a range: 0x100..0x1FF */
    assert_true(can_port_filter_match(f, 1, 0x1AB));
    assert_false(can_port_filter_match(f, 1, 0x2AB));
}

static void test_bad_specs_should_be_refused_with_a_message(void **state)
{
    static const char *const bad[] = {
        "", "vcan0", "can:vcan0", "socketcan:", "udp_multicast:", "udp_multicast:239.74.163.2:0",
        "udp_multicast:239.74.163.2:65536", "udp_multicast:239.74.163.2:x", "udp_multicast:10.0.0.1",
        "udp_multicast:ff15::1", "udp_multicast:not.an.address",
    };
    can_port_filter_t flt = { 0x800u, 0x7FFu };
    can_port_t p;
    char err[512];
    size_t i;
    (void)state;
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err[0] = '\0';
        if (can_port_open(&p, bad[i], NULL, 0, err, sizeof err) == 0) {
            fail_msg("'%s' was accepted", bad[i]);
        }
        print_message("  %-36s -> %s\n", bad[i], err);
        assert_true(strlen(err) > 10u);
        assert_int_equal(p.fd, -1);
        assert_int_equal(p.tx_fd, -1);
    }
    assert_int_not_equal(can_port_open(&p, "udp_multicast:239.74.163.2", &flt, 1, err, sizeof err), 0);
    assert_non_null(strstr(err, "11-bit"));
}

static void test_socketcan_should_explain_a_missing_kernel_or_interface(void **state)
{
    can_port_t p;
    char err[512];
    (void)state;
    assert_int_not_equal(can_port_open(&p, "socketcan:assgnope0", NULL, 0, err, sizeof err), 0);
    print_message("  socketcan:assgnope0 -> %s\n", err);
    /* this machine's kernel has no AF_CAN; a VM with can-raw has no such interface */
    assert_true(strstr(err, "udp_multicast") != NULL || strstr(err, "no such interface") != NULL);
}

/* ---- real sockets: what the kernel drops is counted ---------------------------------------- */
/* a group and port of this process alone (other tests and ECUs share the machine) */
static void own_spec(char *spec, size_t len, unsigned salt)
{
    const unsigned r = (unsigned)getpid() * 2654435761u + (unsigned)time(NULL) + salt * 7919u;
    snprintf(spec, len, "udp_multicast:239.%u.%u.%u:%u", 100u + (r >> 24) % 100u, (r >> 16) & 0xFFu,
             1u + (r >> 8) % 250u, 20000u + r % 30000u);
}

static void open_pair(can_port_t *rx, can_port_t *tx, unsigned salt)
{
    can_port_filter_t flt[CAN_PORT_MAX_FILTERS];
    const size_t n = port_can_filters(5, flt, CAN_PORT_MAX_FILTERS);
    char spec[64], err[256];
    own_spec(spec, sizeof spec, salt);
    if (can_port_open(rx, spec, flt, n, err, sizeof err) != 0 || can_port_open(tx, spec, NULL, 0, err, sizeof err) != 0) {
        fail_msg("%s: %s", spec, err);
    }
}

static unsigned send_n(can_port_t *tx, unsigned n)
{
    ecu_can_frame_t f = example_frame();
    unsigned i, ok = 0;
    f.id = 0x105u; /* node 5's Command */
    for (i = 0; i < n; i++) {
        /* the sending socket is non-blocking: on a loaded machine loopback frees its buffer late
         * (EAGAIN), so a refused send is retried, as a sender on a bus retries; at most 2 s */
        unsigned tries = 0;
        int rc;
        while ((rc = can_port_send(tx, &f)) != ECU_HAL_OK && tries++ < 2000u) {
            const struct timespec ts = { 0, 1000 * 1000 };
            (void)nanosleep(&ts, NULL);
        }
        ok += (rc == ECU_HAL_OK) ? 1u : 0u;
    }
    return ok;
}

/* n frames at the rate of a full 1 Mbit/s bus, 9 per millisecond (9,000 frames/s), as a bus
 * delivers them: a burst of thousands would overrun loopback's per-CPU input backlog
 * (net.core.netdev_max_backlog, 1000), a loss of the harness, not of the port */
static unsigned send_at_bus_rate(can_port_t *tx, unsigned n)
{
    struct timespec t;
    unsigned sent = 0;
    assert_int_equal(clock_gettime(CLOCK_MONOTONIC, &t), 0);
    while (sent < n) {
        const unsigned k = (n - sent < 9u) ? n - sent : 9u;
        sent += send_n(tx, k);
        t.tv_nsec += 1000000L;
        if (t.tv_nsec >= 1000000000L) {
            t.tv_nsec -= 1000000000L;
            t.tv_sec++;
        }
        (void)clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, NULL);
    }
    return sent;
}

/* frames the kernel dropped at the input backlog of every CPU (/proc/net/softnet_stat, column 2) */
static unsigned long backlog_drops(void)
{
    FILE *f = fopen("/proc/net/softnet_stat", "r");
    char line[256];
    unsigned long sum = 0;
    if (f == NULL) {
        return 0;
    }
    while (fgets(line, sizeof line, f) != NULL) {
        unsigned long processed, dropped;
        if (sscanf(line, "%lx %lx", &processed, &dropped) == 2) {
            sum += dropped;
        }
    }
    (void)fclose(f);
    return sum;
}

/* the kernel's drop count of the port's receiving socket, read beside the port (SO_MEMINFO) */
static unsigned kernel_drops(const can_port_t *p)
{
    uint32_t mi[SK_MEMINFO_VARS];
    socklen_t sl = (socklen_t)sizeof mi;
    memset(mi, 0, sizeof mi);
    assert_int_equal(getsockopt(p->fd, SOL_SOCKET, SO_MEMINFO, mi, &sl), 0);
    return mi[SK_MEMINFO_DROPS];
}

/* Read until each of the `sent` datagrams was either read or dropped by the kernel (loopback delivers
 * in a softirq, later than send() returns on a loaded machine), at most 20 s; the number read. */
static unsigned drain(can_port_t *rx, unsigned sent)
{
    ecu_can_frame_t f;
    unsigned n = 0, waits = 0;
    for (;;) {
        if (can_port_recv(rx, &f) == ECU_HAL_OK) {
            n++;
            continue;
        }
        if (n + kernel_drops(rx) >= sent || waits++ >= 2000u) {
            return n;
        }
        {
            const struct timespec ts = { 0, 10 * 1000 * 1000 };
            (void)nanosleep(&ts, NULL);
        }
    }
}

static void test_a_full_receive_queue_should_count_every_dropped_frame(void **state)
{
    can_port_t rx, tx;
    ecu_can_stats_t st;
    char err[256];
    unsigned got;
    const unsigned sent_n = 300u;
    (void)state;
    open_pair(&rx, &tx, 1u);
    assert_int_equal(can_port_set_rcvbuf(&rx, 1u, err, sizeof err), 0); /* the kernel's minimum */
    assert_true(rx.cnt.rcvbuf < 16384u);
    assert_int_equal(send_n(&tx, sent_n), sent_n);
    got = drain(&rx, sent_n);
    assert_true(got > 0u && got < sent_n); /* the queue overflowed */
    /* no datagram arrived after the drops, so no recvmsg carried the count yet: SO_MEMINFO has it */
    assert_int_equal(can_port_stats(&rx, &st), ECU_HAL_OK);
    assert_int_equal(st.rx_dropped, sent_n - got);
    assert_int_equal(st.rx_frames, got);
    assert_int_equal(st.have & ECU_CAN_STATS_RX_DROPPED, ECU_CAN_STATS_RX_DROPPED);
    assert_int_equal(rx.cnt.rx + rx.cnt.rx_dropped, sent_n); /* every frame: read or counted */
    can_port_close(&rx);
    can_port_close(&tx);
}

static void test_the_next_datagram_should_carry_the_drop_count(void **state)
{
    can_port_t rx, tx;
    char err[256];
    unsigned got;
    const unsigned sent_n = 300u;
    (void)state;
    open_pair(&rx, &tx, 2u);
    assert_int_equal(can_port_set_rcvbuf(&rx, 1u, err, sizeof err), 0);
    assert_int_equal(send_n(&tx, sent_n), sent_n);
    got = drain(&rx, sent_n);
    assert_true(got < sent_n);
    assert_int_equal(rx.cnt.rx_dropped, 0u); /* not known yet: the queued datagrams predate the drops */
    assert_int_equal(send_n(&tx, 1u), 1u);   /* SO_RXQ_OVFL on a UDP socket: sk_drops with the next one */
    got += drain(&rx, sent_n + 1u);
    assert_int_equal(got, rx.cnt.rx);
    assert_int_equal(rx.cnt.rx_dropped, sent_n + 1u - got);
    can_port_close(&rx);
    can_port_close(&tx);
}

static void test_the_default_receive_buffer_should_hold_200_ms_of_a_full_bus(void **state)
{
    can_port_t rx, tx;
    ecu_can_stats_t st;
    unsigned n;
    (void)state;
    open_pair(&rx, &tx, 3u);
    assert_true(rx.cnt.rcvbuf > 0u);
    if (!rx.cnt.rcvbuf_forced) {
        /* without CAP_NET_ADMIN the kernel caps it at net.core.rmem_max: say so, check what fits */
        print_message("no CAP_NET_ADMIN: receive buffer %u bytes (rmem_max)\n", (unsigned)rx.cnt.rcvbuf);
    } else {
        assert_int_equal(rx.cnt.rcvbuf, 2u * CAN_PORT_RCVBUF_DEFAULT); /* the kernel doubles the request */
    }
    /* 200 ms of a 1 Mbit/s bus: 1,800 frames (9,000 frames/s); fewer when the grant is capped */
    n = rx.cnt.rcvbuf_forced ? 1800u : rx.cnt.rcvbuf / 1024u;
    {
        const unsigned long backlog0 = backlog_drops();
        unsigned got;
        assert_int_equal(send_at_bus_rate(&tx, n), n);
        got = drain(&rx, n);
        if (got != n) { /* say where the frames went */
            print_message("read %u of %u: the socket dropped %u (SO_MEMINFO), loopback's input backlog %lu "
                          "(/proc/net/softnet_stat)\n", got, n, kernel_drops(&rx), backlog_drops() - backlog0);
        }
        assert_int_equal(got, n);
    }
    assert_int_equal(can_port_stats(&rx, &st), ECU_HAL_OK);
    assert_int_equal(st.rx_dropped, 0u);
    assert_int_equal(st.rcvbuf_bytes, rx.cnt.rcvbuf);
    can_port_close(&rx);
    can_port_close(&tx);
}

static void test_the_counters_should_print_as_json_keys(void **state)
{
    can_port_counters_t c;
    char buf[256];
    (void)state;
    memset(&c, 0, sizeof c);
    c.tx = 3;
    c.malformed = 7;
    c.rx_dropped = 518;
    c.rcvbuf = 4194304;
    assert_int_equal(can_port_counters_json(&c, buf, sizeof buf), 0);
    assert_non_null(strstr(buf, "\"can_rx_dropped\": 518"));
    assert_non_null(strstr(buf, "\"can_rcvbuf\": 4194304"));
    assert_non_null(strstr(buf, "\"can_tx\": 3"));
    assert_non_null(strstr(buf, "\"can_malformed\": 7"));
    assert_non_null(strstr(buf, "\"can_rx\": 0"));
    assert_int_equal(can_port_counters_json(&c, buf, 20), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_example_frame_should_encode_to_the_157_byte_vector),
        cmocka_unit_test(test_the_builder_should_match_the_vector_too),
        cmocka_unit_test(test_the_encoder_should_refuse_frames_it_cannot_send),
        cmocka_unit_test(test_the_vector_should_decode_and_round_trip),
        cmocka_unit_test(test_every_id_width_and_length_should_round_trip),
        cmocka_unit_test(test_missing_keys_should_take_the_defaults_of_can_message),
        cmocka_unit_test(test_other_accepted_forms),
        cmocka_unit_test(test_remote_frames_should_carry_a_dlc_and_no_data),
        cmocka_unit_test(test_error_and_fd_frames_should_be_valid_but_unsupported),
        cmocka_unit_test(test_every_truncation_of_the_vector_should_be_malformed),
        cmocka_unit_test(test_trailing_bytes_and_a_second_object_should_be_malformed),
        cmocka_unit_test(test_wrong_types_should_be_malformed),
        cmocka_unit_test(test_bad_values_should_be_malformed),
        cmocka_unit_test(test_unknown_and_repeated_keys_should_be_malformed),
        cmocka_unit_test(test_other_top_level_objects_should_be_malformed),
        cmocka_unit_test(test_huge_container_headers_should_be_refused_before_msgpack),
        cmocka_unit_test(test_ingest_should_count_every_dropped_datagram),
        cmocka_unit_test(test_random_bytes_should_be_dropped_and_counted),
        cmocka_unit_test(test_mutations_of_the_vector_should_never_break_the_decoder),
        cmocka_unit_test(test_node_filters_should_be_the_four_master_to_ecu_ids),
        cmocka_unit_test(test_bad_specs_should_be_refused_with_a_message),
        cmocka_unit_test(test_socketcan_should_explain_a_missing_kernel_or_interface),
        cmocka_unit_test(test_the_counters_should_print_as_json_keys),
        cmocka_unit_test(test_a_full_receive_queue_should_count_every_dropped_frame),
        cmocka_unit_test(test_the_next_datagram_should_carry_the_drop_count),
        cmocka_unit_test(test_the_default_receive_buffer_should_hold_200_ms_of_a_full_bus),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
