/*
** pinn_ckpt.c: encoding and decoding of training checkpoints (layout in
** pinn_ckpt.h).
**
** Tuned for untrusted input: a checkpoint comes back from a file or the
** store, so decoding checks the frame (magic, CRC) before it reads, the
** hashes before it trusts the sizes, every position against the config,
** and reads through a bounds-checked reader that latches an overrun,
** which is tested once at the end (tests/fuzz feeds it garbage). Encoding
** is one pass into a growable buffer with the model file's CRC (slicing-by-8,
** about 2 GB/s): the trainer encodes only when its hook says a checkpoint
** is due, so the tens of megabytes of L-BFGS history cost nothing between.
*/
#include "pinn_ckpt.h"

#include <assert.h>
#include <stdarg.h>
#include <string.h>

#include "bytebuf.h"
#include "model_io.h"
#include "msg.h"

#define PINN_CKPT_MAGIC   "PNDCKPT1"
#define PINN_CKPT_VERSION 2u

/* ---------------------------------------------------------------- encode */

/* Version, hashes, sizes, the window states and the finished weights. */
static void pinn_ckpt_put_run(bytebuf *b, const pinn_ckpt_run *run)
{
    int W = run->cfg->windows;
    bytebuf_u32(b, PINN_CKPT_VERSION);
    bytebuf_u64(b, pinn_config_hash(run->cfg));
    bytebuf_u64(b, pinn_data_hash(run->data));
    bytebuf_u64(b, run->n_params);
    bytebuf_u32(b, (uint32_t)W);
    for (int k = 0; k < W; k++) bytebuf_u32(b, run->state[k]);
    for (int k = 0; k < W; k++)
        if (run->state[k] == PINN_WIN_DONE)
            bytebuf_f64s(b, run->done + (size_t)k * run->n_params, run->n_params);
}

/* Position, generator, lambda_physics, the last losses. */
static void pinn_ckpt_put_position(bytebuf *b, const pinn_wtrain *w)
{
    bytebuf_u32(b, (uint32_t)w->window);
    bytebuf_u32(b, (uint32_t)w->phase);
    bytebuf_i64(b, w->epoch);
    for (int i = 0; i < 4; i++) bytebuf_u64(b, w->rng.s[i]);
    bytebuf_f64(b, w->lam_p);
    double last[5] = {w->last.total, w->last.data, w->last.physics, w->last.ic, w->last_lr};
    bytebuf_f64s(b, last, 5);
}

/* The current weights, AdamW, L-BFGS. */
static void pinn_ckpt_put_weights(bytebuf *b, const pinn_wtrain *w)
{
    bytebuf_f64s(b, w->lb_active ? w->lb_x : w->net.params, w->n_params);
    bytebuf_i64(b, w->opt.step);
    bytebuf_f64s(b, w->opt.m, w->n_params);
    bytebuf_f64s(b, w->opt.v, w->n_params);
    bytebuf_u32(b, (uint32_t)w->lb_active);
    if (w->lb_active) {
        bytebuf_u64(b, (uint64_t)w->cfg->n_collocation);
        bytebuf_f64s(b, w->lb_tc, (size_t)w->cfg->n_collocation);
        lbfgs_save(w->lb, b);
    }
}

/* Magic, the run, each window in training, the CRC of all of it. */
unsigned char *pinn_ckpt_encode(const pinn_ckpt_run *run, const pinn_wtrain *const *training,
                                int n_training, size_t *len)
{
    bytebuf b;
    bytebuf_init(&b);
    bytebuf_put(&b, PINN_CKPT_MAGIC, 8);
    pinn_ckpt_put_run(&b, run);
    for (int i = 0; i < n_training; i++) {
        assert(run->state[training[i]->window] == PINN_WIN_TRAINING);
        assert(i == 0 || training[i - 1]->window < training[i]->window);
        pinn_ckpt_put_position(&b, training[i]);
        pinn_ckpt_put_weights(&b, training[i]);
    }
    uint32_t crc = b.oom ? 0 : model_crc32(0, b.p, b.len);
    bytebuf_u32(&b, crc);
    return bytebuf_take(&b, len);
}

/* ---------------------------------------------------------------- decode */

