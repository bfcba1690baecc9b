/*
** pinn.c: PINN training phases and checkpoints (see pinn.h; the
** configuration is in pinn_config.c, the normalisation in pinn_norm.c, the
** losses in pinn_loss.c, models and prediction in pinn_model.c).
**
** Layout of the code:
**   3. windows: normalisation and anchors from the reference data
**   4. training state, checkpoint encoding, the phase loops; the model
**
*/
#include "pinn.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "adamw.h"
#include "bytebuf.h"
#include "lbfgs.h"
#include "model_io.h"
#include "msg.h"

#define D PENDULUM_DIM

/* ================================================================ 3. windows */

/* One window's share of the reference data, its anchor and normalisation. */
typedef struct pinn_win {
    size_t k0, nd; /* first data index, samples (shares edges) */
    double t_start, t_end;
    pinn_norm norm; /* anchor and z-scores */
    double sc[D];
    double *t, *y; /* owned copies: nd times, 4 x nd states */
} pinn_win;

static void pinn_win_free(pinn_win *w)
{
    free(w->t);
    free(w->y);
    memset(w, 0, sizeof *w);
}

/* Window w of W: data indices [e_w, e_{w+1}] with e_w = round(w (n - 1) / W);
** window 0 is anchored at (t0, y0), the others at the reference state at
** their left edge. */
static int pinn_win_setup(const pinn_data *d, const pinn_config *c, int w, pinn_win *out)
{
    memset(out, 0, sizeof *out);
    size_t n = d->n, W = (size_t)c->windows;
    size_t e0 = ((size_t)w * (n - 1) + W / 2) / W, e1 = ((size_t)(w + 1) * (n - 1) + W / 2) / W;
    out->k0 = e0;
    out->nd = e1 - e0 + 1;
    out->t_start = w == 0 ? d->t0 : d->t[e0];
    out->t_end = (size_t)w + 1 == W ? d->t1 : d->t[e1];
    out->norm.t0 = w == 0 ? d->t0 : d->t[e0];
    for (int i = 0; i < D; i++) out->norm.y0[i] = w == 0 ? d->y0[i] : d->y[(size_t)i * n + e0];
    out->t = malloc(out->nd * sizeof(double));
    out->y = malloc(D * out->nd * sizeof(double));
    if (!out->t || !out->y) {
        pinn_win_free(out);
        return -1;
    }
    memcpy(out->t, d->t + e0, out->nd * sizeof(double));
    for (int i = 0; i < D; i++)
        memcpy(out->y + (size_t)i * out->nd, d->y + (size_t)i * n + e0, out->nd * sizeof(double));
    pinn_norm_fit(&out->norm, out->t, out->y, out->nd);
    /* residual scaling: RMS of f over the reference states */
    for (int i = 0; i < D; i++) out->sc[i] = 0.0;
    if (c->residual_scaling) {
        double acc[D] = {0, 0, 0, 0};
        for (size_t k = 0; k < out->nd; k++) {
            double y[D], f[D];
            for (int i = 0; i < D; i++) y[i] = out->y[(size_t)i * out->nd + k];
            pendulum_rhs(&d->params, out->t[k], y, f);
            for (int i = 0; i < D; i++) acc[i] += f[i] * f[i];
        }
        for (int i = 0; i < D; i++) {
            double r = sqrt(acc[i] / (double)out->nd);
            out->sc[i] = r > 1e-12 ? r : 0.0;
        }
    }
    return 0;
}

/* ================================================================ 4. training */

typedef struct pinn_trainer {
    const pinn_data *data;
    pinn_config cfg;
    const pinn_hooks *hooks;
    int n_freq;
    double freq[PINN_MAX_FREQ];
    int n_layers;
    int sizes[MLP_MAX_LAYERS + 1];
    size_t n_params;
    /* state (everything here is in the checkpoint) */
    int window, phase;
    long epoch;
    mlp_rng rng;
    double lam_p; /* effective lambda_physics */
    mlp net;
    adamw opt;
    lbfgs *lb;     /* lbfgs phase only */
    double *lb_x;  /* its iterate */
    double *lb_tc; /* its fixed collocation */
    int lb_active;
    double *done; /* finished windows' parameters, W x n_params */
    pinn_losses last;
    double last_lr;
    /* per-window scratch */
    pinn_win win;
    pinn_batch batch;
    pinn_eval *ev;
    double *tc;
    double *grad;
    /* this call */
    pinn_report *rep;
    char *err;
    size_t err_size;
} pinn_trainer;

