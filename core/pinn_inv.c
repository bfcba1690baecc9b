/*
** pinn_inv.c: the PINN route of parameter identification (pinn_inv.h).
**
** One member (struct pinn_inv) owns a pinn_eval per window; its batch
** holds the window's samples between two zero-weight columns at the
** window's edges, whose outputs the continuity and IC terms read. A loss
** evaluation runs every window's forward (in window order), the coupling
** terms, then every window's backward with the coupling gradient added on
** the edge columns: the sums are always taken in the same order, so a
** member's arithmetic does not depend on which thread runs it.
*/
#include "pinn_inv.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "adamw.h"
#include "lbfgs.h"
#include "msg.h"
#include "pinn_loss.h"

#define D PENDULUM_DIM

/* ---- config */

void pinn_inv_config_default(pinn_inv_config *c)
{
    c->windows = 6;
    c->hidden_layers = 2;
    c->width = 32;
    c->time_features = 1;
    c->n_collocation = 64;
    c->pretrain_epochs = 1000;
    c->adam_epochs = 5000;
    c->lbfgs_iterations = 4000;
    c->lr = 3e-3;
    c->lr_decay = 0.1;
    c->lambda_physics = 10.0; /* docs/PINN.md: the bias of a penalty, halved; 100 is stiff */
    c->lambda_continuity = 1.0;
    c->lambda_ic = 1.0;
    c->lbfgs_history = 50;
    c->seeds = 3;
    c->seed = 1;
}

#define PINN_INV_F(field, kind, lo, hi, lo_open, what)                                             \
    {                                                                                              \
        "pinn", #field, kind, offsetof(pinn_inv_config, field), lo, hi, lo_open, 0, what           \
    }

static const pinn_config_field pinn_inv_table[] = {
    PINN_INV_F(windows, PINN_FIELD_INT, 1, PINN_MAX_WINDOWS, 0, "time windows, one network each"),
    PINN_INV_F(hidden_layers, PINN_FIELD_INT, 1, 8, 0, "hidden tanh layers per window"),
    PINN_INV_F(width, PINN_FIELD_INT, 1, 512, 0, "units per hidden layer"),
    PINN_INV_F(time_features, PINN_FIELD_INT, 0, PINN_MAX_FREQ / 2.0, 0,
               "sin/cos harmonics of each normal mode of the start values"),
    PINN_INV_F(n_collocation, PINN_FIELD_INT, 1, 10000, 0, "collocation points per window"),
    PINN_INV_F(pretrain_epochs, PINN_FIELD_LONG, 0, 1000000, 0,
               "AdamW epochs on the data (parameters frozen)"),
    PINN_INV_F(adam_epochs, PINN_FIELD_LONG, 0, 1000000, 0, "AdamW epochs on the total"),
    PINN_INV_F(lbfgs_iterations, PINN_FIELD_LONG, 0, 1000000, 0, "L-BFGS iterations on the total"),
    PINN_INV_F(lr, PINN_FIELD_REAL, 0, 1, 1, "AdamW learning rate"),
    PINN_INV_F(lr_decay, PINN_FIELD_REAL, 0, 1, 1, "final / initial AdamW learning rate"),
    PINN_INV_F(lambda_physics, PINN_FIELD_REAL, 0, 1e12, 1, "weight of the physics loss"),
    PINN_INV_F(lambda_continuity, PINN_FIELD_REAL, 0, 1e12, 0,
               "weight of the state jumps between windows"),
    PINN_INV_F(lambda_ic, PINN_FIELD_REAL, 0, 1e12, 0, "weight of the fixed start-state values"),
    PINN_INV_F(lbfgs_history, PINN_FIELD_INT, 1, 1000, 0, "L-BFGS memory"),
    PINN_INV_F(seeds, PINN_FIELD_INT, 1, PINN_INV_MAX_SEEDS, 0,
               "ensemble members (different initialisations)"),
    PINN_INV_F(seed, PINN_FIELD_U64, 0, 9007199254740991.0, 0, "seed of the first member"),
};
#undef PINN_INV_F

#define PINN_INV_N_FIELDS (sizeof pinn_inv_table / sizeof pinn_inv_table[0])

const pinn_config_field *pinn_inv_fields(size_t *n)
{
    *n = PINN_INV_N_FIELDS;
    return pinn_inv_table;
}

double pinn_inv_field_get(const pinn_inv_config *c, const pinn_config_field *f)
{
    return pinn_field_get_at(c, f);
}

void pinn_inv_field_set(pinn_inv_config *c, const pinn_config_field *f, double v)
{
    pinn_field_set_at(c, f, v);
}

const char *pinn_inv_config_validate(const pinn_inv_config *c, char *why, size_t size)
{
    for (size_t i = 0; i < PINN_INV_N_FIELDS; i++) {
        const pinn_config_field *f = &pinn_inv_table[i];
        if (pinn_config_field_ok(f, pinn_inv_field_get(c, f))) continue;
        if (why) pinn_config_field_rule(f, why, size);
        return f->name;
    }
    return NULL;
}

