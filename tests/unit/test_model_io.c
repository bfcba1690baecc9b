/*
** test_model_io.c: the model file format: round trip, one test per
** corruption class (truncated, foreign, version, checksum, inconsistent
** contents), and a fuzz-ish loop of random truncations and bit flips that
** must never crash (run under ASan and valgrind by make test).
*/
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mlp.h"
#include "model_io.h"
#include "pinn.h"
#include "unit.h"

/* A two-window model with random weights, built by hand. */
static pinn_model *sample_model(void)
{
    pinn_model *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    pendulum_params_default(&m->params);
    m->hidden_layers = 2;
    m->width = 5;
    m->hard_ic = 1;
    m->n_freq = 2;
    m->freq[0] = 2.2;
    m->freq[1] = 4.4;
    m->n_windows = 2;
    m->windows = calloc(2, sizeof *m->windows);
    if (!m->windows) {
        free(m);
        return NULL;
    }
    int sizes[4] = {5, 5, 5, 4};
    mlp_rng r;
    mlp_rng_seed(&r, 3);
    for (int w = 0; w < 2; w++) {
        pinn_window *pw = &m->windows[w];
        pw->t_start = 5.0 * w;
        pw->t_end = 5.0 * (w + 1);
        pw->t0 = pw->t_start;
        for (int c = 0; c < 4; c++) {
            pw->y0[c] = 0.1 * (c + w);
            pw->mu_y[c] = 0.01 * c;
            pw->s_y[c] = 0.5 + c;
        }
        pw->mu_t = pw->t_start + 2.5;
        pw->s_t = 1.44;
        if (mlp_init(&pw->net, 3, sizes) != 0) {
            pinn_model_free(m);
            return NULL;
        }
        mlp_init_glorot(&pw->net, &r);
    }
    return m;
}

static int save(const pinn_model *m, unsigned char **buf, size_t *len)
{
    return model_save(m, buf, len) == MODEL_OK ? 0 : -1;
}

/* Rewrite the CRC after a deliberate edit, so the edit reaches the parser. */
static void fix_crc(unsigned char *buf, size_t len)
{
    uint32_t c = model_crc32(0, buf, len - 4);
    for (int i = 0; i < 4; i++) buf[len - 4 + i] = (unsigned char)(c >> (8 * i));
}

TEST(model_io_round_trip)
{
    pinn_model *m = sample_model(), *back = NULL;
    CHECK(m);
    unsigned char *a = NULL, *b = NULL;
    size_t la, lb;
    char err[200];
    CHECK(save(m, &a, &la) == 0);
    CHECK(memcmp(a, MODEL_MAGIC, 8) == 0);
    model_status st = model_load(a, la, &back, err, sizeof err);
    CHECK_MSG(st == MODEL_OK, "%s", err);
    CHECK(save(back, &b, &lb) == 0);
    int same = la == lb && memcmp(a, b, la) == 0;
    double t[5] = {-1.0, 0.5, 4.999, 5.0, 12.0}, y1[20], y2[20], d1[20], d2[20];
    CHECK(pinn_predict(m, t, 5, y1, d1) == 0 && pinn_predict(back, t, 5, y2, d2) == 0);
    int pred_same = memcmp(y1, y2, sizeof y1) == 0 && memcmp(d1, d2, sizeof d1) == 0;
    int fields = back->n_windows == 2 && back->hard_ic == 1 && back->n_freq == 2 &&
                 back->freq[1] == 4.4 && back->windows[1].s_y[3] == 3.5 && back->params.g == 9.81;
    free(a);
    free(b);
    pinn_model_free(m);
    pinn_model_free(back);
    CHECK(same && pred_same && fields);
    CHECK(model_crc32(0, "123456789", 9) == 0xcbf43926u); /* the standard check value */
}

TEST(model_io_truncated)
{
    pinn_model *m = sample_model(), *back = NULL;
    CHECK(m);
    unsigned char *a = NULL;
    size_t la;
    CHECK(save(m, &a, &la) == 0);
    pinn_model_free(m);
    char err[200];
    int bad = -1;
    for (size_t n = 0; n < la; n++) {
        model_status st = model_load(a, n, &back, err, sizeof err);
        int says = strstr(err, "truncated") || strstr(err, "empty");
        if (st != MODEL_ETRUNCATED || back != NULL || !says) bad = (int)n;
    }
    free(a);
    CHECK_MSG(bad < 0, "prefix of %d bytes not reported as truncated", bad);
}