static void pinn_err(pinn_trainer *t, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void pinn_err(pinn_trainer *t, const char *fmt, ...)
{
    if (!t->err || t->err_size == 0) return;
    va_list ap;
    va_start(ap, fmt);
    msg_vformat(t->err, t->err_size, fmt, ap);
    va_end(ap);
}

static double pinn_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void pinn_progress_fill(const pinn_trainer *t, pinn_progress *p)
{
    memset(p, 0, sizeof *p);
    p->phase = (pinn_phase)(t->phase < PINN_N_PHASES ? t->phase : PINN_LBFGS);
    p->window = t->window;
    p->n_windows = t->cfg.windows;
    p->epoch = t->epoch;
    p->epochs_total = pinn_config_phase_epochs(&t->cfg, p->phase);
    p->loss = t->last.total;
    p->loss_data = t->last.data;
    p->loss_physics = t->last.physics;
    p->loss_ic = t->last.ic;
    p->lambda_physics = t->lam_p;
    p->lr = t->last_lr;
}

/* ---- checkpoint: "PNDCKPT1" | u32 version | hashes | state | u32 CRC-32 */

#define PINN_CKPT_MAGIC   "PNDCKPT1"
#define PINN_CKPT_VERSION 1u

static unsigned char *pinn_ckpt_encode(const pinn_trainer *t, size_t *len)
{
    bytebuf b;
    bytebuf_init(&b);
    bytebuf_put(&b, PINN_CKPT_MAGIC, 8);
    bytebuf_u32(&b, PINN_CKPT_VERSION);
    bytebuf_u64(&b, pinn_config_hash(&t->cfg));
    bytebuf_u64(&b, pinn_data_hash(t->data));
    bytebuf_u32(&b, (uint32_t)t->window);
    bytebuf_u32(&b, (uint32_t)t->phase);
    bytebuf_i64(&b, t->epoch);
    for (int i = 0; i < 4; i++) bytebuf_u64(&b, t->rng.s[i]);
    bytebuf_f64(&b, t->lam_p);
    double last[5] = {t->last.total, t->last.data, t->last.physics, t->last.ic, t->last_lr};
    bytebuf_f64s(&b, last, 5);
    bytebuf_u64(&b, t->n_params);
    bytebuf_f64s(&b, t->done, (size_t)t->window * t->n_params);
    bytebuf_f64s(&b, t->lb_active ? t->lb_x : t->net.params, t->n_params);
    bytebuf_i64(&b, t->opt.step);
    bytebuf_f64s(&b, t->opt.m, t->n_params);
    bytebuf_f64s(&b, t->opt.v, t->n_params);
    bytebuf_u32(&b, (uint32_t)t->lb_active);
    if (t->lb_active) {
        bytebuf_u64(&b, (uint64_t)t->cfg.n_collocation);
        bytebuf_f64s(&b, t->lb_tc, (size_t)t->cfg.n_collocation);
        lbfgs_save(t->lb, &b);
    }
    uint32_t crc = b.oom ? 0 : model_crc32(0, b.p, b.len);
    bytebuf_u32(&b, crc);
    return bytebuf_take(&b, len);
}

static int pinn_lbfgs_make(pinn_trainer *t)
{
    lbfgs_options o;
    lbfgs_options_default(&o);
    o.m = t->cfg.lbfgs_history;
    t->lb = lbfgs_new(t->n_params, &o);
    t->lb_x = malloc(t->n_params * sizeof(double));
    t->lb_tc = malloc((size_t)t->cfg.n_collocation * sizeof(double));
    return t->lb && t->lb_x && t->lb_tc ? 0 : -1;
}

static void pinn_lbfgs_drop(pinn_trainer *t)
{
    lbfgs_free(t->lb);
    free(t->lb_x);
    free(t->lb_tc);
    t->lb = NULL;
    t->lb_x = t->lb_tc = NULL;
    t->lb_active = 0;
}

/* Restore the state from a checkpoint; the trainer already holds the net
** shape, an optimiser and the done array. */
static pinn_status pinn_ckpt_decode(pinn_trainer *t, const unsigned char *p, size_t len)
{
    if (len < 8 + 4 + 16 + 4 || memcmp(p, PINN_CKPT_MAGIC, 8) != 0) {
        pinn_err(t, "resume buffer is not a pendulumd training checkpoint");
        return PINN_EBADRESUME;
    }
    uint32_t want = model_crc32(0, p, len - 4);
    uint32_t got = (uint32_t)p[len - 4] | (uint32_t)p[len - 3] << 8 | (uint32_t)p[len - 2] << 16 |
                   (uint32_t)p[len - 1] << 24;
    if (want != got) {
        pinn_err(t, "checkpoint is corrupted (checksum mismatch)");
        return PINN_EBADRESUME;
    }
    bytebuf_reader r;
    bytebuf_reader_init(&r, p + 8, len - 8 - 4);
    if (bytebuf_get_u32(&r) != PINN_CKPT_VERSION) {
        pinn_err(t, "checkpoint version is not supported by this build");
        return PINN_EBADRESUME;
    }
    if (bytebuf_get_u64(&r) != pinn_config_hash(&t->cfg)) {
        pinn_err(t, "checkpoint was made with a different training configuration");
        return PINN_EBADRESUME;
    }
    if (bytebuf_get_u64(&r) != pinn_data_hash(t->data)) {
        pinn_err(t, "checkpoint was made with different reference data");
        return PINN_EBADRESUME;
    }
    uint32_t window = bytebuf_get_u32(&r), phase = bytebuf_get_u32(&r);
    int64_t epoch = bytebuf_get_i64(&r);
    /* phase == PINN_N_PHASES is a window whose phases have all run: a resume
    ** from it skips the phase loop and stores the window (pinn_train). */
    if (window >= (uint32_t)t->cfg.windows || phase > PINN_N_PHASES || epoch < 0 ||
        (phase < PINN_N_PHASES && epoch > pinn_config_phase_epochs(&t->cfg, (int)phase))) {
        pinn_err(t, "checkpoint position (window %u, phase %u, epoch %lld) is out of range", window,
                 phase, (long long)epoch);
        return PINN_EBADRESUME;
    }
    t->window = (int)window;
    t->phase = (int)phase;
    t->epoch = (long)epoch;
    for (int i = 0; i < 4; i++) t->rng.s[i] = bytebuf_get_u64(&r);
    t->lam_p = bytebuf_get_f64(&r);
    double last[5];
    bytebuf_get_f64s(&r, last, 5);
    t->last = (pinn_losses){last[0], last[1], last[2], last[3]};
    t->last_lr = last[4];
    if (bytebuf_get_u64(&r) != t->n_params) {
        pinn_err(t, "checkpoint network size does not match the configuration");
        return PINN_EBADRESUME;
    }
    bytebuf_get_f64s(&r, t->done, (size_t)t->window * t->n_params);
    bytebuf_get_f64s(&r, t->net.params, t->n_params);
    t->opt.step = (long)bytebuf_get_i64(&r);
    bytebuf_get_f64s(&r, t->opt.m, t->n_params);
    bytebuf_get_f64s(&r, t->opt.v, t->n_params);
    uint32_t active = bytebuf_get_u32(&r);
    if (active > 1 || (active && phase != PINN_LBFGS)) {
        pinn_err(t, "checkpoint optimiser state is inconsistent");
        return PINN_EBADRESUME;
    }
    if (active) {
        if (pinn_lbfgs_make(t) != 0) return PINN_ENOMEM;
        if (bytebuf_get_u64(&r) != (uint64_t)t->cfg.n_collocation ||
            bytebuf_get_f64s(&r, t->lb_tc, (size_t)t->cfg.n_collocation) != 0 ||
            lbfgs_load(t->lb, &r) != 0) {
            pinn_err(t, "checkpoint L-BFGS state is truncated or inconsistent");
            return PINN_EBADRESUME;
        }
        memcpy(t->lb_x, t->net.params, t->n_params * sizeof(double));
        t->lb_active = 1;
    }
    if (r.overrun || bytebuf_remaining(&r) != 0) {
        pinn_err(t, "checkpoint is truncated or has trailing bytes");
        return PINN_EBADRESUME;
    }
    return PINN_OK;
}

/* ---- hooks */

static pinn_status pinn_checkpoint(pinn_trainer *t)
{
    if (!t->hooks || !t->hooks->checkpoint) return PINN_OK;
    size_t len;
    unsigned char *buf = pinn_ckpt_encode(t, &len);
    if (!buf) {
        pinn_err(t, "out of memory while writing a checkpoint");
        return PINN_ENOMEM;
    }
    pinn_progress p;
    pinn_progress_fill(t, &p);
    int rc = t->hooks->checkpoint(buf, len, &p, t->hooks->checkpoint_ctx);
    free(buf);
    if (rc != 0) {
        pinn_err(t, "stopped by the checkpoint hook");
        return PINN_CANCELLED;
    }
    return PINN_OK;
}

static pinn_status pinn_progress_call(pinn_trainer *t)
{
    if (!t->hooks || !t->hooks->progress) return PINN_OK;
    pinn_progress p;
    pinn_progress_fill(t, &p);
    if (t->hooks->progress(&p, t->hooks->progress_ctx) != 0) {
        pinn_err(t, "stopped by the progress hook");
        return PINN_CANCELLED;
    }
    return PINN_OK;
}

/* Start of every epoch: the cancel flag (with a last checkpoint). */
static pinn_status pinn_check_cancel(pinn_trainer *t)
{
    if (!t->hooks || !t->hooks->cancel || atomic_load(t->hooks->cancel) == 0) return PINN_OK;
    pinn_status s = pinn_checkpoint(t);
    if (s != PINN_OK) return s;
    pinn_err(t, "cancelled");
    return PINN_CANCELLED;
}

/* After every epoch: the periodic hooks. */
static pinn_status pinn_after_epoch(pinn_trainer *t, long total)
{
    pinn_status s = PINN_OK;
    long e = t->epoch;
    if ((t->cfg.progress_every > 0 && e % t->cfg.progress_every == 0) || e == total)
        s = pinn_progress_call(t);
    if (s == PINN_OK && t->cfg.checkpoint_every > 0 && e % t->cfg.checkpoint_every == 0)
        s = pinn_checkpoint(t);
    return s;
}

/* ---- one window's problem */

static pinn_status pinn_window_begin(pinn_trainer *t)
{
    pinn_win_free(&t->win);
    pinn_eval_free(t->ev);
    t->ev = NULL;
    if (pinn_win_setup(t->data, &t->cfg, t->window, &t->win) != 0) return PINN_ENOMEM;
    pinn_batch *b = &t->batch;
    memset(b, 0, sizeof *b);
    b->params = &t->data->params;
    b->norm = t->win.norm;
    memcpy(b->r_scale, t->win.sc, sizeof b->r_scale);
    b->hard_ic = t->cfg.hard_ic;
    b->n_freq = t->n_freq;
    b->freq = t->freq;
    b->n_data = t->win.nd;
    b->t_data = t->win.t;
    b->y_data = t->win.y;
    b->lambda_data = t->cfg.lambda_data;
    b->lambda_physics = t->cfg.lambda_physics;
    b->lambda_ic = t->cfg.lambda_ic;
    t->ev = pinn_eval_new(&t->net, b, (size_t)t->cfg.n_collocation);
    return t->ev ? PINN_OK : PINN_ENOMEM;
}

/* Stratified-random collocation: one uniform time per equal bin. */
static void pinn_sample_colloc(pinn_trainer *t, double *tc)
{
    size_t n = (size_t)t->cfg.n_collocation;
    double a = t->win.t_start, h = (t->win.t_end - t->win.t_start) / (double)n;
    for (size_t k = 0; k < n; k++) tc[k] = a + ((double)k + mlp_rng_uniform(&t->rng)) * h;
}

static int pinn_use_ic(const pinn_trainer *t) { return !t->cfg.hard_ic && t->cfg.lambda_ic > 0; }

static double pinn_norm2(const double *v, size_t n)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++) s += v[i] * v[i];
    return sqrt(s);
}