/* ---- one member */

typedef struct pinn_inv_window {
    double t_start, t_end;
    size_t nd;         /* data columns: the edge at t_start, the samples, the edge at t_end */
    double *t, *y, *w; /* nd times; 4 x nd values (NaN: none) and weights */
    double *tc;        /* n_collocation times */
    pinn_batch b;
    pinn_eval *ev;
    double ya[D], yb[D]; /* yhat at the two edges after a forward */
} pinn_inv_window;

struct pinn_inv {
    const fit_problem *pb;
    pinn_inv_config cfg;
    int n_windows, n_pq;  /* windows; free parameters (in the vector) */
    int pq[10], plog[10]; /* their indices; 1: stored as a logarithm */
    int y0_free[D];
    pinn_norm norm; /* the z-scores shared by every window (t fields per window) */
    pendulum_params p;
    int n_freq;
    double freq[PINN_MAX_FREQ];
    mlp shape; /* the architecture (params of the joint vector are viewed into it) */
    pinn_inv_window *win;
    size_t np, n; /* weights per window; joint vector length */
    double *x, *gdata;
    double kappa;
    size_t n_obs[D];
    double terms[4];
    mlp_rng rng;
};

void pinn_inv_free(pinn_inv *v)
{
    if (!v) return;
    for (int k = 0; v->win && k < v->n_windows; k++) {
        pinn_inv_window *w = &v->win[k];
        pinn_eval_free(w->ev);
        free(w->t);
        free(w->y);
        free(w->w);
        free(w->tc);
    }
    free(v->win);
    mlp_free(&v->shape);
    free(v->x);
    free(v->gdata);
    free(v);
}

size_t pinn_inv_size(const pinn_inv *v) { return v->n; }
double *pinn_inv_vector(pinn_inv *v) { return v->x; }

/* Mean and population std of the finite values of a[0..n) into *mu, *sd;
** returns how many there were. */
static size_t pinn_inv_stats(const double *a, size_t n, double *mu, double *sd)
{
    size_t cnt = 0;
    double s = 0.0, s2 = 0.0;
    for (size_t k = 0; k < n; k++)
        if (isfinite(a[k])) {
            s += a[k];
            cnt++;
        }
    *mu = cnt ? s / (double)cnt : 0.0;
    for (size_t k = 0; k < n; k++)
        if (isfinite(a[k])) s2 += (a[k] - *mu) * (a[k] - *mu);
    *sd = cnt ? sqrt(s2 / (double)cnt) : 0.0;
    return cnt;
}

/* The std of the finite differences of a position over consecutive
** samples (pairs across a gap longer than 3 median spacings skipped): the
** scale of the velocity that nobody measured. 0 when there are none. */
static double pinn_inv_fd_scale(const fit_run *run, const double *a)
{
    size_t n = run->n, m = 0;
    double *d = malloc((n ? n : 1) * sizeof *d), mu, sd;
    if (!d) return 0.0;
    double span = run->t[n - 1] - run->t[0], h = 3.0 * span / (double)(n > 1 ? n - 1 : 1);
    for (size_t k = 0; k + 1 < n; k++) {
        double dt = run->t[k + 1] - run->t[k];
        if (isfinite(a[k]) && isfinite(a[k + 1]) && dt <= h) d[m++] = (a[k + 1] - a[k]) / dt;
    }
    pinn_inv_stats(d, m, &mu, &sd);
    free(d);
    return sd;
}

/* The shared z-scores: observed components from their samples, an
** unobserved velocity from its position's finite differences (mean 0). */
static void pinn_inv_norm(pinn_inv *v, const fit_run *run)
{
    for (int c = 0; c < D; c++) {
        double mu = 0.0, sd = 0.0;
        if (run->obs[c]) v->n_obs[c] = pinn_inv_stats(run->obs[c], run->n, &mu, &sd);
        if (v->n_obs[c] == 0 && c >= 2 && run->obs[c - 2]) {
            mu = 0.0;
            sd = pinn_inv_fd_scale(run, run->obs[c - 2]);
        }
        if (c < 2 && v->n_obs[c] == 0) mu = run->y0[c];
        v->norm.mu_y[c] = mu;
        v->norm.s_y[c] = sd > 1e-12 ? sd : 1.0;
    }
}

