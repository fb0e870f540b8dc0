/*
 * python-can udp_multicast datagrams <-> ecu_can_frame_t, with msgpack-c
 * (can_udpmc_codec.h).
 */
#include "can_udpmc_codec.h"

#include <math.h>
#include <string.h>

#include <msgpack.h>

/* ---- encoder ----------------------------------------------------------------- */

typedef struct {
    uint8_t *buf;
    size_t cap;
    size_t len;
    int overflow;
} mp_out_t;

/* msgpack_packer_write: append to a fixed buffer (no heap). */
static int mp_out_write(void *data, const char *src, size_t n)
{
    mp_out_t *o = (mp_out_t *)data;
    if (n > o->cap - o->len) {
        o->overflow = 1;
        return -1;
    }
    memcpy(o->buf + o->len, src, n);
    o->len += n;
    return 0;
}

static int mp_key(msgpack_packer *pk, const char *key)
{
    return msgpack_pack_str_with_body(pk, key, strlen(key));
}

int can_udpmc_encode(const ecu_can_frame_t *frame, double timestamp, uint8_t *buf, size_t cap, size_t *out_len)
{
    msgpack_packer pk;
    mp_out_t o;
    int e = 0;
    if (frame == NULL || buf == NULL || out_len == NULL || frame->len > 8u ||
        frame->id >= (frame->ext ? 0x20000000u : 0x800u)) {
        return CAN_UDPMC_ERR_ARG;
    }
    o.buf = buf;
    o.cap = cap;
    o.len = 0;
    o.overflow = 0;
    msgpack_packer_init(&pk, &o, mp_out_write);
    /* the key order of python-can's pack_message (a dict keeps insertion order) */
    e |= msgpack_pack_map(&pk, 11);
    e |= mp_key(&pk, "timestamp");
    e |= msgpack_pack_double(&pk, timestamp);
    e |= mp_key(&pk, "arbitration_id");
    e |= msgpack_pack_uint32(&pk, frame->id); /* smallest form, as python's msgpack */
    e |= mp_key(&pk, "is_extended_id");
    e |= frame->ext ? msgpack_pack_true(&pk) : msgpack_pack_false(&pk);
    e |= mp_key(&pk, "is_remote_frame");
    e |= frame->rtr ? msgpack_pack_true(&pk) : msgpack_pack_false(&pk);
    e |= mp_key(&pk, "is_error_frame");
    e |= msgpack_pack_false(&pk);
    e |= mp_key(&pk, "channel");
    e |= msgpack_pack_nil(&pk);
    e |= mp_key(&pk, "dlc");
    e |= msgpack_pack_uint8(&pk, frame->len);
    e |= mp_key(&pk, "data");
    e |= msgpack_pack_bin_with_body(&pk, frame->data, frame->rtr ? 0u : frame->len); /* a remote frame: dlc, no data */
    e |= mp_key(&pk, "is_fd");
    e |= msgpack_pack_false(&pk);
    e |= mp_key(&pk, "bitrate_switch");
    e |= msgpack_pack_false(&pk);
    e |= mp_key(&pk, "error_state_indicator");
    e |= msgpack_pack_false(&pk);
    if (e != 0 || o.overflow) {
        return CAN_UDPMC_ERR_ARG;
    }
    *out_len = o.len;
    return CAN_UDPMC_OK;
}

/* ---- decoder ----------------------------------------------------------------- */

static uint32_t be_n(const uint8_t *p, unsigned n)
{
    uint32_t v = 0;
    unsigned i;
    for (i = 0; i < n; i++) {
        v = (v << 8) | p[i];
    }
    return v;
}

/*
 * The allocation guard (see the header): walks the framing of the datagram
 * (headers only; msgpack-c decodes it afterwards) and refuses it when an
 * array or map announces more elements than bytes remain, when a str, bin or
 * ext body runs past the end, or on the never-used byte 0xc1.  It only
 * decides whether the datagram is safe to hand to msgpack-c.
 */