/* One AdamW epoch of the pretrain or physics phase. */
static pinn_status pinn_adam_epoch(pinn_trainer *t, long total)
{
    const pinn_config *c = &t->cfg;
    int physics = t->phase == PINN_PHYSICS;
    double base = physics ? c->physics_lr : c->lr;
    double lr =
        c->lr_decay == 1.0 ? base : base * pow(c->lr_decay, (double)t->epoch / (double)total);
    double ld = physics ? c->lambda_data : 1.0, li = physics && pinn_use_ic(t) ? c->lambda_ic : 0.0;
    size_t nc = physics && c->lambda_physics > 0 ? (size_t)c->n_collocation : 0;
    if (nc) pinn_sample_colloc(t, t->tc);
    pinn_losses L;
    pinn_eval_forward(t->ev, &t->net, t->tc, nc, ld > 0, li > 0, &L);
    if (physics && c->grad_balance && nc && ld > 0 && t->epoch % 10 == 0) {
        /* lambda_physics such that its gradient matches the data term's norm */
        pinn_weights only_data = {ld, 0.0, 0.0}, only_physics = {0.0, 1.0, 0.0};
        pinn_eval_backward(t->ev, &t->net, &only_data, t->grad);
        double gd = pinn_norm2(t->grad, t->n_params);
        pinn_eval_backward(t->ev, &t->net, &only_physics, t->grad);
        double gp = pinn_norm2(t->grad, t->n_params);
        if (gp > 0 && isfinite(gd / gp)) t->lam_p = 0.9 * t->lam_p + 0.1 * (gd / gp);
    }
    pinn_weights lam = {ld, nc ? t->lam_p : 0.0, li};
    pinn_eval_backward(t->ev, &t->net, &lam, t->grad);
    L.total = pinn_losses_total(&L, &lam);
    t->last = L;
    t->last_lr = lr;
    if (!isfinite(L.total)) {
        pinn_err(t, "loss became non-finite in the %s phase at epoch %ld (window %d)",
                 pinn_phase_name((pinn_phase)t->phase), t->epoch, t->window);
        return PINN_EDIVERGED;
    }
    adamw_params ap = {lr, c->beta1, c->beta2, c->adam_eps, c->weight_decay};
    adamw_step(&t->opt, &ap, t->net.params, t->grad);
    return PINN_OK;
}