/* kappa and the per-component weight of a squared z-residual:
** kappa (s_c / sigma_c)^2 / N. An unknown sigma counts as s_c. */
static void pinn_inv_weights(const pinn_inv *v, double wc[D], double *kappa)
{
    size_t N = 0;
    double sig[D], k = HUGE_VAL;
    int known = 1;
    for (int c = 0; c < D; c++)
        if (v->n_obs[c] && !(v->pb->sigma[c] > 0)) known = 0;
    for (int c = 0; c < D; c++) {
        N += v->n_obs[c];
        sig[c] = known && v->pb->sigma[c] > 0 ? v->pb->sigma[c] : v->norm.s_y[c];
        if (v->n_obs[c]) k = fmin(k, (sig[c] / v->norm.s_y[c]) * (sig[c] / v->norm.s_y[c]));
    }
    *kappa = isfinite(k) ? k : 1.0;
    for (int c = 0; c < D; c++) {
        double r = v->norm.s_y[c] / sig[c];
        wc[c] = N ? *kappa * r * r / (double)N : 0.0;
    }
}

/* Window k's columns: its edges and the samples in [t_start, t_end) (the
** last window's end included). */
static int pinn_inv_window_data(pinn_inv *v, int k, const double wc[D])
{
    const fit_run *run = &v->pb->runs[0];
    pinn_inv_window *w = &v->win[k];
    int last = k == v->n_windows - 1;
    size_t lo = 0, hi = 0;
    while (lo < run->n && run->t[lo] < w->t_start) lo++;
    hi = lo;
    while (hi < run->n && (run->t[hi] < w->t_end || (last && run->t[hi] <= w->t_end))) hi++;
    w->nd = hi - lo + 2;
    w->t = malloc(w->nd * sizeof(double));
    w->y = malloc(D * w->nd * sizeof(double));
    w->w = calloc(D * w->nd, sizeof(double));
    if (!w->t || !w->y || !w->w) return -1;
    w->t[0] = w->t_start;
    w->t[w->nd - 1] = w->t_end;
    for (size_t i = lo; i < hi; i++) w->t[i - lo + 1] = run->t[i];
    for (int c = 0; c < D; c++)
        for (size_t j = 0; j < w->nd; j++) {
            size_t i = lo + j - 1;
            double o = (j == 0 || j == w->nd - 1 || !run->obs[c]) ? NAN : run->obs[c][i];
            w->y[(size_t)c * w->nd + j] = o;
            w->w[(size_t)c * w->nd + j] = isfinite(o) ? wc[c] : 0.0;
        }
    return 0;
}

/* Collocation times of window w: stratified, at u in [0, 1) of each of
** the n strata (u = 0.5: the midpoints). */
static void pinn_inv_colloc(pinn_inv_window *w, int n, mlp_rng *rng)
{
    double h = (w->t_end - w->t_start) / n;
    for (int i = 0; i < n; i++)
        w->tc[i] = w->t_start + h * (i + (rng ? mlp_rng_uniform(rng) : 0.5));
}

/* Window k's span, data, norm, batch and evaluator. */
static int pinn_inv_window_init(pinn_inv *v, int k, const double wc[D])
{
    const fit_run *run = &v->pb->runs[0];
    pinn_inv_window *w = &v->win[k];
    double t0 = run->t0, t1 = run->t[run->n - 1], h = (t1 - t0) / v->n_windows;
    w->t_start = t0 + h * k;
    w->t_end = k == v->n_windows - 1 ? t1 : t0 + h * (k + 1);
    if (pinn_inv_window_data(v, k, wc) != 0) return -1;
    w->tc = malloc((size_t)v->cfg.n_collocation * sizeof(double));
    if (!w->tc) return -1;
    pinn_inv_colloc(w, v->cfg.n_collocation, NULL);
    pinn_batch *b = &w->b;
    memset(b, 0, sizeof *b);
    b->params = &v->p;
    b->norm = v->norm;
    b->norm.t0 = w->t_start;
    b->norm.mu_t = 0.5 * (w->t_start + w->t_end);
    b->norm.s_t = (w->t_end - w->t_start) / sqrt(12.0);
    memcpy(b->norm.y0, run->y0, sizeof b->norm.y0);
    b->n_freq = v->n_freq;
    b->freq = v->freq;
    b->n_data = w->nd;
    b->t_data = w->t;
    b->y_data = w->y;
    b->w_data = w->w;
    b->lambda_data = 1.0;
    b->lambda_physics = v->cfg.lambda_physics;
    w->ev = pinn_eval_new(&v->shape, b, (size_t)v->cfg.n_collocation);
    return w->ev ? 0 : -1;
}

/* The free parameters of *pb, and the start of the joint vector's tail. */
static void pinn_inv_params(pinn_inv *v)
{
    const fit_problem *pb = v->pb;
    v->p = pb->params;
    for (int j = 0; j < 10; j++) {
        if (!pb->param_free[j]) continue;
        double p0 = *pendulum_param_ref(&v->p, j);
        v->pq[v->n_pq] = j;
        v->plog[v->n_pq] = j != 8 && p0 > 0; /* F0 may be negative */
        v->n_pq++;
    }
    for (int c = 0; c < D; c++) v->y0_free[c] = pb->runs[0].y0_free[c];
}