static int shape_ok(const uint8_t *b, size_t len)
{
    size_t pos = 0;
    size_t pending = 1; /* objects still to read: each needs >= 1 more byte */
    while (pending > 0) {
        uint8_t t;
        size_t skip = 0, count = 0;
        unsigned lenbytes = 0;
        int is_container = 0;
        if (pos >= len) {
            return 0;
        }
        t = b[pos++];
        pending--;
        if (t <= 0x7fu || t >= 0xe0u || t == 0xc0u || t == 0xc2u || t == 0xc3u) {
            skip = 0;                                   /* fixint, nil, bool */
        } else if (t <= 0x8fu) {
            count = 2u * (size_t)(t & 0x0fu);           /* fixmap */
            is_container = 1;
        } else if (t <= 0x9fu) {
            count = (size_t)(t & 0x0fu);                /* fixarray */
            is_container = 1;
        } else if (t <= 0xbfu) {
            skip = (size_t)(t & 0x1fu);                 /* fixstr */
        } else {
            switch (t) {
            case 0xc4: case 0xd9: lenbytes = 1; break;  /* bin8, str8 */
            case 0xc5: case 0xda: lenbytes = 2; break;  /* bin16, str16 */
            case 0xc6: case 0xdb: lenbytes = 4; break;  /* bin32, str32 */
            case 0xc7: lenbytes = 1; skip = 1; break;   /* ext8: + type byte */
            case 0xc8: lenbytes = 2; skip = 1; break;
            case 0xc9: lenbytes = 4; skip = 1; break;
            case 0xca: skip = 4; break;                 /* float32 */
            case 0xcb: skip = 8; break;                 /* float64 */
            case 0xcc: case 0xd0: skip = 1; break;      /* (u)int8 */
            case 0xcd: case 0xd1: skip = 2; break;
            case 0xce: case 0xd2: skip = 4; break;
            case 0xcf: case 0xd3: skip = 8; break;
            case 0xd4: skip = 2; break;                 /* fixext 1..16: type + body */
            case 0xd5: skip = 3; break;
            case 0xd6: skip = 5; break;
            case 0xd7: skip = 9; break;
            case 0xd8: skip = 17; break;
            case 0xdc: lenbytes = 2; is_container = 1; break; /* array16 */
            case 0xdd: lenbytes = 4; is_container = 1; break; /* array32 */
            case 0xde: lenbytes = 2; is_container = 2; break; /* map16 */
            case 0xdf: lenbytes = 4; is_container = 2; break; /* map32 */
            default: return 0;                          /* 0xc1: never used */
            }
        }
        if (lenbytes > 0u) {
            uint32_t n;
            if (len - pos < lenbytes) {
                return 0;
            }
            n = be_n(b + pos, lenbytes);
            pos += lenbytes;
            if (is_container) {
                count = (size_t)n * (size_t)is_container;
            } else {
                skip += (size_t)n;
            }
        }
        if (skip > len - pos) {
            return 0;
        }
        pos += skip;
        if (is_container) {
            if (count > len - pos || pending + count > len - pos) {
                return 0;                               /* every object takes >= 1 byte */
            }
            pending += count;
        }
    }
    return 1;
}

enum {
    K_TIMESTAMP, K_ARB_ID, K_EXT, K_RTR, K_ERR, K_CHANNEL, K_DLC, K_DATA, K_FD, K_BRS, K_ESI, K_COUNT
};

static const char *const key_names[K_COUNT] = {
    "timestamp", "arbitration_id", "is_extended_id", "is_remote_frame", "is_error_frame", "channel",
    "dlc", "data", "is_fd", "bitrate_switch", "error_state_indicator"
};

static int key_index(const msgpack_object *k)
{
    int i;
    if (k->type != MSGPACK_OBJECT_STR) {
        return -1;
    }
    for (i = 0; i < K_COUNT; i++) {
        if (strlen(key_names[i]) == k->via.str.size && memcmp(key_names[i], k->via.str.ptr, k->via.str.size) == 0) {
            return i;
        }
    }
    return -1;
}

typedef struct {
    double timestamp;
    uint64_t arb_id, dlc;
    int has_dlc;
    int flag[K_COUNT];          /* the bool keys */
    const uint8_t *data;
    size_t data_len;
} msg_fields_t;

static int take_bool(const msgpack_object *v, int *out)
{
    if (v->type != MSGPACK_OBJECT_BOOLEAN) {
        return 0;
    }
    *out = v->via.boolean ? 1 : 0;
    return 1;
}