/* L-BFGS objective: the total with the phase's fixed collocation. */
static int pinn_lbfgs_fn(const double *x, double *f, double *g, void *ctx)
{
    pinn_trainer *t = ctx;
    const pinn_config *c = &t->cfg;
    memcpy(t->net.params, x, t->n_params * sizeof(double));
    double ld = c->lambda_data, li = pinn_use_ic(t) ? c->lambda_ic : 0.0;
    size_t nc = c->lambda_physics > 0 ? (size_t)c->n_collocation : 0;
    pinn_weights lam = {ld, nc ? t->lam_p : 0.0, li};
    pinn_losses L;
    pinn_eval_forward(t->ev, &t->net, t->lb_tc, nc, ld > 0, li > 0, &L);
    pinn_eval_backward(t->ev, &t->net, &lam, g);
    L.total = pinn_losses_total(&L, &lam);
    t->last = L;
    *f = L.total;
    if (t->rep) t->rep->evaluations[PINN_LBFGS]++;
    return 0;
}

static pinn_status pinn_run_phase(pinn_trainer *t)
{
    long total = pinn_config_phase_epochs(&t->cfg, t->phase);
    double t_start = pinn_now();
    pinn_status s = PINN_OK;
    if (t->phase != PINN_LBFGS) {
        while (s == PINN_OK && t->epoch < total) {
            if ((s = pinn_check_cancel(t)) != PINN_OK) break;
            if ((s = pinn_adam_epoch(t, total)) != PINN_OK) break;
            t->epoch++;
            if (t->rep) {
                t->rep->epochs[t->phase]++;
                t->rep->evaluations[t->phase]++;
            }
            s = pinn_after_epoch(t, total);
        }
    } else if (total > 0) {
        int stop = 0;
        while (s == PINN_OK && t->epoch < total && !stop) {
            if ((s = pinn_check_cancel(t)) != PINN_OK) break;
            if (!t->lb_active) {
                if (!t->lb && pinn_lbfgs_make(t) != 0) return PINN_ENOMEM;
                pinn_sample_colloc(t, t->lb_tc);
                memcpy(t->lb_x, t->net.params, t->n_params * sizeof(double));
                lbfgs_status ls = lbfgs_begin(t->lb, t->lb_x, pinn_lbfgs_fn, t);
                if (ls != LBFGS_OK) {
                    pinn_err(t, "loss is non-finite at the start of the lbfgs phase (window %d)",
                             t->window);
                    return PINN_EDIVERGED;
                }
                t->lb_active = 1;
            }
            lbfgs_status ls = lbfgs_iterate(t->lb, t->lb_x, pinn_lbfgs_fn, t);
            memcpy(t->net.params, t->lb_x, t->n_params * sizeof(double));
            t->last.total = lbfgs_f(t->lb);
            t->last_lr = lbfgs_last_step(t->lb);
            if (ls == LBFGS_ABORTED) return PINN_CANCELLED;
            if (ls == LBFGS_OK) {
                t->epoch++;
                if (t->rep) t->rep->epochs[PINN_LBFGS]++;
            } else {
                /* Converged or stalled: the phase is over. Marking it complete
                ** keeps a checkpoint taken now from iterating again on resume. */
                stop = 1;
                t->epoch = total;
            }
            s = pinn_after_epoch(t, total);
        }
        if (s == PINN_OK) memcpy(t->net.params, t->lb_x, t->n_params * sizeof(double));
    }
    if (t->rep) t->rep->seconds[t->phase] += pinn_now() - t_start;
    return s;
}