/* The joint vector: Glorot weights per window (window order), then the
** parameters' start values. */
static void pinn_inv_init_vector(pinn_inv *v)
{
    mlp tmp = v->shape;
    for (int k = 0; k < v->n_windows; k++) {
        tmp.params = v->x + (size_t)k * v->np;
        mlp_init_glorot(&tmp, &v->rng);
    }
    double *q = v->x + (size_t)v->n_windows * v->np;
    for (int i = 0; i < v->n_pq; i++) {
        double p0 = *pendulum_param_ref(&v->p, v->pq[i]);
        q[i] = v->plog[i] ? log(p0) : p0;
    }
}

/* The checks of a problem this route can fit; NULL or the reason. */
static const char *pinn_inv_check(const fit_problem *pb)
{
    if (pb->n_runs != 1) return "dataset_ids: the pinn method fits one run";
    const fit_run *r = &pb->runs[0];
    if (r->n < 2 || !(r->t[r->n - 1] > r->t0)) return "dataset: needs two samples after t0";
    return NULL;
}

pinn_inv *pinn_inv_new(const fit_problem *pb, const pinn_inv_config *cfg, int s, char *err,
                       size_t err_size)
{
    const char *why = pinn_inv_check(pb);
    if (why) {
        msg_format(err, err_size, "%s", why);
        return NULL;
    }
    pinn_inv *v = calloc(1, sizeof *v);
    if (!v) return NULL;
    v->pb = pb;
    v->cfg = *cfg;
    v->n_windows = cfg->windows;
    mlp_rng_seed(&v->rng, cfg->seed + (uint64_t)s);
    pinn_inv_params(v);
    pinn_inv_norm(v, &pb->runs[0]);
    pinn_config fc;
    pinn_config_default(&fc);
    fc.time_features = cfg->time_features;
    v->n_freq = pinn_config_features(&fc, &v->p, v->freq);
    int sizes[MLP_MAX_LAYERS + 1];
    int nl = pinn_model_net_sizes(cfg->hidden_layers, cfg->width, v->n_freq, sizes);
    double wc[D];
    pinn_inv_weights(v, wc, &v->kappa);
    v->win = calloc((size_t)v->n_windows, sizeof *v->win);
    int ok = v->win && mlp_init(&v->shape, nl, sizes) == 0;
    size_t max_nd = 0;
    for (int k = 0; ok && k < v->n_windows; k++) {
        ok = pinn_inv_window_init(v, k, wc) == 0;
        if (ok && v->win[k].nd > max_nd) max_nd = v->win[k].nd;
    }
    if (ok) {
        v->np = v->shape.n_params;
        v->n = v->np * (size_t)v->n_windows + (size_t)v->n_pq;
        v->x = malloc(v->n * sizeof(double));
        v->gdata = malloc(D * (max_nd + 2) * sizeof(double)); /* + 2: never 0 bytes */
        ok = v->x && v->gdata;
    }
    if (!ok) {
        msg_format(err, err_size, "out of memory");
        pinn_inv_free(v);
        return NULL;
    }
    pinn_inv_init_vector(v);
    return v;
}

/* v->p from the joint vector's tail. */
static void pinn_inv_set_params(pinn_inv *v, const double *x)
{
    const double *q = x + (size_t)v->n_windows * v->np;
    for (int i = 0; i < v->n_pq; i++)
        *pendulum_param_ref(&v->p, v->pq[i]) = v->plog[i] ? exp(q[i]) : q[i];
}

/* Every window's forward (window order); the edge values into ya, yb. */
static void pinn_inv_forward(pinn_inv *v, const double *x, double lp, double *data, double *phys)
{
    mlp view = v->shape;
    *data = *phys = 0.0;
    for (int k = 0; k < v->n_windows; k++) {
        pinn_inv_window *w = &v->win[k];
        pinn_losses L;
        view.params = (double *)x + (size_t)k * v->np;
        pinn_eval_forward(w->ev, &view, w->tc, (size_t)v->cfg.n_collocation, 1, 0, &L);
        size_t ld;
        const double *yh = pinn_eval_yhat(w->ev, &ld);
        for (int c = 0; c < D; c++) {
            w->ya[c] = yh[(size_t)c * ld];
            w->yb[c] = yh[(size_t)c * ld + w->nd - 1];
        }
        *data += L.data;
        *phys += lp > 0 ? L.physics / v->n_windows : 0.0;
    }
}

