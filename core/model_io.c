/*
** model_io.c: the model file format (see model_io.h).
**
** Layout, all integers unsigned little-endian, all reals IEEE float64 LE:
**
**   0   magic "PNDMODEL"
**   8   u32 version (2; version 1 files have no info block)
**   12  u32 flags (0)
**   16  u64 payload length P
**   24  payload (P bytes):
**         f64 x 10   physics parameters, in pendulum_param_names order
**         u32        hidden layers
**         u32        width
**         u32        inputs (1 + 2 n_freq)
**         u32        outputs (4)
**         u32        hard_ic (0/1)
**         u32        n_freq, then f64 x n_freq feature frequencies (rad/s)
**         u32        n_windows, then per window:
**             f64 t_start, t_end, t0, y0[4], mu_t, s_t, mu_y[4], s_y[4]
**             u64 n_params, then f64 x n_params (W_0, b_0, W_1, b_1, ...)
**         the info block (version 2, 252 bytes; see model_info):
**             u32 known (MODEL_INFO_* bits; a clear bit's part is zeros)
**             32 bytes preset, NUL-padded
**             f64 y0[4], t0, t1   u64 n_points
**             u64 epochs[3] (per window: pretrain, physics, L-BFGS)   f64 seconds (TIME)
**             f64 x 16 metrics: mae, rmse, max_abs, rel_l2, each x theta v omega
**   24+P u32 CRC-32 of bytes [0, 24 + P)
**
** Loading validates in this order: magic, size of the fixed header,
** version, total length against the header, checksum, then every field of
** the payload against its range and the architecture, before allocating.
*/
#include "model_io.h"

#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "bytebuf.h"
#include "crc32.h"
#include "msg.h"

#define MODEL_HEADER     24u
#define MODEL_TRAILER    4u
#define MODEL_INFO_BYTES (4u + 32u + 6u * 8u + 8u + 3u * 8u + 8u + 16u * 8u)
#define MODEL_MAX_POINTS 1000000000ull /* far above any grid a daemon accepts */

const char *model_status_name(model_status s)
{
    static const char *const names[] = {"ok",           "truncated",  "bad_magic", "bad_version",
                                        "bad_checksum", "bad_format", "no_memory"};
    return (unsigned)s < sizeof names / sizeof *names ? names[s] : "?";
}

uint32_t model_crc32(uint32_t crc, const void *data, size_t n)
{
    return crc32_update(crc, data, n);
}

static void model_put_window(bytebuf *b, const pinn_window *w)
{
    double head[7 + 2 + 8];
    head[0] = w->t_start;
    head[1] = w->t_end;
    head[2] = w->t0;
    memcpy(head + 3, w->y0, 4 * sizeof(double));
    head[7] = w->mu_t;
    head[8] = w->s_t;
    memcpy(head + 9, w->mu_y, 4 * sizeof(double));
    memcpy(head + 13, w->s_y, 4 * sizeof(double));
    bytebuf_f64s(b, head, 17);
    bytebuf_u64(b, (uint64_t)w->net.n_params);
    bytebuf_f64s(b, w->net.params, w->net.n_params);
}

/* The 16 metrics in file order. */
static void model_metrics_flat(const pinn_metrics *mt, double *v)
{
    memcpy(v, mt->mae, sizeof mt->mae);
    memcpy(v + 4, mt->rmse, sizeof mt->rmse);
    memcpy(v + 8, mt->max_abs, sizeof mt->max_abs);
    memcpy(v + 12, mt->rel_l2, sizeof mt->rel_l2);
}