static int take_field(msg_fields_t *m, int k, const msgpack_object *v)
{
    switch (k) {
    case K_TIMESTAMP:
        if (v->type == MSGPACK_OBJECT_FLOAT64 || v->type == MSGPACK_OBJECT_FLOAT32) {
            m->timestamp = v->via.f64;
        } else if (v->type == MSGPACK_OBJECT_POSITIVE_INTEGER) {
            m->timestamp = (double)v->via.u64;
        } else {
            return 0; /* a negative integer, too: the timestamp may not be negative */
        }
        return isfinite(m->timestamp) && m->timestamp >= 0.0;
    case K_ARB_ID:
        if (v->type != MSGPACK_OBJECT_POSITIVE_INTEGER) {
            return 0;
        }
        m->arb_id = v->via.u64;
        return 1;
    case K_DLC:
        if (v->type != MSGPACK_OBJECT_POSITIVE_INTEGER) {
            return 0;
        }
        m->dlc = v->via.u64;
        m->has_dlc = 1;
        return 1;
    case K_DATA:
        if (v->type == MSGPACK_OBJECT_NIL) {
            m->data = NULL;
            m->data_len = 0;
            return 1;
        }
        if (v->type != MSGPACK_OBJECT_BIN) {
            return 0;
        }
        m->data = (const uint8_t *)v->via.bin.ptr;
        m->data_len = v->via.bin.size;
        return 1;
    case K_CHANNEL:
        return v->type == MSGPACK_OBJECT_NIL || v->type == MSGPACK_OBJECT_STR;
    default:
        return take_bool(v, &m->flag[k]);
    }
}

/* can.Message(check=True)'s rules (message.py, Message._check) */
static int message_ok(const msg_fields_t *m)
{
    const int ext = m->flag[K_EXT], rtr = m->flag[K_RTR], err = m->flag[K_ERR], fd = m->flag[K_FD];
    const size_t data_len = rtr ? 0u : m->data_len; /* python drops the data of a remote frame */
    const uint64_t dlc = m->has_dlc ? m->dlc : (uint64_t)data_len;
    if (rtr && (err || fd)) {
        return 0;
    }
    if (m->arb_id >= (ext ? 0x20000000u : 0x800u)) {
        return 0;
    }
    if (dlc > (fd ? 64u : 8u)) {
        return 0;
    }
    if (!rtr && dlc != (uint64_t)data_len) {
        return 0;
    }
    if (!fd && (m->flag[K_BRS] || m->flag[K_ESI])) {
        return 0;
    }
    return 1;
}

int can_udpmc_decode(const uint8_t *buf, size_t len, ecu_can_frame_t *frame, double *timestamp)
{
    msgpack_unpacked u;
    msg_fields_t m;
    size_t off = 0;
    int seen[K_COUNT];
    int rc = CAN_UDPMC_MALFORMED;
    uint32_t i;
    if (frame == NULL) {
        return CAN_UDPMC_ERR_ARG;
    }
    memset(frame, 0, sizeof *frame);
    if (buf == NULL || len == 0u || len > CAN_UDPMC_MAX_DATAGRAM || !shape_ok(buf, len)) {
        return CAN_UDPMC_MALFORMED;
    }
    memset(&m, 0, sizeof m);
    memset(seen, 0, sizeof seen);
    m.flag[K_EXT] = 1; /* can.Message's default */
    msgpack_unpacked_init(&u);
    if (msgpack_unpack_next(&u, (const char *)buf, len, &off) != MSGPACK_UNPACK_SUCCESS || off != len ||
        u.data.type != MSGPACK_OBJECT_MAP) {
        goto out;
    }
    for (i = 0; i < u.data.via.map.size; i++) {
        const msgpack_object_kv *kv = &u.data.via.map.ptr[i];
        const int k = key_index(&kv->key);
        if (k < 0 || seen[k] || !take_field(&m, k, &kv->val)) {
            goto out;
        }
        seen[k] = 1;
    }
    if (!message_ok(&m)) {
        goto out;
    }
    if (m.flag[K_ERR] || m.flag[K_FD]) {
        rc = CAN_UDPMC_UNSUPPORTED;
        goto out;
    }
    frame->id = (uint32_t)m.arb_id;
    frame->ext = (uint8_t)m.flag[K_EXT];
    if (m.flag[K_RTR]) {
        frame->rtr = 1u;
        frame->len = (uint8_t)(m.has_dlc ? m.dlc : 0u); /* python drops a remote frame's data */
    } else {
        frame->len = (uint8_t)m.data_len;
        if (m.data_len > 0u) {
            memcpy(frame->data, m.data, m.data_len);
        }
    }
    if (timestamp != NULL) {
        *timestamp = m.timestamp;
    }
    rc = CAN_UDPMC_OK;
out:
    msgpack_unpacked_destroy(&u);
    return rc;
}