static void pinn_trainer_free(pinn_trainer *t)
{
    mlp_free(&t->net);
    adamw_free(&t->opt);
    pinn_lbfgs_drop(t);
    free(t->done);
    pinn_win_free(&t->win);
    pinn_eval_free(t->ev);
    free(t->tc);
    free(t->grad);
}

static pinn_model *pinn_model_build(const pinn_trainer *t, int n_windows);

/* Validate and allocate everything a run needs; the state is fresh. */
static pinn_status pinn_trainer_setup(pinn_trainer *tr, const pinn_data *data,
                                      const pinn_config *cfg, const pinn_hooks *hooks)
{
    const char *why = NULL, *field = pinn_config_validate(cfg, &why);
    if (field) {
        pinn_err(tr, "config field %s %s", field, why);
        return PINN_EINVAL;
    }
    const char *bad = pinn_data_validate(data, cfg);
    if (bad) {
        pinn_err(tr, "reference data: %s", bad);
        return PINN_EINVAL;
    }
    tr->data = data;
    tr->cfg = *cfg;
    tr->hooks = hooks;
    tr->n_freq = pinn_config_features(cfg, &data->params, tr->freq);
    tr->n_layers = pinn_model_net_sizes(cfg->hidden_layers, cfg->width, tr->n_freq, tr->sizes);
    if (mlp_init(&tr->net, tr->n_layers, tr->sizes) != 0) return PINN_ENOMEM;
    tr->n_params = tr->net.n_params;
    if (adamw_init(&tr->opt, tr->n_params) != 0) return PINN_ENOMEM;
    tr->done = malloc((size_t)cfg->windows * tr->n_params * sizeof(double));
    tr->tc = malloc((size_t)cfg->n_collocation * sizeof(double));
    tr->grad = malloc(tr->n_params * sizeof(double));
    if (!tr->done || !tr->tc || !tr->grad) return PINN_ENOMEM;
    mlp_rng_seed(&tr->rng, cfg->seed);
    tr->lam_p = cfg->lambda_physics;
    return PINN_OK;
}