/* The continuity and IC terms from the edge values; their gradients on
** the edges into ga, gb (4 per window, zeroed here). */
static void pinn_inv_coupling(pinn_inv *v, double *cont, double *ic, double *ga, double *gb)
{
    const pinn_inv_config *c = &v->cfg;
    int W = v->n_windows, nfix = 0;
    memset(ga, 0, (size_t)W * D * sizeof(double));
    memset(gb, 0, (size_t)W * D * sizeof(double));
    *cont = *ic = 0.0;
    double wj = W > 1 ? 1.0 / (double)(D * (W - 1)) : 0.0;
    for (int k = 0; k + 1 < W; k++)
        for (int j = 0; j < D; j++) {
            double d = v->win[k].yb[j] - v->win[k + 1].ya[j];
            *cont += wj * d * d;
            gb[k * D + j] += 2.0 * c->lambda_continuity * wj * d;
            ga[(k + 1) * D + j] -= 2.0 * c->lambda_continuity * wj * d;
        }
    for (int j = 0; j < D; j++) nfix += !v->y0_free[j];
    for (int j = 0; j < D && nfix; j++) {
        if (v->y0_free[j]) continue;
        double r = v->win[0].ya[j] - pinn_norm_yhat(&v->norm, j, v->pb->runs[0].y0[j]);
        *ic += r * r / nfix;
        ga[j] += 2.0 * c->lambda_ic * r / nfix;
    }
}

/* Every window's backward with its edge gradients, and the parameter part. */
static void pinn_inv_backward(pinn_inv *v, const double *x, double lp, const double *ga,
                              const double *gb, double *g)
{
    mlp view = v->shape;
    pinn_weights wt = {1.0, lp / v->n_windows, 0.0};
    double gp[10] = {0}, gk[10];
    for (int k = 0; k < v->n_windows; k++) {
        pinn_inv_window *w = &v->win[k];
        memset(v->gdata, 0, D * w->nd * sizeof(double));
        for (int c = 0; c < D; c++) {
            v->gdata[(size_t)c * w->nd] = ga[k * D + c];
            v->gdata[(size_t)c * w->nd + w->nd - 1] += gb[k * D + c];
        }
        view.params = (double *)x + (size_t)k * v->np;
        pinn_eval_backward_ext(w->ev, &view, &wt, v->gdata, g + (size_t)k * v->np);
        if (lp > 0) {
            pinn_eval_physics_param_grad(w->ev, wt.physics, gk);
            for (int j = 0; j < 10; j++) gp[j] += gk[j];
        }
    }
    double *gq = g + (size_t)v->n_windows * v->np;
    for (int i = 0; i < v->n_pq; i++) {
        double p = *pendulum_param_ref(&v->p, v->pq[i]);
        gq[i] = gp[v->pq[i]] * (v->plog[i] ? p : 1.0);
    }
}

/* The loss with physics weight lp (0 in the warm-up). */
static int pinn_inv_loss_lp(pinn_inv *v, const double *x, double lp, double *total, double *g)
{
    double ga[PINN_MAX_WINDOWS * D], gb[PINN_MAX_WINDOWS * D];
    double *t = v->terms;
    pinn_inv_set_params(v, x);
    pinn_inv_forward(v, x, lp, &t[0], &t[1]);
    pinn_inv_coupling(v, &t[2], &t[3], ga, gb);
    *total = t[0] + lp * t[1] + v->cfg.lambda_continuity * t[2] + v->cfg.lambda_ic * t[3];
    if (!isfinite(*total)) return -1;
    if (g) pinn_inv_backward(v, x, lp, ga, gb, g);
    return 0;
}

int pinn_inv_loss(pinn_inv *v, const double *x, double *total, double terms[4], double *g)
{
    int rc = pinn_inv_loss_lp(v, x, v->cfg.lambda_physics, total, g);
    if (terms) memcpy(terms, v->terms, sizeof v->terms);
    return rc;
}

/* ---- training a member */

typedef struct pinn_inv_member {
    pinn_inv *v;
    adamw opt;
    lbfgs *lb;
    int phase; /* 0 warm-up, 1 AdamW, 2 L-BFGS, 3 done */
    long step; /* in the phase */
    long epochs, iterations;
    double loss;
    pinn_status status;
    double *g;
} pinn_inv_member;

/* The L-BFGS callback: the full loss on the midpoint collocation. */
static int pinn_inv_lbfgs_fn(const double *x, double *f, double *g, void *ctx)
{
    pinn_inv *v = ctx;
    return pinn_inv_loss_lp(v, x, v->cfg.lambda_physics, f, g) == 0 ? 0 : 1;
}

