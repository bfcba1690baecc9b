/*
** test_pinn.c: PINN loss gradients against finite differences (each term
** alone and their sum, with and without time features and hard IC),
** training determinism, checkpoint/resume and cancellation bit-identity,
** prediction, metrics, presets and validation. Networks and runs are tiny:
** the whole file must stay fast under valgrind.
*/
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "model_io.h"
#include "pinn.h"
#include "sim.h"
#include "unit.h"

/* ---------------------------------------------------------------- gradient checks */

typedef struct {
    pendulum_params p;
    double t_d[9], y_d[4 * 9], t_c[11], freq[4];
    pinn_batch b;
} grad_case;

static void grad_case_init(grad_case *g, int n_freq, int hard_ic)
{
    memset(g, 0, sizeof *g);
    pendulum_params_default(&g->p);
    g->p.c_x = 0.1; /* every term of f is exercised */
    g->p.c_theta = 0.05;
    g->p.F0 = 0.2;
    g->p.Omega = 1.3;
    for (int k = 0; k < 9; k++) {
        double t = 0.3 + 0.4 * k;
        g->t_d[k] = t;
        g->y_d[0 * 9 + k] = 0.3 * cos(2 * t);
        g->y_d[1 * 9 + k] = 1.0 * cos(3 * t) + 0.02 * k;
        g->y_d[2 * 9 + k] = -0.6 * sin(2 * t);
        g->y_d[3 * 9 + k] = -3.0 * sin(3 * t);
    }
    for (int k = 0; k < 11; k++) g->t_c[k] = 0.1 + 0.35 * k;
    double w[2];
    pendulum_normal_modes(&g->p, w);
    g->freq[0] = w[0];
    g->freq[1] = w[1];
    g->freq[2] = 2 * w[0];
    g->freq[3] = 2 * w[1];
    pinn_batch *b = &g->b;
    b->params = &g->p;
    b->norm.mu_t = 2.0;
    b->norm.s_t = 1.1;
    double mu[4] = {0.01, 0.05, -0.02, 0.1}, s[4] = {0.2, 0.7, 0.4, 2.1};
    memcpy(b->norm.mu_y, mu, sizeof mu);
    memcpy(b->norm.s_y, s, sizeof s);
    b->norm.t0 = 0.0;
    double y0[4] = {0.3, 1.0, 0.0, 0.0};
    memcpy(b->norm.y0, y0, sizeof y0);
    b->hard_ic = hard_ic;
    b->n_freq = n_freq;
    b->freq = g->freq;
    b->n_data = 9;
    b->t_data = g->t_d;
    b->y_data = g->y_d;
    b->n_colloc = 11;
    b->t_colloc = g->t_c;
}

static int grad_net(mlp *net, int n_in, uint64_t seed)
{
    int sizes[4] = {n_in, 7, 6, 4};
    mlp_rng r;
    if (mlp_init(net, 3, sizes) != 0) return -1;
    mlp_rng_seed(&r, seed);
    mlp_init_glorot(net, &r);
    for (size_t i = 0; i < net->n_params; i++) net->params[i] += 0.2 * (mlp_rng_uniform(&r) - 0.5);
    return 0;
}

/* Worst relative error of the analytic gradient against central
** differences, per entry with a floor of 1e-4 of the largest entry. */
static double grad_check(mlp *net, const pinn_batch *b)
{
    double *g = calloc(net->n_params, sizeof *g);
    pinn_losses L;
    if (!g || pinn_loss_eval(net, b, &L, g) != 0) {
        free(g);
        return INFINITY;
    }
    double gmax = 0.0, worst = 0.0, h = 1e-6;
    for (size_t i = 0; i < net->n_params; i++) gmax = fmax(gmax, fabs(g[i]));
    for (size_t i = 0; i < net->n_params; i++) {
        double p0 = net->params[i];
        pinn_losses lp, lm;
        net->params[i] = p0 + h;
        pinn_loss_eval(net, b, &lp, NULL);
        net->params[i] = p0 - h;
        pinn_loss_eval(net, b, &lm, NULL);
        net->params[i] = p0;
        double fd = (lp.total - lm.total) / (2 * h);
        double rel = fabs(fd - g[i]) / fmax(fmax(fabs(fd), fabs(g[i])), 1e-4 * gmax);
        if (rel > worst) worst = rel;
    }
    free(g);
    return gmax > 0 ? worst : INFINITY;
}

