/*
** bytebuf.h: little-endian binary encoding into growable buffers and
** bounds-checked decoding out of borrowed ones.
**
** Shared by the model file format (model_io) and the training checkpoints
** (pinn, lbfgs). Writers latch an out-of-memory flag instead of failing
** call by call, readers latch an overrun flag and return zeros after it, so
** encoding and decoding code reads straight through and checks once.
*/
#ifndef BYTEBUF_H
#define BYTEBUF_H

#include <stddef.h>
#include <stdint.h>

typedef struct bytebuf {
    unsigned char *p; /* owned, len bytes used of cap */
    size_t len, cap;
    int oom; /* an allocation failed: contents are incomplete */
} bytebuf;

void bytebuf_init(bytebuf *b);
void bytebuf_free(bytebuf *b);
/* Hand the bytes to the caller (free() them); *b becomes empty. NULL when
** b->oom. */
unsigned char *bytebuf_take(bytebuf *b, size_t *len);

void bytebuf_put(bytebuf *b, const void *data, size_t n);
void bytebuf_u32(bytebuf *b, uint32_t v);
void bytebuf_u64(bytebuf *b, uint64_t v);
void bytebuf_i64(bytebuf *b, int64_t v);
void bytebuf_f64(bytebuf *b, double v);
void bytebuf_f64s(bytebuf *b, const double *v, size_t n);

typedef struct bytebuf_reader {
    const unsigned char *p; /* borrowed */
    size_t len, pos;
    int overrun; /* a read went past the end */
} bytebuf_reader;

void bytebuf_reader_init(bytebuf_reader *r, const unsigned char *p, size_t len);
size_t bytebuf_remaining(const bytebuf_reader *r);
/* Each returns the value, or 0 (zero bytes) after setting r->overrun. */
int bytebuf_get(bytebuf_reader *r, void *out, size_t n);
uint32_t bytebuf_get_u32(bytebuf_reader *r);
uint64_t bytebuf_get_u64(bytebuf_reader *r);
int64_t bytebuf_get_i64(bytebuf_reader *r);
double bytebuf_get_f64(bytebuf_reader *r);
/* n doubles into out; returns 0, or -1 (out zeroed) when fewer remain. */
int bytebuf_get_f64s(bytebuf_reader *r, double *out, size_t n);

#endif