/* One AdamW epoch of phase 0 or 1 on freshly jittered collocation. */
static int pinn_inv_adam_epoch(pinn_inv_member *m)
{
    pinn_inv *v = m->v;
    const pinn_inv_config *c = &v->cfg;
    int warm = m->phase == 0;
    for (int k = 0; k < v->n_windows; k++) pinn_inv_colloc(&v->win[k], c->n_collocation, &v->rng);
    if (pinn_inv_loss_lp(v, v->x, warm ? 0.0 : c->lambda_physics, &m->loss, m->g) != 0) return -1;
    if (warm) memset(m->g + (size_t)v->n_windows * v->np, 0, (size_t)v->n_pq * sizeof(double));
    adamw_params ap;
    adamw_params_default(&ap);
    ap.weight_decay = 0.0;
    ap.lr = c->lr;
    if (!warm && c->adam_epochs > 1)
        ap.lr = c->lr * pow(c->lr_decay, (double)m->step / (double)(c->adam_epochs - 1));
    adamw_step(&m->opt, &ap, v->x, m->g);
    m->epochs++;
    return 0;
}

/* Into the next phase that has work; the L-BFGS one on the midpoints. */
static void pinn_inv_next_phase(pinn_inv_member *m)
{
    pinn_inv *v = m->v;
    const pinn_inv_config *c = &v->cfg;
    m->step = 0;
    m->phase++;
    if (m->phase == 1) adamw_reset(&m->opt);
    if (m->phase == 1 && c->adam_epochs == 0) m->phase++;
    if (m->phase == 2 && c->lbfgs_iterations == 0) m->phase++;
    if (m->phase != 2) return;
    for (int k = 0; k < v->n_windows; k++) pinn_inv_colloc(&v->win[k], c->n_collocation, NULL);
    lbfgs_status st = lbfgs_begin(m->lb, v->x, pinn_inv_lbfgs_fn, v);
    if (st != LBFGS_OK) m->status = PINN_EDIVERGED;
}

/* Up to n steps of the member (a task of a round). */
static void pinn_inv_advance(pinn_inv_member *m, long n)
{
    const pinn_inv_config *c = &m->v->cfg;
    for (long i = 0; i < n && m->phase < 3 && m->status == PINN_OK; i++) {
        long plan = m->phase == 0 ? c->pretrain_epochs : m->phase == 1 ? c->adam_epochs : 0;
        if (m->phase < 2 && m->step >= plan) {
            pinn_inv_next_phase(m);
            i--;
            continue;
        }
        if (m->phase < 2) {
            if (pinn_inv_adam_epoch(m) != 0) m->status = PINN_EDIVERGED;
            m->step++;
            continue;
        }
        lbfgs_status st = lbfgs_iterate(m->lb, m->v->x, pinn_inv_lbfgs_fn, m->v);
        m->iterations++;
        m->loss = lbfgs_f(m->lb);
        if (st == LBFGS_NONFINITE || st == LBFGS_ABORTED) m->status = PINN_EDIVERGED;
        if (st != LBFGS_OK || ++m->step >= c->lbfgs_iterations) m->phase = 3;
    }
}

/* ---- the ensemble */

typedef struct pinn_inv_run {
    pinn_inv_member mem[PINN_INV_MAX_SEEDS];
    int n;
    long chunk;
} pinn_inv_run;

static void pinn_inv_task(void *arg, int i)
{
    pinn_inv_run *r = arg;
    pinn_inv_advance(&r->mem[i], r->chunk);
}

static void pinn_inv_members_free(pinn_inv_run *r)
{
    for (int s = 0; s < r->n; s++) {
        pinn_inv_free(r->mem[s].v);
        adamw_free(&r->mem[s].opt);
        lbfgs_free(r->mem[s].lb);
        free(r->mem[s].g);
    }
}

static int pinn_inv_members_new(pinn_inv_run *r, const fit_problem *pb, const pinn_inv_config *c,
                                char *err, size_t err_size)
{
    lbfgs_options lo;
    lbfgs_options_default(&lo);
    lo.m = c->lbfgs_history;
    lo.tol_grad = 0.0;
    lo.tol_change = 1e-15;
    for (r->n = 0; r->n < c->seeds; r->n++) {
        pinn_inv_member *m = &r->mem[r->n];
        memset(m, 0, sizeof *m);
        m->v = pinn_inv_new(pb, c, r->n, err, err_size);
        if (!m->v) return -1;
        m->g = malloc(m->v->n * sizeof(double));
        m->lb = lbfgs_new(m->v->n, &lo);
        if (!m->g || !m->lb || adamw_init(&m->opt, m->v->n) != 0) {
            r->n++;
            msg_format(err, err_size, "out of memory");
            return -1;
        }
    }
    return 0;
}

/* Names of the free values, fit_result's order (parameters, then y0). */
static void pinn_inv_names(const pinn_inv *v, pinn_inv_result *r)
{
    int i = 0;
    for (int j = 0; j < v->n_pq; j++)
        msg_format(r->names[i++], FIT_NAME_MAX, "%s", pendulum_param_names[v->pq[j]]);
    for (int c = 0; c < D; c++)
        if (v->y0_free[c])
            msg_format(r->names[i++], FIT_NAME_MAX, "y0.%s", pendulum_state_names[c]);
}