pinn_status pinn_train(const pinn_data *data, const pinn_config *cfg, const pinn_hooks *hooks,
                       const unsigned char *resume, size_t resume_len, pinn_model **out,
                       pinn_report *report, char *err, size_t err_size)
{
    pinn_trainer tr;
    memset(&tr, 0, sizeof tr);
    *out = NULL;
    tr.err = err;
    tr.err_size = err_size;
    if (err && err_size) err[0] = '\0';
    if (report) memset(report, 0, sizeof *report);
    tr.rep = report;
    pinn_status s = pinn_trainer_setup(&tr, data, cfg, hooks);
    if (s != PINN_OK) goto done;
    int fresh = 1;
    if (resume) {
        if ((s = pinn_ckpt_decode(&tr, resume, resume_len)) != PINN_OK) goto done;
        fresh = 0;
    }
    for (; tr.window < cfg->windows; tr.window++) {
        if ((s = pinn_window_begin(&tr)) != PINN_OK) goto done;
        if (fresh) {
            mlp_init_glorot(&tr.net, &tr.rng);
            adamw_reset(&tr.opt);
            tr.lam_p = cfg->lambda_physics;
        }
        fresh = 1;
        for (; tr.phase < PINN_N_PHASES; tr.phase++, tr.epoch = 0) {
            if ((s = pinn_run_phase(&tr)) != PINN_OK) goto done;
            adamw_reset(&tr.opt);
            pinn_lbfgs_drop(&tr);
        }
        memcpy(tr.done + (size_t)tr.window * tr.n_params, tr.net.params,
               tr.n_params * sizeof(double));
        tr.phase = PINN_PRETRAIN;
    }
    tr.window = cfg->windows - 1;
    tr.phase = PINN_LBFGS;
    *out = pinn_model_build(&tr, cfg->windows);
    s = *out ? PINN_OK : PINN_ENOMEM;
done:
    if (s == PINN_ENOMEM && err && err_size && !err[0]) pinn_err(&tr, "out of memory");
    if (report) pinn_progress_fill(&tr, &report->last);
    pinn_trainer_free(&tr);
    return s;
}