static void grad_check_all(int n_freq, int hard_ic)
{
    grad_case gc;
    grad_case_init(&gc, n_freq, hard_ic);
    mlp net;
    CHECK(grad_net(&net, 1 + 2 * n_freq, 11 + (uint64_t)n_freq + (uint64_t)hard_ic) == 0);
    double lams[4][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1.0, 0.7, 2.0}};
    for (int k = 0; k < 4; k++) {
        if (hard_ic && k == 2) continue; /* no IC term with a hard IC */
        gc.b.lambda_data = lams[k][0];
        gc.b.lambda_physics = lams[k][1];
        gc.b.lambda_ic = lams[k][2];
        double worst = grad_check(&net, &gc.b);
        if (!(worst < 1e-6)) {
            mlp_free(&net);
            CHECK_MSG(0, "n_freq %d hard_ic %d lambdas (%g %g %g): rel err %.3g", n_freq, hard_ic,
                      lams[k][0], lams[k][1], lams[k][2], worst);
        }
    }
    /* residual scaling changes the physics term; its gradient must follow */
    for (int c = 0; c < 4; c++) gc.b.r_scale[c] = 0.5 + c;
    double worst = grad_check(&net, &gc.b);
    mlp_free(&net);
    CHECK_MSG(worst < 1e-6, "residual scaling: rel err %.3g", worst);
}

TEST(pinn_grad_plain) { grad_check_all(0, 0); }
TEST(pinn_grad_time_features) { grad_check_all(4, 0); }
TEST(pinn_grad_hard_ic) { grad_check_all(0, 1); }
TEST(pinn_grad_features_and_hard_ic) { grad_check_all(4, 1); }

TEST(pinn_loss_terms_by_hand)
{
    /* A net with all-zero weights outputs yhat = b_out: losses are closed-form. */
    grad_case gc;
    grad_case_init(&gc, 0, 0);
    int sizes[3] = {1, 3, 4};
    mlp net;
    CHECK(mlp_init(&net, 2, sizes) == 0);
    double bo[4] = {0.1, -0.2, 0.3, 0.05};
    memcpy(net.params + mlp_bias_offset(&net, 1), bo, sizeof bo);
    gc.b.lambda_data = 1;
    gc.b.lambda_physics = 1;
    gc.b.lambda_ic = 1;
    pinn_losses L;
    CHECK(pinn_loss_eval(&net, &gc.b, &L, NULL) == 0);
    double ld = 0, lp = 0, li = 0;
    const pinn_norm *nm = &gc.b.norm;
    for (int c = 0; c < 4; c++) {
        for (int k = 0; k < 9; k++) {
            double r = bo[c] - (gc.y_d[c * 9 + k] - nm->mu_y[c]) / nm->s_y[c];
            ld += r * r / 36.0;
        }
        double r = (nm->mu_y[c] + nm->s_y[c] * bo[c] - nm->y0[c]) / nm->s_y[c];
        li += r * r / 4.0;
    }
    for (int k = 0; k < 11; k++) {
        double y[4], f[4];
        for (int c = 0; c < 4; c++) y[c] = nm->mu_y[c] + nm->s_y[c] * bo[c];
        pendulum_rhs(&gc.p, gc.t_c[k], y, f);
        for (int c = 0; c < 4; c++) lp += (f[c] / nm->s_y[c]) * (f[c] / nm->s_y[c]) / 44.0;
    }
    CHECK_NEAR(L.data, ld, 1e-14 * ld);
    CHECK_NEAR(L.ic, li, 1e-14 * li);
    CHECK_NEAR(L.physics, lp, 1e-13 * lp);
    CHECK_NEAR(L.total, ld + lp + li, 1e-13 * (ld + lp + li));
    mlp_free(&net);
}