static void model_put_info(bytebuf *b, const model_info *info)
{
    model_info none;
    memset(&none, 0, sizeof none);
    const model_info *in = info ? info : &none;
    unsigned k = in->known & MODEL_INFO_ALL;
    char preset[32] = {0};
    double v[16] = {0}, c[6] = {0};
    if (k & MODEL_INFO_PRESET)
        for (int i = 0; i < 31 && in->preset[i]; i++) preset[i] = in->preset[i];
    if (k & MODEL_INFO_CASE) {
        memcpy(c, in->y0, sizeof in->y0);
        c[4] = in->t0;
        c[5] = in->t1;
    }
    bytebuf_u32(b, k);
    bytebuf_put(b, preset, sizeof preset);
    bytebuf_f64s(b, c, 6);
    bytebuf_u64(b, k & MODEL_INFO_CASE ? in->n_points : 0);
    for (int i = 0; i < 3; i++) bytebuf_u64(b, k & MODEL_INFO_TRAINING ? in->epochs[i] : 0);
    bytebuf_f64(b, k & MODEL_INFO_TIME ? in->seconds : 0);
    if (k & MODEL_INFO_METRICS) model_metrics_flat(&in->metrics, v);
    bytebuf_f64s(b, v, 16);
}

model_status model_save(const pinn_model *m, unsigned char **buf, size_t *len)
{
    return model_save_info(m, NULL, buf, len);
}

model_status model_save_info(const pinn_model *m, const model_info *info, unsigned char **buf,
                             size_t *len)
{
    bytebuf b;
    bytebuf_init(&b);
    bytebuf_put(&b, MODEL_MAGIC, 8);
    bytebuf_u32(&b, MODEL_VERSION);
    bytebuf_u32(&b, 0);
    bytebuf_u64(&b, 0); /* payload length, patched below */
    pendulum_params p = m->params;
    for (int i = 0; i < 10; i++) bytebuf_f64(&b, *pendulum_param_ref(&p, i));
    bytebuf_u32(&b, (uint32_t)m->hidden_layers);
    bytebuf_u32(&b, (uint32_t)m->width);
    bytebuf_u32(&b, (uint32_t)pinn_model_n_inputs(m));
    bytebuf_u32(&b, PENDULUM_DIM);
    bytebuf_u32(&b, (uint32_t)m->hard_ic);
    bytebuf_u32(&b, (uint32_t)m->n_freq);
    bytebuf_f64s(&b, m->freq, (size_t)m->n_freq);
    bytebuf_u32(&b, (uint32_t)m->n_windows);
    for (int w = 0; w < m->n_windows; w++) model_put_window(&b, &m->windows[w]);
    model_put_info(&b, info);
    if (!b.oom) {
        uint64_t payload = b.len - MODEL_HEADER;
        for (int i = 0; i < 8; i++) b.p[16 + i] = (unsigned char)(payload >> (8 * i));
        bytebuf_u32(&b, model_crc32(0, b.p, b.len));
    }
    *buf = bytebuf_take(&b, len);
    return *buf ? MODEL_OK : MODEL_ENOMEM;
}

static model_status model_fail(char *err, size_t size, model_status s, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static model_status model_fail(char *err, size_t size, model_status s, const char *fmt, ...)
{
    if (err && size) {
        va_list ap;
        va_start(ap, fmt);
        msg_vformat(err, size, fmt, ap);
        va_end(ap);
    }
    return s;
}

static int model_finite(const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* Whether n bytes at p are all zero (reals: +0.0 only). */
static int model_zero(const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++)
        if (b[i]) return 0;
    return 1;
}

/* Whether every part of info that known says nothing about is zeros, and
** the preset is NUL-padded: one file per content, so that a file loads
** and saves again to the same bytes. */
static int model_info_canonical(const model_info *in, const double *c, const double *v)
{
    size_t len = strlen(in->preset);
    return model_zero(in->preset + len, sizeof in->preset - len) &&
           ((in->known & MODEL_INFO_PRESET) || len == 0) &&
           ((in->known & MODEL_INFO_CASE) || (model_zero(c, 6 * sizeof *c) && in->n_points == 0)) &&
           ((in->known & MODEL_INFO_TRAINING) || model_zero(in->epochs, sizeof in->epochs)) &&
           ((in->known & MODEL_INFO_TIME) || model_zero(&in->seconds, sizeof in->seconds)) &&
           ((in->known & MODEL_INFO_METRICS) || model_zero(v, 16 * sizeof *v));
}

static int model_nonneg(const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]) || v[i] < 0) return 0;
    return 1;
}