pinn_status pinn_checkpoint_model(const pinn_data *data, const pinn_config *cfg,
                                  const unsigned char *state, size_t len, pinn_model **out,
                                  char *err, size_t err_size)
{
    pinn_trainer tr;
    memset(&tr, 0, sizeof tr);
    *out = NULL;
    tr.err = err;
    tr.err_size = err_size;
    if (err && err_size) err[0] = '\0';
    pinn_status s = pinn_trainer_setup(&tr, data, cfg, NULL);
    if (s == PINN_OK) s = pinn_ckpt_decode(&tr, state, len);
    if (s == PINN_OK) {
        memcpy(tr.done + (size_t)tr.window * tr.n_params, tr.net.params,
               tr.n_params * sizeof(double));
        *out = pinn_model_build(&tr, tr.window + 1);
        s = *out ? PINN_OK : PINN_ENOMEM;
    }
    if (s == PINN_ENOMEM && err && err_size && !err[0]) pinn_err(&tr, "out of memory");
    pinn_trainer_free(&tr);
    return s;
}

/* The model of windows 0..n_windows - 1 with the weights in done. */
static pinn_model *pinn_model_build(const pinn_trainer *t, int n_windows)
{
    pinn_model *m = pinn_model_new(&t->data->params, &t->cfg, t->n_freq, t->freq, n_windows);
    for (int w = 0; m && w < n_windows; w++) {
        pinn_win info;
        pinn_window *pw = &m->windows[w];
        if (pinn_win_setup(t->data, &t->cfg, w, &info) != 0) {
            pinn_model_free(m);
            return NULL;
        }
        pw->t_start = info.t_start;
        pw->t_end = info.t_end;
        pw->norm = info.norm;
        memcpy(pw->net.params, t->done + (size_t)w * t->n_params, t->n_params * sizeof(double));
        pinn_win_free(&info);
    }
    return m;
}