/* ---------------------------------------------------------------- training */

typedef struct {
    sim_result r;
    pinn_data d;
} ref_data;

/* A short, coarse reference trajectory: 2 s, 41 samples. */
static int ref_make(ref_data *rd)
{
    sim_spec s;
    sim_spec_default(&s);
    s.t1 = 2.0;
    s.n_points = 41;
    s.y0[0] = 0.1;
    s.y0[1] = 0.3;
    if (sim_run(&s, &rd->r) != 0 || rd->r.status != ODE_SUCCESS) return -1;
    memset(&rd->d, 0, sizeof rd->d);
    rd->d.params = s.params;
    rd->d.t0 = s.t0;
    rd->d.t1 = s.t1;
    memcpy(rd->d.y0, s.y0, sizeof s.y0);
    rd->d.n = rd->r.n;
    rd->d.t = rd->r.t;
    rd->d.y = rd->r.y;
    sim_spec_free(&s);
    return 0;
}

static void tiny_config(pinn_config *c)
{
    CHECK(pinn_config_preset("accurate", c) == 0);
    c->hidden_layers = 2;
    c->width = 6;
    c->time_features = 1;
    c->pretrain_epochs = 6;
    c->physics_epochs = 6;
    c->lbfgs_iterations = 5;
    c->n_collocation = 15;
    c->windows = 2;
    c->lbfgs_history = 4;
    c->grad_balance = 1;
    c->progress_every = 0;
    c->seed = 99;
}

/* Checkpoints collected by the hook, and a cancel trigger. */
typedef struct {
    unsigned char *buf[64];
    size_t len[64];
    pinn_progress at[64];
    int n;
    atomic_int cancel;
    long cancel_at_call; /* progress call number that raises the flag (-1: never) */
    long progress_calls;
} hook_log;

static int hook_ckpt(const unsigned char *state, size_t len, const pinn_progress *p, void *ctx)
{
    hook_log *h = ctx;
    if (h->n >= 64) return 0;
    h->buf[h->n] = malloc(len);
    if (!h->buf[h->n]) return 1;
    memcpy(h->buf[h->n], state, len);
    h->len[h->n] = len;
    h->at[h->n] = *p;
    h->n++;
    return 0;
}

static int hook_progress(const pinn_progress *p, void *ctx)
{
    hook_log *h = ctx;
    (void)p;
    if (h->progress_calls++ == h->cancel_at_call) atomic_store(&h->cancel, 1);
    return 0;
}

static void hook_log_free(hook_log *h)
{
    for (int i = 0; i < h->n; i++) free(h->buf[i]);
    h->n = 0;
}

/* Train and serialise the model; returns the buffer (free it) or NULL. */
static unsigned char *train_bytes(const pinn_data *d, const pinn_config *c, const pinn_hooks *hk,
                                  const unsigned char *resume, size_t rlen, size_t *len,
                                  pinn_status *st)
{
    pinn_model *m = NULL;
    char err[200];
    *st = pinn_train(d, c, hk, resume, rlen, &m, NULL, err, sizeof err);
    if (*st != PINN_OK) return NULL;
    unsigned char *buf = NULL;
    if (model_save(m, &buf, len) != MODEL_OK) buf = NULL;
    pinn_model_free(m);
    return buf;
}