TEST(model_io_foreign_buffer)
{
    pinn_model *back = NULL;
    char err[200];
    const char *png = "\x89PNG\r\n\x1a\n0000000000000000000000000000";
    CHECK(model_load((const unsigned char *)png, 36, &back, err, sizeof err) == MODEL_EMAGIC);
    CHECK(back == NULL && strstr(err, "not a pendulumd model"));
    CHECK(model_load((const unsigned char *)"PNDCKPT1xxxx", 12, &back, err, sizeof err) ==
          MODEL_EMAGIC);
    CHECK(model_load(NULL, 0, &back, err, sizeof err) == MODEL_ETRUNCATED);
}

TEST(model_io_bad_version)
{
    pinn_model *m = sample_model(), *back = NULL;
    CHECK(m);
    unsigned char *a = NULL;
    size_t la;
    CHECK(save(m, &a, &la) == 0);
    pinn_model_free(m);
    a[8] = 3; /* version 3 */
    fix_crc(a, la);
    char err[200];
    model_status st = model_load(a, la, &back, err, sizeof err);
    free(a);
    CHECK(st == MODEL_EVERSION && back == NULL && strstr(err, "version 3"));
}

TEST(model_io_bad_checksum)
{
    pinn_model *m = sample_model(), *back = NULL;
    CHECK(m);
    unsigned char *a = NULL;
    size_t la;
    CHECK(save(m, &a, &la) == 0);
    pinn_model_free(m);
    char err[200];
    int bad = -1;
    /* every single-byte change in the payload or the CRC itself is caught */
    for (size_t i = 24; i < la; i += 7) {
        a[i] ^= 0x5a;
        model_status st = model_load(a, la, &back, err, sizeof err);
        if (st != MODEL_ECHECKSUM || back) bad = (int)i;
        a[i] ^= 0x5a;
    }
    free(a);
    CHECK_MSG(bad < 0, "corruption at byte %d not caught by the checksum", bad);
    CHECK(strstr(err, "corrupted"));
}

TEST(model_io_inconsistent_contents)
{
    pinn_model *m = sample_model(), *back = NULL;
    CHECK(m);
    unsigned char *a = NULL;
    size_t la;
    CHECK(save(m, &a, &la) == 0);
    pinn_model_free(m);
    char err[200];
    /* payload at 24: 10 params (80 bytes), u32 hidden, width, inputs, outputs,
    ** hard_ic, n_freq, 2 frequencies (16 bytes), u32 windows */
    size_t off_width = 24 + 84, off_nout = 24 + 92, off_nw = 24 + 120;
    unsigned char *b = malloc(la);
    CHECK(b);
    struct {
        size_t off;
        unsigned char val;
        const char *says;
    } cases[] = {{off_width, 6, "parameters"}, /* width 6: parameter count no longer fits */
                 {off_nout, 3, "outputs"},     /* 3 outputs */
                 {off_nw, 0, "windows"},       /* 0 windows */
                 {off_nw, 200, "windows"},     /* 200 windows */
                 {24 + 7, 0xff, "parameter"}}; /* M = NaN-ish: invalid physics */
    int bad = -1;
    for (int k = 0; k < 5; k++) {
        memcpy(b, a, la);
        b[cases[k].off] = cases[k].val;
        fix_crc(b, la);
        model_status st = model_load(b, la, &back, err, sizeof err);
        if (st != MODEL_EFORMAT || back || !strstr(err, cases[k].says)) bad = k;
    }
    /* trailing garbage after the checksum */
    unsigned char *c = malloc(la + 3);
    CHECK(c);
    memcpy(c, a, la);
    memset(c + la, 0, 3);
    model_status st = model_load(c, la + 3, &back, err, sizeof err);
    free(a);
    free(b);
    free(c);
    CHECK_MSG(bad < 0, "inconsistent case %d not refused as bad_format (%s)", bad, err);
    CHECK(st == MODEL_EFORMAT && strstr(err, "trailing"));
}