/* The info block of a version 2 payload into *info; NULL when it holds
** up, else what is wrong with it. */
static const char *model_parse_info(bytebuf_reader *r, model_info *info)
{
    double c[6], v[16];
    info->known = bytebuf_get_u32(r);
    bytebuf_get(r, info->preset, sizeof info->preset);
    bytebuf_get_f64s(r, c, 6);
    info->n_points = bytebuf_get_u64(r);
    for (int i = 0; i < 3; i++) info->epochs[i] = bytebuf_get_u64(r);
    info->seconds = bytebuf_get_f64(r);
    if (bytebuf_get_f64s(r, v, 16) != 0 || r->overrun) return "the info block is cut short";
    if (info->known & ~MODEL_INFO_ALL) return "the info block has unknown parts";
    if (info->preset[sizeof info->preset - 1] != '\0') return "the preset is not terminated";
    if (!model_info_canonical(info, c, v)) return "the info block has values in unknown parts";
    for (size_t i = 0; info->preset[i]; i++)
        if (info->preset[i] < 0x21 || info->preset[i] > 0x7e) return "the preset is not a name";
    memcpy(info->y0, c, sizeof info->y0);
    info->t0 = c[4];
    info->t1 = c[5];
    if ((info->known & MODEL_INFO_CASE) &&
        (!model_finite(c, 6) || !(c[5] > c[4]) || !isfinite(c[5] - c[4]) || info->n_points < 1 ||
         info->n_points > MODEL_MAX_POINTS))
        return "the training case is out of range";
    if ((info->known & MODEL_INFO_TRAINING) &&
        (info->epochs[0] > MODEL_MAX_POINTS || info->epochs[1] > MODEL_MAX_POINTS ||
         info->epochs[2] > MODEL_MAX_POINTS))
        return "the epochs are out of range";
    if ((info->known & MODEL_INFO_TIME) && !model_nonneg(&info->seconds, 1))
        return "the training time is out of range";
    if ((info->known & MODEL_INFO_METRICS) && !model_nonneg(v, 16))
        return "the metrics are not finite";
    memcpy(info->metrics.mae, v, sizeof info->metrics.mae);
    memcpy(info->metrics.rmse, v + 4, sizeof info->metrics.rmse);
    memcpy(info->metrics.max_abs, v + 8, sizeof info->metrics.max_abs);
    memcpy(info->metrics.rel_l2, v + 12, sizeof info->metrics.rel_l2);
    return NULL;
}