TEST(pinn_train_deterministic)
{
    ref_data rd;
    CHECK(ref_make(&rd) == 0);
    pinn_config c;
    tiny_config(&c);
    size_t la, lb;
    pinn_status sa, sb;
    unsigned char *a = train_bytes(&rd.d, &c, NULL, NULL, 0, &la, &sa);
    unsigned char *b = train_bytes(&rd.d, &c, NULL, NULL, 0, &lb, &sb);
    int same = a && b && la == lb && memcmp(a, b, la) == 0;
    c.seed = 100;
    size_t lc;
    pinn_status sc;
    unsigned char *cc = train_bytes(&rd.d, &c, NULL, NULL, 0, &lc, &sc);
    int differ = cc && a && (lc != la || memcmp(a, cc, la) != 0);
    free(a);
    free(b);
    free(cc);
    sim_result_free(&rd.r);
    CHECK(sa == PINN_OK && sb == PINN_OK && sc == PINN_OK);
    CHECK(same);
    CHECK(differ);
}

TEST(pinn_resume_is_bit_identical)
{
    ref_data rd;
    CHECK(ref_make(&rd) == 0);
    pinn_config c;
    tiny_config(&c);
    c.checkpoint_every = 4; /* checkpoints in every phase of both windows */
    hook_log h;
    memset(&h, 0, sizeof h);
    h.cancel_at_call = -1;
    pinn_hooks hk = {.checkpoint = hook_ckpt, .checkpoint_ctx = &h};
    size_t len;
    pinn_status st;
    unsigned char *ref = train_bytes(&rd.d, &c, &hk, NULL, 0, &len, &st);
    CHECK(st == PINN_OK && ref);
    int phases_seen[3] = {0, 0, 0}, windows_seen[2] = {0, 0}, bad = -1;
    for (int i = 0; i < h.n; i++) {
        phases_seen[h.at[i].phase] = 1;
        windows_seen[h.at[i].window] = 1;
        size_t l2;
        pinn_status s2;
        unsigned char *b = train_bytes(&rd.d, &c, NULL, h.buf[i], h.len[i], &l2, &s2);
        if (s2 != PINN_OK || !b || l2 != len || memcmp(b, ref, len) != 0) bad = i;
        free(b);
    }
    /* resume with different hook intervals is fine; with another config it is refused */
    pinn_config c2 = c;
    c2.checkpoint_every = 0;
    c2.progress_every = 3;
    size_t l3;
    pinn_status s3;
    unsigned char *b3 = train_bytes(&rd.d, &c2, NULL, h.buf[1], h.len[1], &l3, &s3);
    int ok3 = s3 == PINN_OK && b3 && l3 == len && memcmp(b3, ref, len) == 0;
    free(b3);
    c2.lr = 2e-3;
    pinn_status s4;
    unsigned char *b4 = train_bytes(&rd.d, &c2, NULL, h.buf[1], h.len[1], &l3, &s4);
    free(b4);
    /* the model inside a checkpoint: windows so far */
    pinn_model *pm = NULL;
    char perr[200];
    pinn_status s6 =
        pinn_checkpoint_model(&rd.d, &c, h.buf[h.n - 1], h.len[h.n - 1], &pm, perr, sizeof perr);
    int pm_ok = s6 == PINN_OK && pm && pm->n_windows == h.at[h.n - 1].window + 1;
    pinn_model_free(pm);
    /* a corrupted checkpoint is refused */
    h.buf[2][h.len[2] / 2] ^= 0x10;
    pinn_status s5;
    unsigned char *b5 = train_bytes(&rd.d, &c, NULL, h.buf[2], h.len[2], &l3, &s5);
    free(b5);
    int n = h.n;
    hook_log_free(&h);
    free(ref);
    sim_result_free(&rd.r);
    CHECK_MSG(bad < 0, "resume from checkpoint %d of %d differs", bad, n);
    CHECK(n >= 6 && phases_seen[0] && phases_seen[1] && phases_seen[2]);
    CHECK(windows_seen[0] && windows_seen[1]);
    CHECK(ok3);
    CHECK(s4 == PINN_EBADRESUME);
    CHECK(s5 == PINN_EBADRESUME);
    CHECK(pm_ok);
}