/* Member s's values: its parameters and y(t0) of the free components. */
static void pinn_inv_member_values(pinn_inv *v, double *out)
{
    double total;
    pinn_inv_loss_lp(v, v->x, v->cfg.lambda_physics, &total, NULL);
    int i = 0;
    for (int j = 0; j < v->n_pq; j++) out[i++] = *pendulum_param_ref(&v->p, v->pq[j]);
    for (int c = 0; c < D; c++)
        if (v->y0_free[c]) out[i++] = pinn_norm_y(&v->norm, c, v->win[0].ya[c]);
}

/* The member's networks as a model on parameters *p. */
static pinn_model *pinn_inv_model(const pinn_inv *v, const pendulum_params *p)
{
    pinn_config fc;
    pinn_config_default(&fc);
    fc.hidden_layers = v->cfg.hidden_layers;
    fc.width = v->cfg.width;
    fc.hard_ic = 0;
    pinn_model *m = pinn_model_new(p, &fc, v->n_freq, v->freq, v->n_windows);
    if (!m) return NULL;
    for (int k = 0; k < v->n_windows; k++) {
        pinn_window *w = &m->windows[k];
        w->t_start = v->win[k].t_start;
        w->t_end = v->win[k].t_end;
        w->norm = v->win[k].b.norm;
        for (int c = 0; c < D; c++) /* the anchor: the model's own state at the edge */
            w->y0[c] = pinn_norm_y(&v->norm, c, v->win[k].ya[c]);
        memcpy(w->net.params, v->x + (size_t)k * v->np, v->np * sizeof(double));
    }
    return m;
}

/* RMS of the data residuals per component and the reduced chi-square of
** the model at the run's samples. */
static int pinn_inv_residuals(const fit_problem *pb, const pinn_model *m, pinn_inv_result *r)
{
    const fit_run *run = &pb->runs[0];
    double *y = malloc(D * run->n * sizeof(double)), chi2 = 0.0;
    if (!y || pinn_predict(m, run->t, run->n, y, NULL) != 0) {
        free(y);
        return -1;
    }
    size_t N = 0;
    for (int c = 0; c < D; c++) {
        double s = 0.0, sig = pb->sigma[c] > 0 ? pb->sigma[c] : 1.0;
        size_t cnt = 0;
        for (size_t k = 0; run->obs[c] && k < run->n; k++) {
            if (!isfinite(run->obs[c][k])) continue;
            double d = y[c * run->n + k] - run->obs[c][k];
            s += d * d;
            chi2 += (d / sig) * (d / sig);
            cnt++;
        }
        r->n_obs[c] = cnt;
        r->rms[c] = cnt ? sqrt(s / (double)cnt) : NAN;
        N += cnt;
    }
    r->chi2_reduced = N > (size_t)r->n ? chi2 / (double)(N - (size_t)r->n) : NAN;
    free(y);
    return 0;
}

/* Mean, spread, best member, model, bounds. */
static pinn_status pinn_inv_collect(const fit_problem *pb, pinn_inv_run *run, pinn_inv_result *r)
{
    int n = r->n, S = run->n;
    for (int s = 0; s < S; s++) {
        pinn_inv_member_values(run->mem[s].v, r->member + (size_t)s * n);
        r->member_loss[s] = run->mem[s].loss;
        if (run->mem[s].loss < run->mem[r->best].loss) r->best = s;
    }
    for (int i = 0; i < n; i++) {
        double mu = 0.0, ss = 0.0;
        for (int s = 0; s < S; s++) mu += r->member[s * n + i] / S;
        for (int s = 0; s < S; s++) ss += (r->member[s * n + i] - mu) * (r->member[s * n + i] - mu);
        r->value[i] = mu;
        r->spread[i] = S > 1 ? sqrt(ss / (S - 1)) : 0.0;
        if (!isfinite(mu)) return PINN_EDIVERGED;
    }
    pinn_inv *b = run->mem[r->best].v;
    r->params = pb->params;
    memcpy(r->y0, pb->runs[0].y0, sizeof r->y0);
    for (int j = 0; j < b->n_pq; j++) {
        int q = b->pq[j];
        *pendulum_param_ref(&r->params, q) = r->value[j];
        if (r->value[j] < pb->lower[q] || r->value[j] > pb->upper[q]) {
            msg_format(r->message, sizeof r->message,
                       "the estimate of %s (%g) left its bounds [%g, %g]: the fit diverged",
                       pendulum_param_names[q], r->value[j], pb->lower[q], pb->upper[q]);
            return PINN_EDIVERGED;
        }
    }
    for (int c = 0, i = b->n_pq; c < D; c++)
        if (b->y0_free[c]) r->y0[c] = r->value[i++];
    r->loss_data = b->terms[0];
    r->loss_physics = b->terms[1];
    r->loss_continuity = b->terms[2];
    r->loss_ic = b->terms[3];
    if (!(r->loss_physics <= PINN_INV_MAX_PHYSICS && r->loss_continuity <= PINN_INV_MAX_PHYSICS)) {
        msg_format(r->message, sizeof r->message,
                   "the PINN did not converge: physics loss %.3g, continuity loss %.3g (both "
                   "must be <= %g for the estimates to mean anything): the fit diverged",
                   r->loss_physics, r->loss_continuity, PINN_INV_MAX_PHYSICS);
        return PINN_EDIVERGED;
    }
    pinn_inv_set_params(b, b->x);
    r->model = pinn_inv_model(b, &b->p); /* the member's own parameters */
    if (!r->model || pinn_inv_residuals(pb, r->model, r) != 0) return PINN_ENOMEM;
    return PINN_OK;
}