/* Parse the (checksummed) payload of a file of the given version into *m
** and *info. */
static model_status model_parse(bytebuf_reader *r, unsigned version, pinn_model *m,
                                model_info *info, char *err, size_t es)
{
#define FORMAT(...)                                                                                \
    return model_fail(err, es, MODEL_EFORMAT, "model file is malformed: " __VA_ARGS__)
    double pv[10];
    bytebuf_get_f64s(r, pv, 10);
    for (int i = 0; i < 10; i++) *pendulum_param_ref(&m->params, i) = pv[i];
    const char *why = NULL, *bad = pendulum_params_validate(&m->params, &why);
    if (bad) FORMAT("parameter %s %s", bad, why);
    uint32_t hidden = bytebuf_get_u32(r), width = bytebuf_get_u32(r), n_in = bytebuf_get_u32(r);
    uint32_t n_out = bytebuf_get_u32(r), hard = bytebuf_get_u32(r), n_freq = bytebuf_get_u32(r);
    /* hidden > MAX - 1, not hidden + 1 > MAX: that wraps for 0xffffffff */
    if (hidden < 1 || hidden > MLP_MAX_LAYERS - 1) FORMAT("%u hidden layers", hidden);
    if (width < 1 || width > 4096) FORMAT("width %u", width);
    if (n_freq > PINN_MAX_FREQ) FORMAT("%u time-feature frequencies", n_freq);
    if (n_in != 1 + 2 * n_freq) FORMAT("%u inputs for %u frequencies", n_in, n_freq);
    if (n_out != PENDULUM_DIM) FORMAT("%u outputs (expected 4)", n_out);
    if (hard > 1) FORMAT("hard_ic flag %u", hard);
    m->hidden_layers = (int)hidden;
    m->width = (int)width;
    m->hard_ic = (int)hard;
    m->n_freq = (int)n_freq;
    bytebuf_get_f64s(r, m->freq, n_freq);
    if (!model_finite(m->freq, n_freq)) FORMAT("non-finite frequency");
    uint32_t nw = bytebuf_get_u32(r);
    if (r->overrun) FORMAT("header fields run past the payload");
    if (nw < 1 || nw > PINN_MAX_WINDOWS) FORMAT("%u windows", nw);
    int sizes[MLP_MAX_LAYERS + 1];
    sizes[0] = (int)n_in;
    for (uint32_t l = 1; l <= hidden; l++) sizes[l] = (int)width;
    sizes[hidden + 1] = PENDULUM_DIM;
    size_t n_params = 0;
    for (uint32_t l = 0; l <= hidden; l++)
        n_params += (size_t)sizes[l + 1] * (size_t)sizes[l] + (size_t)sizes[l + 1];
    /* every window needs 17 reals, a count and its parameters: check before allocating */
    size_t tail = version >= 2 ? MODEL_INFO_BYTES : 0;
    if (bytebuf_remaining(r) < tail ||
        (bytebuf_remaining(r) - tail) / nw < 17 * 8 + 8 + n_params * 8)
        FORMAT("%zu payload bytes left for %u windows of %zu parameters", bytebuf_remaining(r), nw,
               n_params);
    m->windows = calloc(nw, sizeof *m->windows);
    if (!m->windows) return model_fail(err, es, MODEL_ENOMEM, "out of memory loading a model");
    m->n_windows = (int)nw;
    for (uint32_t w = 0; w < nw; w++) {
        pinn_window *pw = &m->windows[w];
        double h[17];
        bytebuf_get_f64s(r, h, 17);
        if (!model_finite(h, 17)) FORMAT("window %u has a non-finite value", w);
        pw->t_start = h[0];
        pw->t_end = h[1];
        pw->t0 = h[2];
        memcpy(pw->y0, h + 3, sizeof pw->y0);
        pw->mu_t = h[7];
        pw->s_t = h[8];
        memcpy(pw->mu_y, h + 9, sizeof pw->mu_y);
        memcpy(pw->s_y, h + 13, sizeof pw->s_y);
        if (!(pw->t_end > pw->t_start)) FORMAT("window %u has an empty span", w);
        /* finite ends can still span more than a double holds (-1e308 to 1e308):
        ** nothing could integrate or normalise over it */
        if (!isfinite(pw->t_end - pw->t_start) || !isfinite(pw->t_end - m->windows[0].t_start))
            FORMAT("window %u spans %g to %g: the span is not finite", w, pw->t_start, pw->t_end);
        if (w > 0 && !(pw->t_start >= m->windows[w - 1].t_start)) FORMAT("windows out of order");
        if (!(pw->s_t > 0)) FORMAT("window %u has time scale %g", w, pw->s_t);
        for (int c = 0; c < PENDULUM_DIM; c++)
            if (!(pw->s_y[c] > 0)) FORMAT("window %u has state scale %g", w, pw->s_y[c]);
        uint64_t np = bytebuf_get_u64(r);
        if (np != n_params)
            FORMAT("window %u has %llu parameters, the architecture %zu", w, (unsigned long long)np,
                   n_params);
        if (mlp_init(&pw->net, (int)hidden + 1, sizes) != 0)
            return model_fail(err, es, MODEL_ENOMEM, "out of memory loading a model");
        if (bytebuf_get_f64s(r, pw->net.params, n_params) != 0) FORMAT("window %u is cut short", w);
        if (!model_finite(pw->net.params, n_params)) FORMAT("window %u has a non-finite weight", w);
    }
    const char *bad_info = version >= 2 ? model_parse_info(r, info) : NULL;
    if (bad_info) FORMAT("%s", bad_info);
    if (bytebuf_remaining(r) != 0)
        FORMAT("%zu unexpected bytes after the last window", bytebuf_remaining(r));
    return MODEL_OK;
#undef FORMAT
}