TEST(pinn_cancel_then_resume)
{
    ref_data rd;
    CHECK(ref_make(&rd) == 0);
    pinn_config c;
    tiny_config(&c);
    c.progress_every = 1;
    size_t len;
    pinn_status st;
    unsigned char *ref = train_bytes(&rd.d, &c, NULL, NULL, 0, &len, &st);
    CHECK(st == PINN_OK && ref);
    hook_log h;
    memset(&h, 0, sizeof h);
    h.cancel_at_call = 9; /* somewhere in the physics phase of window 0 */
    pinn_hooks hk = {.progress = hook_progress,
                     .progress_ctx = &h,
                     .checkpoint = hook_ckpt,
                     .checkpoint_ctx = &h,
                     .cancel = &h.cancel};
    pinn_model *m = NULL;
    char err[200];
    pinn_status sc = pinn_train(&rd.d, &c, &hk, NULL, 0, &m, NULL, err, sizeof err);
    int ncp = h.n;
    unsigned char *b = NULL;
    pinn_status sr = PINN_EINVAL;
    size_t l2 = 0;
    if (ncp == 1) b = train_bytes(&rd.d, &c, NULL, h.buf[0], h.len[0], &l2, &sr);
    int same = b && l2 == len && memcmp(b, ref, len) == 0;
    pinn_phase ph = ncp ? h.at[0].phase : PINN_PRETRAIN;
    free(b);
    free(ref);
    hook_log_free(&h);
    sim_result_free(&rd.r);
    CHECK(sc == PINN_CANCELLED && m == NULL);
    CHECK(ncp == 1 && ph == PINN_PHYSICS);
    CHECK(sr == PINN_OK && same);
}

TEST(pinn_train_reduces_loss_and_predicts)
{
    ref_data rd;
    CHECK(ref_make(&rd) == 0);
    pinn_config c;
    tiny_config(&c);
    c.width = 10;
    c.windows = 1;
    c.pretrain_epochs = 100;
    c.physics_epochs = 20;
    c.lbfgs_iterations = 40;
    c.lr = 1e-2;
    pinn_model *m = NULL;
    pinn_report rep;
    char err[200];
    pinn_status st = pinn_train(&rd.d, &c, NULL, NULL, 0, &m, &rep, err, sizeof err);
    CHECK_MSG(st == PINN_OK, "%s: %s", pinn_status_name(st), err);
    CHECK(rep.epochs[PINN_PRETRAIN] == 100 && rep.epochs[PINN_PHYSICS] == 20);
    CHECK(rep.epochs[PINN_LBFGS] >= 1 && rep.evaluations[PINN_LBFGS] >= rep.epochs[PINN_LBFGS]);
    CHECK(rep.last.phase == PINN_LBFGS && rep.last.loss > 0 && rep.last.loss < 0.05);
    /* hard IC: the model passes through y0 at t0 exactly (up to rounding) */
    size_t n = rd.d.n;
    double *y = malloc(4 * n * sizeof *y), *dy = malloc(4 * n * sizeof *dy);
    double *y2 = malloc(4 * n * sizeof *y2);
    CHECK(y && dy && y2);
    CHECK(pinn_predict(m, rd.d.t, n, y, dy) == 0);
    CHECK(pinn_predict(m, rd.d.t, n, y2, NULL) == 0);
    int same = memcmp(y, y2, 4 * n * sizeof *y) == 0;
    double ic_err = 0.0;
    for (int i = 0; i < 4; i++) ic_err = fmax(ic_err, fabs(y[(size_t)i * n] - rd.d.y0[i]));
    /* dy/dt against a central difference of the prediction */
    double tt[2] = {0.9995, 1.0005}, yy[8], dmid[4], tm = 1.0, ym[4];
    CHECK(pinn_predict(m, tt, 2, yy, NULL) == 0 && pinn_predict(m, &tm, 1, ym, dmid) == 0);
    double derr = 0.0;
    for (int i = 0; i < 4; i++)
        derr = fmax(derr, fabs((yy[2 * i + 1] - yy[2 * i]) / 1e-3 - dmid[i]));
    pinn_metrics mt;
    CHECK(pinn_evaluate(m, rd.d.t, rd.d.y, n, &mt) == 0);
    free(y);
    free(dy);
    free(y2);
    pinn_model_free(m);
    sim_result_free(&rd.r);
    CHECK(same);
    CHECK_MSG(ic_err < 1e-14, "IC error %g", ic_err);
    CHECK_MSG(derr < 1e-4, "dydt vs FD %g", derr);
    for (int i = 0; i < 4; i++) CHECK(mt.rmse[i] <= mt.max_abs[i] && mt.mae[i] <= mt.rmse[i]);
    CHECK(mt.max_abs[1] < 0.2);
}