void pinn_inv_result_free(pinn_inv_result *r)
{
    free(r->names);
    free(r->value);
    free(r->spread);
    free(r->member);
    free(r->member_loss);
    pinn_model_free(r->model);
    r->names = NULL;
    r->value = r->spread = r->member = r->member_loss = NULL;
    r->model = NULL;
}

/* The result's arrays for n values and S members. */
static int pinn_inv_result_alloc(pinn_inv_result *r, int n, int S)
{
    size_t nn = (size_t)(n ? n : 1);
    r->n = n;
    r->seeds = S;
    r->names = calloc(nn, sizeof *r->names);
    r->value = calloc(nn, sizeof(double));
    r->spread = calloc(nn, sizeof(double));
    r->member = calloc(nn * (size_t)S, sizeof(double));
    r->member_loss = calloc((size_t)S, sizeof(double));
    return r->names && r->value && r->spread && r->member && r->member_loss ? 0 : -1;
}

/* Rounds of `chunk` steps per member until every member is done. */
static pinn_status pinn_inv_rounds(pinn_inv_run *run, const pinn_inv_config *c,
                                   const pinn_inv_hooks *h)
{
    long total = (c->pretrain_epochs + c->adam_epochs + c->lbfgs_iterations) * run->n;
    run->chunk = 100;
    for (;;) {
        if (h && h->parallel)
            h->parallel(h->parallel_ctx, run->n, pinn_inv_task, run);
        else
            for (int s = 0; s < run->n; s++) pinn_inv_task(run, s);
        long done = 0;
        int finished = 1;
        double loss = 0.0;
        for (int s = 0; s < run->n; s++) {
            pinn_inv_member *m = &run->mem[s];
            if (m->status != PINN_OK) return m->status;
            finished &= m->phase == 3;
            done += m->phase == 3 ? c->pretrain_epochs + c->adam_epochs + c->lbfgs_iterations
                                  : m->epochs + m->iterations;
            loss += m->loss / run->n;
        }
        if (h && h->progress) h->progress(done, total, loss, h->progress_ctx);
        if (finished) return PINN_OK;
        if (h && h->cancel && atomic_load(h->cancel)) return PINN_CANCELLED;
    }
}

pinn_status pinn_inv_fit(const fit_problem *pb, const pinn_inv_config *cfg,
                         const pinn_inv_hooks *hooks, pinn_inv_result *r)
{
    memset(r, 0, sizeof *r);
    const char *bad = pinn_inv_config_validate(cfg, r->message, sizeof r->message);
    if (bad) {
        char why[200];
        msg_format(why, sizeof why, "%s", r->message);
        msg_format(r->message, sizeof r->message, "pinn.%s %s", bad, why);
        return r->status = PINN_EINVAL;
    }
    pinn_inv_run *run = calloc(1, sizeof *run);
    if (!run) return r->status = PINN_ENOMEM;
    pinn_status st = PINN_EINVAL;
    if (pinn_inv_members_new(run, pb, cfg, r->message, sizeof r->message) == 0 && run->n > 0) {
        pinn_inv *v = run->mem[0].v;
        int n = v->n_pq;
        for (int c = 0; c < D; c++) n += v->y0_free[c];
        st = pinn_inv_result_alloc(r, n, run->n) == 0 ? PINN_OK : PINN_ENOMEM;
        if (st == PINN_OK) pinn_inv_names(v, r);
        if (st == PINN_OK) st = pinn_inv_rounds(run, cfg, hooks);
        if (st == PINN_OK) st = pinn_inv_collect(pb, run, r);
        r->epochs = run->mem[0].epochs;
        r->iterations = run->mem[0].iterations;
    }
    if (st == PINN_EDIVERGED && !r->message[0])
        msg_format(r->message, sizeof r->message,
                   "the PINN loss became non-finite: the fit diverged (lower pinn.lr or "
                   "start closer)");
    if (st == PINN_CANCELLED) msg_format(r->message, sizeof r->message, "cancelled");
    pinn_inv_members_free(run);
    free(run);
    return r->status = st;
}