TEST(model_io_fuzz_never_crashes)
{
    pinn_model *m = sample_model();
    CHECK(m);
    unsigned char *a = NULL;
    size_t la;
    CHECK(save(m, &a, &la) == 0);
    pinn_model_free(m);
    unsigned char *b = malloc(la);
    CHECK(b);
    mlp_rng r;
    mlp_rng_seed(&r, 2024);
    char err[200];
    int accepted_corrupt = 0, loaded = 0;
    for (int it = 0; it < 3000; it++) {
        memcpy(b, a, la);
        size_t n = la;
        int mode = it % 3;
        if (mode != 1) n = (size_t)(mlp_rng_uniform(&r) * (double)(la + 1));
        int flips = 1 + (int)(mlp_rng_uniform(&r) * 4);
        for (int f = 0; f < flips && n > 0; f++) {
            size_t i = (size_t)(mlp_rng_uniform(&r) * (double)n);
            b[i] ^= (unsigned char)(1u << (mlp_rng_next(&r) % 8));
        }
        /* mode 2: re-sign the damaged buffer so the flips reach the parser */
        if (mode == 2 && n >= 28) fix_crc(b, n);
        pinn_model *back = NULL;
        model_status st = model_load(b, n, &back, err, sizeof err);
        if (st == MODEL_OK) {
            loaded++;
            double t = 1.0, y[4];
            if (pinn_predict(back, &t, 1, y, NULL) != 0) accepted_corrupt++;
            if (mode != 2) accepted_corrupt++; /* only a re-signed buffer may pass */
            pinn_model_free(back);
        } else if (back != NULL || err[0] == '\0') {
            accepted_corrupt++;
        }
    }
    free(a);
    free(b);
    CHECK_MSG(accepted_corrupt == 0, "%d bad outcomes (%d loads)", accepted_corrupt, loaded);
}

TEST(model_io_span_not_finite)
{
    /* both ends finite, the span not: nothing could integrate over it (the
    ** reference run of compare), so the file is refused where it is read */
    pinn_model *m = sample_model(), *back = NULL;
    CHECK(m);
    m->windows[0].t_start = -1.5e308;
    m->windows[0].t_end = 1.5e308;
    m->windows[1].t_start = 1.5e308;
    m->windows[1].t_end = 1.7e308;
    unsigned char *a = NULL;
    size_t la;
    char err[200] = "";
    CHECK(save(m, &a, &la) == 0);
    pinn_model_free(m);
    model_status st = model_load(a, la, &back, err, sizeof err);
    free(a);
    CHECK_MSG(st == MODEL_EFORMAT && !back && strstr(err, "not finite"), "status %d: %s", (int)st,
              err);
}

/* A version 1 file of m, laid out as version 1 wrote it (no info block):
** the version 2 file with its 252-byte info block cut, version and
** payload length set back, re-signed. */
static unsigned char *version1_file(const pinn_model *m, size_t *len)
{
    unsigned char *a = NULL;
    size_t la;
    if (save(m, &a, &la)) return NULL;
    size_t lv1 = la - 252;
    uint64_t payload = lv1 - 28;
    a[8] = 1;
    for (int i = 0; i < 8; i++) a[16 + i] = (unsigned char)(payload >> (8 * i));
    fix_crc(a, lv1);
    *len = lv1;
    return a;
}

TEST(model_io_version1_files_still_load)
{
    pinn_model *m = sample_model(), *back = NULL;
    CHECK(m);
    size_t l1 = 0;
    unsigned char *v1 = version1_file(m, &l1);
    CHECK(v1);
    model_info info;
    char err[200] = "";
    model_status st = model_load_info(v1, l1, &back, &info, err, sizeof err);
    CHECK_MSG(st == MODEL_OK, "%s", err);
    double t[3] = {0.5, 5.0, 9.0}, y1[12], y2[12];
    CHECK(pinn_predict(m, t, 3, y1, NULL) == 0 && pinn_predict(back, t, 3, y2, NULL) == 0);
    CHECK(memcmp(y1, y2, sizeof y1) == 0);
    CHECK(info.version == 1 && info.known == 0 && back->n_windows == 2);
    /* and what it says is written again as version 2, nothing known */
    unsigned char *again = NULL;
    size_t la = 0;
    CHECK(model_save(back, &again, &la) == MODEL_OK && la == l1 + 252 && again[8] == 2);
    pinn_model_free(back);
    CHECK(model_load_info(again, la, &back, &info, err, sizeof err) == MODEL_OK);
    CHECK(info.version == 2 && info.known == 0);
    free(v1);
    free(again);
    pinn_model_free(back);
    pinn_model_free(m);
}