TEST(pinn_metrics_by_hand)
{
    double y[8] = {1, 2, 0, 0, 1, 1, 5, -5}, r[8] = {1, 1, 0, 0, 0, 0, 5, -4};
    pinn_metrics m;
    pinn_metrics_compute(y, r, 2, &m);
    CHECK_NEAR(m.mae[0], 0.5, 1e-15);
    CHECK_NEAR(m.rmse[0], sqrt(0.5), 1e-15);
    CHECK_NEAR(m.max_abs[0], 1.0, 0);
    CHECK_NEAR(m.rel_l2[0], 1.0 / sqrt(2.0), 1e-15);
    CHECK(m.rel_l2[1] == 0.0 && m.max_abs[1] == 0.0);
    CHECK(isinf(m.rel_l2[2]));
    CHECK_NEAR(m.rel_l2[3], 1.0 / sqrt(41.0), 1e-15);
}

TEST(pinn_presets_and_validation)
{
    pinn_config c;
    for (int i = 0; pinn_preset_names[i]; i++) {
        CHECK(pinn_config_preset(pinn_preset_names[i], &c) == 0);
        CHECK(pinn_config_validate(&c, NULL, 0) == NULL);
    }
    CHECK(pinn_config_preset("nope", &c) == -1);
    pinn_config_default(&c);
    CHECK(c.hidden_layers == 4 && c.width == 256 && c.pretrain_epochs == 5000 &&
          c.physics_epochs == 5000 && c.lr == 1e-3 && c.physics_lr == 1e-4 && !c.hard_ic &&
          c.n_collocation == 2000 && c.windows == 1);
    char why[96];
    c.width = 0;
    CHECK(strcmp(pinn_config_validate(&c, why, sizeof why), "width") == 0 &&
          !strcmp(why, "must be an integer from 1 to 4096"));
    pinn_config_default(&c);
    c.lambda_physics = NAN;
    CHECK(strcmp(pinn_config_validate(&c, why, sizeof why), "lambda_physics") == 0);
    pinn_config_default(&c);
    c.windows = 65;
    CHECK(strcmp(pinn_config_validate(&c, why, sizeof why), "windows") == 0);
    /* bad data is refused with a message */
    ref_data rd;
    CHECK(ref_make(&rd) == 0);
    tiny_config(&c);
    rd.d.t1 = rd.d.t0;
    pinn_model *m = NULL;
    char err[200];
    pinn_status st = pinn_train(&rd.d, &c, NULL, NULL, 0, &m, NULL, err, sizeof err);
    sim_result_free(&rd.r);
    CHECK(st == PINN_EINVAL && m == NULL && strstr(err, "t1"));
    CHECK(strcmp(pinn_status_name(PINN_EBADRESUME), "bad_resume") == 0);
    CHECK(strcmp(pinn_phase_name(PINN_LBFGS), "lbfgs") == 0);
}
