/*
** bytebuf.c: little-endian encoding and checked decoding (see bytebuf.h).
** Values are assembled byte by byte, so the format does not depend on the
** host's byte order; arrays of doubles, the bulk of model files and
** checkpoints, are one memcpy on a little-endian host.
*/
#include "bytebuf.h"

#include <stdlib.h>
#include <string.h>

void bytebuf_init(bytebuf *b) { memset(b, 0, sizeof *b); }

void bytebuf_free(bytebuf *b)
{
    free(b->p);
    bytebuf_init(b);
}

unsigned char *bytebuf_take(bytebuf *b, size_t *len)
{
    unsigned char *p = b->oom ? NULL : b->p;
    *len = b->oom ? 0 : b->len;
    if (b->oom) free(b->p);
    bytebuf_init(b);
    return p;
}

static int bytebuf_reserve(bytebuf *b, size_t n)
{
    if (b->oom) return -1;
    if (n <= b->cap - b->len) return 0;
    size_t cap = b->cap ? b->cap : 256;
    while (cap - b->len < n) {
        if (cap > SIZE_MAX / 2) {
            b->oom = 1;
            return -1;
        }
        cap *= 2;
    }
    unsigned char *p = realloc(b->p, cap);
    if (!p) {
        b->oom = 1;
        return -1;
    }
    b->p = p;
    b->cap = cap;
    return 0;
}

void bytebuf_put(bytebuf *b, const void *data, size_t n)
{
    if (n == 0 || bytebuf_reserve(b, n) != 0) return;
    memcpy(b->p + b->len, data, n);
    b->len += n;
}

void bytebuf_u64(bytebuf *b, uint64_t v)
{
    unsigned char x[8];
    for (int i = 0; i < 8; i++) x[i] = (unsigned char)(v >> (8 * i));
    bytebuf_put(b, x, 8);
}

void bytebuf_u32(bytebuf *b, uint32_t v)
{
    unsigned char x[4];
    for (int i = 0; i < 4; i++) x[i] = (unsigned char)(v >> (8 * i));
    bytebuf_put(b, x, 4);
}

void bytebuf_i64(bytebuf *b, int64_t v) { bytebuf_u64(b, (uint64_t)v); }

void bytebuf_f64(bytebuf *b, double v)
{
    uint64_t u;
    memcpy(&u, &v, 8);
    bytebuf_u64(b, u);
}

/* 1 when doubles are stored little-endian (then arrays are one memcpy; the
** bytes are the same either way). */
static int bytebuf_host_le(void)
{
    const double one = 1.0; /* 0x3ff0000000000000: its last byte is 0x3f when little-endian */
    unsigned char x[8];
    memcpy(x, &one, 8);
    return x[7] == 0x3f && x[0] == 0;
}

void bytebuf_f64s(bytebuf *b, const double *v, size_t n)
{
    if (n > SIZE_MAX / 8 || bytebuf_reserve(b, 8 * n) != 0) return;
    if (bytebuf_host_le()) {
        if (n) memcpy(b->p + b->len, v, 8 * n);
        b->len += 8 * n;
        return;
    }
    for (size_t i = 0; i < n; i++) bytebuf_f64(b, v[i]);
}

void bytebuf_reader_init(bytebuf_reader *r, const unsigned char *p, size_t len)
{
    r->p = p;
    r->len = len;
    r->pos = 0;
    r->overrun = 0;
}

size_t bytebuf_remaining(const bytebuf_reader *r) { return r->len - r->pos; }

int bytebuf_get(bytebuf_reader *r, void *out, size_t n)
{
    if (r->overrun || n > r->len - r->pos) {
        r->overrun = 1;
        memset(out, 0, n);
        return -1;
    }
    memcpy(out, r->p + r->pos, n);
    r->pos += n;
    return 0;
}

uint64_t bytebuf_get_u64(bytebuf_reader *r)
{
    unsigned char x[8];
    uint64_t v = 0;
    bytebuf_get(r, x, 8);
    for (int i = 0; i < 8; i++) v |= (uint64_t)x[i] << (8 * i);
    return v;
}

uint32_t bytebuf_get_u32(bytebuf_reader *r)
{
    unsigned char x[4];
    uint32_t v = 0;
    bytebuf_get(r, x, 4);
    for (int i = 0; i < 4; i++) v |= (uint32_t)x[i] << (8 * i);
    return v;
}

int64_t bytebuf_get_i64(bytebuf_reader *r) { return (int64_t)bytebuf_get_u64(r); }

double bytebuf_get_f64(bytebuf_reader *r)
{
    uint64_t u = bytebuf_get_u64(r);
    double v;
    memcpy(&v, &u, 8);
    return v;
}

int bytebuf_get_f64s(bytebuf_reader *r, double *out, size_t n)
{
    if (r->overrun || n > (r->len - r->pos) / 8) {
        r->overrun = 1;
        memset(out, 0, n * sizeof *out);
        return -1;
    }
    if (bytebuf_host_le()) {
        if (n) memcpy(out, r->p + r->pos, 8 * n);
        r->pos += 8 * n;
        return 0;
    }
    for (size_t i = 0; i < n; i++) out[i] = bytebuf_get_f64(r);
    return 0;
}