static void sample_info(model_info *in)
{
    memset(in, 0, sizeof *in);
    in->known = MODEL_INFO_ALL;
    snprintf(in->preset, sizeof in->preset, "accurate");
    in->y0[0] = 0.05, in->y0[1] = 0.1, in->t0 = 0, in->t1 = 10, in->n_points = 1001;
    in->epochs[0] = 2000, in->epochs[1] = 1000, in->epochs[2] = 200, in->seconds = 12.5;
    for (int c = 0; c < 4; c++) {
        in->metrics.mae[c] = 0.001 * (c + 1);
        in->metrics.rmse[c] = 0.002 * (c + 1);
        in->metrics.max_abs[c] = 0.01 * (c + 1);
        in->metrics.rel_l2[c] = 0.1 * (c + 1);
    }
}

TEST(model_io_info_round_trip)
{
    pinn_model *m = sample_model(), *back = NULL;
    CHECK(m);
    model_info in, out;
    sample_info(&in);
    unsigned char *a = NULL;
    size_t la = 0;
    char err[200] = "";
    CHECK(model_save_info(m, &in, &a, &la) == MODEL_OK);
    CHECK(model_load_info(a, la, &back, &out, err, sizeof err) == MODEL_OK);
    CHECK(out.version == 2 && out.known == MODEL_INFO_ALL && !strcmp(out.preset, "accurate"));
    CHECK(out.y0[1] == 0.1 && out.t1 == 10 && out.n_points == 1001 && out.epochs[2] == 200);
    CHECK(out.seconds == 12.5 && out.metrics.rel_l2[3] == in.metrics.rel_l2[3] &&
          out.metrics.mae[0] == 0.001);
    pinn_model_free(back);
    /* a part not known is written as zeros and read as unknown */
    in.known = MODEL_INFO_PRESET;
    free(a);
    CHECK(model_save_info(m, &in, &a, &la) == MODEL_OK);
    CHECK(model_load_info(a, la, &back, &out, err, sizeof err) == MODEL_OK);
    CHECK(out.known == MODEL_INFO_PRESET && out.n_points == 0 && out.metrics.mae[0] == 0);
    pinn_model_free(back);
    free(a);
    pinn_model_free(m);
}

TEST(model_io_info_out_of_range)
{
    pinn_model *m = sample_model(), *back = NULL;
    CHECK(m);
    model_info in;
    char err[200];
    int bad = -1;
    for (int k = 0; k < 4; k++) {
        sample_info(&in);
        if (k == 0) in.t1 = -1;               /* empty span */
        if (k == 1) in.metrics.rmse[2] = NAN; /* non-finite metric */
        if (k == 2) in.preset[0] = ' ';       /* not a name */
        if (k == 3) in.n_points = 0;          /* no grid */
        unsigned char *a = NULL;
        size_t la = 0;
        CHECK(model_save_info(m, &in, &a, &la) == MODEL_OK);
        model_status st = model_load(a, la, &back, err, sizeof err);
        if (st != MODEL_EFORMAT || back) bad = k;
        free(a);
    }
    /* unknown bits in the known word */
    sample_info(&in);
    unsigned char *a = NULL;
    size_t la = 0;
    CHECK(model_save_info(m, &in, &a, &la) == MODEL_OK);
    a[la - 4 - 252] = 0x3f; /* bit 32: no such part */
    fix_crc(a, la);
    model_status st = model_load(a, la, &back, err, sizeof err);
    free(a);
    pinn_model_free(m);
    CHECK_MSG(bad < 0, "bad info case %d accepted", bad);
    CHECK(st == MODEL_EFORMAT && strstr(err, "unknown parts"));
}