model_status model_load(const unsigned char *buf, size_t len, pinn_model **out, char *err,
                        size_t err_size)
{
    return model_load_info(buf, len, out, NULL, err, err_size);
}

model_status model_load_info(const unsigned char *buf, size_t len, pinn_model **out,
                             model_info *info, char *err, size_t err_size)
{
    model_info scratch;
    if (!info) info = &scratch;
    memset(info, 0, sizeof *info);
    *out = NULL;
    if (err && err_size) err[0] = '\0';
    size_t ml = len < 8 ? len : 8;
    if (!buf || len == 0) return model_fail(err, err_size, MODEL_ETRUNCATED, "model file is empty");
    if (memcmp(buf, MODEL_MAGIC, ml) != 0)
        return model_fail(err, err_size, MODEL_EMAGIC,
                          "not a pendulumd model file (bad magic number)");
    if (len < MODEL_HEADER + MODEL_TRAILER)
        return model_fail(err, err_size, MODEL_ETRUNCATED,
                          "model file truncated: %zu bytes, shorter than the %u-byte header", len,
                          MODEL_HEADER + MODEL_TRAILER);
    bytebuf_reader r;
    bytebuf_reader_init(&r, buf + 8, MODEL_HEADER - 8);
    uint32_t version = bytebuf_get_u32(&r), flags = bytebuf_get_u32(&r);
    uint64_t payload = bytebuf_get_u64(&r);
    if (version < 1 || version > MODEL_VERSION)
        return model_fail(err, err_size, MODEL_EVERSION,
                          "model file version %u is not supported (this build reads versions 1 "
                          "to %u)",
                          version, MODEL_VERSION);
    uint64_t want = (uint64_t)MODEL_HEADER + MODEL_TRAILER + payload;
    if (payload > len || want > len)
        return model_fail(err, err_size, MODEL_ETRUNCATED,
                          "model file truncated: %zu bytes, header says %llu", len,
                          (unsigned long long)(payload > len ? payload : want));
    if (want < len)
        return model_fail(err, err_size, MODEL_EFORMAT,
                          "model file has %zu trailing bytes after the checksum",
                          len - (size_t)want);
    size_t body = MODEL_HEADER + (size_t)payload;
    const unsigned char *c = buf + body;
    uint32_t stored =
        (uint32_t)c[0] | (uint32_t)c[1] << 8 | (uint32_t)c[2] << 16 | (uint32_t)c[3] << 24;
    uint32_t actual = model_crc32(0, buf, body);
    if (stored != actual)
        return model_fail(err, err_size, MODEL_ECHECKSUM,
                          "model file is corrupted: checksum %08x, expected %08x", actual, stored);
    if (flags != 0)
        return model_fail(err, err_size, MODEL_EFORMAT, "model file has unknown flags %08x", flags);
    pinn_model *m = calloc(1, sizeof *m);
    if (!m) return model_fail(err, err_size, MODEL_ENOMEM, "out of memory loading a model");
    bytebuf_reader_init(&r, buf + MODEL_HEADER, (size_t)payload);
    model_status s = model_parse(&r, version, m, info, err, err_size);
    if (s != MODEL_OK) {
        pinn_model_free(m);
        memset(info, 0, sizeof *info);
        return s;
    }
    info->version = version;
    *out = m;
    return MODEL_OK;
}