/* A decoding in progress: the reader, the run it fills, the message. */
typedef struct pinn_ckpt_in {
    bytebuf_reader r;
    pinn_ckpt_run *run;
    char *err;
    size_t err_size;
} pinn_ckpt_in;

/* PINN_EBADRESUME, with the message. */
static pinn_status pinn_ckpt_bad(pinn_ckpt_in *in, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
static pinn_status pinn_ckpt_bad(pinn_ckpt_in *in, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    msg_vformat(in->err, in->err_size, fmt, ap);
    va_end(ap);
    return PINN_EBADRESUME;
}

/* The frame: length, magic, CRC (when check_crc: the second pass reads
** bytes the first has checked); then the reader over what is inside. */
static pinn_status pinn_ckpt_get_frame(pinn_ckpt_in *in, const unsigned char *p, size_t len,
                                       int check_crc)
{
    if (len < 8 + 4 + 16 + 4 || memcmp(p, PINN_CKPT_MAGIC, 8) != 0)
        return pinn_ckpt_bad(in, "resume buffer is not a pendulumd training checkpoint");
    bytebuf_reader_init(&in->r, p + 8, len - 8 - 4);
    if (!check_crc) return PINN_OK;
    uint32_t want = model_crc32(0, p, len - 4);
    uint32_t got = (uint32_t)p[len - 4] | (uint32_t)p[len - 3] << 8 | (uint32_t)p[len - 2] << 16 |
                   (uint32_t)p[len - 1] << 24;
    if (want != got) return pinn_ckpt_bad(in, "checkpoint is corrupted (checksum mismatch)");
    return PINN_OK;
}

/* Version and hashes: this build, this config, this data; the sizes. */
static pinn_status pinn_ckpt_get_origin(pinn_ckpt_in *in)
{
    const pinn_ckpt_run *run = in->run;
    if (bytebuf_get_u32(&in->r) != PINN_CKPT_VERSION)
        return pinn_ckpt_bad(in, "checkpoint version is not supported by this build");
    if (bytebuf_get_u64(&in->r) != pinn_config_hash(run->cfg))
        return pinn_ckpt_bad(in, "checkpoint was made with a different training configuration");
    if (bytebuf_get_u64(&in->r) != pinn_data_hash(run->data))
        return pinn_ckpt_bad(in, "checkpoint was made with different reference data");
    if (bytebuf_get_u64(&in->r) != run->n_params ||
        bytebuf_get_u32(&in->r) != (uint32_t)run->cfg->windows)
        return pinn_ckpt_bad(in, "checkpoint network size does not match the configuration");
    return PINN_OK;
}

/* The window states; *n_training counts those in training. */
static pinn_status pinn_ckpt_get_states(pinn_ckpt_in *in, int *n_training)
{
    *n_training = 0;
    for (int k = 0; k < in->run->cfg->windows; k++) {
        uint32_t st = bytebuf_get_u32(&in->r);
        if (st > PINN_WIN_DONE)
            return pinn_ckpt_bad(in, "checkpoint window %d state is invalid", k);
        in->run->state[k] = (unsigned char)st;
        *n_training += st == PINN_WIN_TRAINING;
    }
    return in->r.overrun ? pinn_ckpt_bad(in, "checkpoint is truncated") : PINN_OK;
}

/* Frame, origin and states: what both passes read first. */
static pinn_status pinn_ckpt_get_head(pinn_ckpt_in *in, const unsigned char *p, size_t len,
                                      int check_crc, int *n_training)
{
    pinn_status s = pinn_ckpt_get_frame(in, p, len, check_crc);
    if (s == PINN_OK) s = pinn_ckpt_get_origin(in);
    if (s == PINN_OK) s = pinn_ckpt_get_states(in, n_training);
    return s;
}

pinn_status pinn_ckpt_peek(pinn_ckpt_run *run, const unsigned char *p, size_t len, int *n_training,
                           char *err, size_t err_size)
{
    pinn_ckpt_in in = {{NULL, 0, 0, 0}, run, err, err_size};
    return pinn_ckpt_get_head(&in, p, len, 1, n_training);
}

/* Window (in training, after the previous one), phase and epoch (in range
** for the config), generator, lambda_physics, the last losses. */
static pinn_status pinn_ckpt_get_position(pinn_ckpt_in *in, pinn_wtrain *w, int after)
{
    const pinn_config *c = in->run->cfg;
    uint32_t window = bytebuf_get_u32(&in->r), phase = bytebuf_get_u32(&in->r);
    int64_t epoch = bytebuf_get_i64(&in->r);
    if (window >= (uint32_t)c->windows || (int)window <= after ||
        in->run->state[window] != PINN_WIN_TRAINING || phase >= PINN_N_PHASES || epoch < 0 ||
        epoch > pinn_config_phase_epochs(c, (int)phase))
        return pinn_ckpt_bad(
            in, "checkpoint position (window %u, phase %u, epoch %lld) is out of range", window,
            phase, (long long)epoch);
    w->window = (int)window;
    w->phase = (int)phase;
    w->epoch = (long)epoch;
    for (int i = 0; i < 4; i++) w->rng.s[i] = bytebuf_get_u64(&in->r);
    w->lam_p = bytebuf_get_f64(&in->r);
    double last[5];
    bytebuf_get_f64s(&in->r, last, 5);
    w->last = (pinn_losses){last[0], last[1], last[2], last[3]};
    w->last_lr = last[4];
    return PINN_OK;
}

/* The current weights, AdamW. */
static void pinn_ckpt_get_weights(pinn_ckpt_in *in, pinn_wtrain *w)
{
    bytebuf_get_f64s(&in->r, w->net.params, w->n_params);
    w->opt.step = (long)bytebuf_get_i64(&in->r);
    bytebuf_get_f64s(&in->r, w->opt.m, w->n_params);
    bytebuf_get_f64s(&in->r, w->opt.v, w->n_params);
}

/* The L-BFGS state, present only in the lbfgs phase after its start. */
static pinn_status pinn_ckpt_get_lbfgs(pinn_ckpt_in *in, pinn_wtrain *w)
{
    uint32_t active = bytebuf_get_u32(&in->r);
    if (active > 1 || (active && w->phase != PINN_LBFGS))
        return pinn_ckpt_bad(in, "checkpoint optimiser state is inconsistent");
    if (!active) return PINN_OK;
    if (pinn_wtrain_lbfgs_alloc(w) != 0) return PINN_ENOMEM;
    size_t nc = (size_t)w->cfg->n_collocation;
    if (bytebuf_get_u64(&in->r) != (uint64_t)nc || bytebuf_get_f64s(&in->r, w->lb_tc, nc) != 0 ||
        lbfgs_load(w->lb, &in->r) != 0)
        return pinn_ckpt_bad(in, "checkpoint L-BFGS state is truncated or inconsistent");
    memcpy(w->lb_x, w->net.params, w->n_params * sizeof(double));
    w->lb_active = 1;
    return PINN_OK;
}

/* The parts in the order of the layout; nothing may be left over. */
pinn_status pinn_ckpt_decode(pinn_ckpt_run *run, pinn_wtrain *slots, int n_training,
                             const unsigned char *p, size_t len, char *err, size_t err_size)
{
    pinn_ckpt_in in = {{NULL, 0, 0, 0}, run, err, err_size};
    int n = 0;
    pinn_status s = pinn_ckpt_get_head(&in, p, len, 0, &n);
    if (s == PINN_OK && n != n_training)
        s = pinn_ckpt_bad(&in, "checkpoint changed between its two readings");
    for (int k = 0; s == PINN_OK && k < run->cfg->windows; k++)
        if (run->state[k] == PINN_WIN_DONE)
            bytebuf_get_f64s(&in.r, run->done + (size_t)k * run->n_params, run->n_params);
    for (int i = 0, after = -1; s == PINN_OK && i < n_training; after = slots[i++].window) {
        s = pinn_ckpt_get_position(&in, &slots[i], after);
        if (s == PINN_OK) pinn_ckpt_get_weights(&in, &slots[i]);
        if (s == PINN_OK) s = pinn_ckpt_get_lbfgs(&in, &slots[i]);
    }
    if (s == PINN_OK && (in.r.overrun || bytebuf_remaining(&in.r) != 0))
        s = pinn_ckpt_bad(&in, "checkpoint is truncated or has trailing bytes");
    return s;
}
