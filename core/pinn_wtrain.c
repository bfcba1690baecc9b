/*
** pinn_wtrain.c: one window's training: its slice of the reference data,
** the AdamW epoch, the L-BFGS iteration, and pinn_wtrain_advance over
** them (see pinn_wtrain.h).
**
** Tuned for reproducibility first: every random draw comes from the
** window's own generator in a fixed order (Glorot weights, then one
** stratified collocation set per physics epoch and one for the L-BFGS
** phase), the scratch is allocated once per window, and the state between
** two epochs is exactly what a checkpoint holds, so that a resumed run
** repeats the same arithmetic as one that never stopped.
*/
#include "pinn_wtrain.h"

#include <assert.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define D PENDULUM_DIM

/* ---------------------------------------------------------------- slices */

/* The copies freed; *s empty. */
void pinn_slice_free(pinn_slice *s)
{
    free(s->t);
    free(s->y);
    memset(s, 0, sizeof *s);
}

/* r_scale: the RMS of f over the slice's states (0 where below 1e-12). */
static void pinn_slice_residual_scales(pinn_slice *s, const pendulum_params *p)
{
    double acc[D] = {0, 0, 0, 0};
    for (size_t k = 0; k < s->nd; k++) {
        double y[D], f[D];
        for (int i = 0; i < D; i++) y[i] = s->y[(size_t)i * s->nd + k];
        pendulum_rhs(p, s->t[k], y, f);
        for (int i = 0; i < D; i++) acc[i] += f[i] * f[i];
    }
    for (int i = 0; i < D; i++) {
        double r = sqrt(acc[i] / (double)s->nd);
        s->r_scale[i] = r > 1e-12 ? r : 0.0;
    }
}

/* Copies the samples, then fits the norm and the residual scales on them. */
int pinn_slice_init(pinn_slice *s, const pinn_data *d, const pinn_config *c, int w)
{
    assert(w >= 0 && w < c->windows);
    memset(s, 0, sizeof *s);
    size_t n = d->n, W = (size_t)c->windows;
    size_t e0 = ((size_t)w * (n - 1) + W / 2) / W, e1 = ((size_t)(w + 1) * (n - 1) + W / 2) / W;
    s->k0 = e0;
    s->nd = e1 - e0 + 1;
    s->t_start = w == 0 ? d->t0 : d->t[e0];
    s->t_end = (size_t)w + 1 == W ? d->t1 : d->t[e1];
    s->norm.t0 = w == 0 ? d->t0 : d->t[e0];
    for (int i = 0; i < D; i++) s->norm.y0[i] = w == 0 ? d->y0[i] : d->y[(size_t)i * n + e0];
    s->t = malloc(s->nd * sizeof(double));
    s->y = malloc(D * s->nd * sizeof(double));
    if (!s->t || !s->y) {
        pinn_slice_free(s);
        return -1;
    }
    memcpy(s->t, d->t + e0, s->nd * sizeof(double));
    for (int i = 0; i < D; i++)
        memcpy(s->y + (size_t)i * s->nd, d->y + (size_t)i * n + e0, s->nd * sizeof(double));
    pinn_norm_fit(&s->norm, s->t, s->y, s->nd);
    if (c->residual_scaling) pinn_slice_residual_scales(s, &d->params);
    return 0;
}

/* ---------------------------------------------------------------- state */

/* Allocations in a fixed order; the generator seeded from the config. */
int pinn_wtrain_init(pinn_wtrain *w, const pinn_data *d, const pinn_config *c, int n_freq,
                     const double *freq, int n_layers, const int *sizes)
{
    memset(w, 0, sizeof *w);
    w->data = d;
    w->cfg = c;
    w->n_freq = n_freq;
    w->freq = freq;
    if (mlp_init(&w->net, n_layers, sizes) != 0) return -1;
    w->n_params = w->net.n_params;
    if (adamw_init(&w->opt, w->n_params) != 0) return -1;
    w->tc = malloc((size_t)c->n_collocation * sizeof(double));
    w->grad = malloc(w->n_params * sizeof(double));
    if (!w->tc || !w->grad) return -1;
    mlp_rng_seed(&w->rng, c->seed);
    w->lam_p = c->lambda_physics;
    return 0;
}

/* History m = lbfgs_history, lbfgs.h's other defaults (no tolerances). */
int pinn_wtrain_lbfgs_alloc(pinn_wtrain *w)
{
    lbfgs_options o;
    lbfgs_options_default(&o);
    o.m = w->cfg->lbfgs_history;
    w->lb = lbfgs_new(w->n_params, &o);
    w->lb_x = malloc(w->n_params * sizeof(double));
    w->lb_tc = malloc((size_t)w->cfg->n_collocation * sizeof(double));
    return w->lb && w->lb_x && w->lb_tc ? 0 : -1;
}

/* Frees the L-BFGS state (allocated or partly allocated); inactive after. */
static void pinn_wtrain_lbfgs_drop(pinn_wtrain *w)
{
    lbfgs_free(w->lb);
    free(w->lb_x);
    free(w->lb_tc);
    w->lb = NULL;
    w->lb_x = w->lb_tc = NULL;
    w->lb_active = 0;
}

/* Everything init, begin and an L-BFGS phase allocated. */
void pinn_wtrain_free(pinn_wtrain *w)
{
    mlp_free(&w->net);
    adamw_free(&w->opt);
    pinn_wtrain_lbfgs_drop(w);
    pinn_slice_free(&w->slice);
    pinn_eval_free(w->ev);
    w->ev = NULL;
    free(w->tc);
    free(w->grad);
    w->tc = w->grad = NULL;
}

/* The batch: the slice's data and norm, the config's IC mode and weights. */
pinn_status pinn_wtrain_begin(pinn_wtrain *w)
{
    const pinn_config *c = w->cfg;
    pinn_slice_free(&w->slice);
    pinn_eval_free(w->ev);
    w->ev = NULL;
    if (pinn_slice_init(&w->slice, w->data, c, w->window) != 0) return PINN_ENOMEM;
    pinn_batch *b = &w->batch;
    memset(b, 0, sizeof *b);
    b->params = &w->data->params;
    b->norm = w->slice.norm;
    memcpy(b->r_scale, w->slice.r_scale, sizeof b->r_scale);
    b->hard_ic = c->hard_ic;
    b->n_freq = w->n_freq;
    b->freq = w->freq;
    b->n_data = w->slice.nd;
    b->t_data = w->slice.t;
    b->y_data = w->slice.y;
    b->lambda_data = c->lambda_data;
    b->lambda_physics = c->lambda_physics;
    b->lambda_ic = c->lambda_ic;
    w->ev = pinn_eval_new(&w->net, b, (size_t)c->n_collocation);
    return w->ev ? PINN_OK : PINN_ENOMEM;
}

/* The generator of window k: the seed itself for window 0 (a one-window
** run draws what it always drew), and seed + k times the 64-bit golden
** ratio for the others (mlp_rng_seed spreads nearby seeds apart), so that
** a window's draws do not depend on which windows ran before it. */
static uint64_t pinn_wtrain_seed(uint64_t seed, int window)
{
    return seed + (uint64_t)window * 0x9e3779b97f4a7c15ull;
}

/* Seeds the window's generator, then draws the n_params initial weights. */
void pinn_wtrain_fresh(pinn_wtrain *w)
{
    mlp_rng_seed(&w->rng, pinn_wtrain_seed(w->cfg->seed, w->window));
    mlp_init_glorot(&w->net, &w->rng);
    if (w->init) memcpy(w->net.params, w->init, w->n_params * sizeof(double));
    adamw_reset(&w->opt);
    w->lam_p = w->cfg->lambda_physics;
}

/* The next phase starts with a new optimiser. */
void pinn_wtrain_end_phase(pinn_wtrain *w)
{
    adamw_reset(&w->opt);
    pinn_wtrain_lbfgs_drop(w);
}

/* ---------------------------------------------------------------- epochs */

/* Stratified-random collocation over the window's span: one uniform time
** per equal bin, n_collocation of them, into tc. */
static void pinn_wtrain_sample_colloc(pinn_wtrain *w, double *tc)
{
    size_t n = (size_t)w->cfg->n_collocation;
    double a = w->slice.t_start, h = (w->slice.t_end - w->slice.t_start) / (double)n;
    for (size_t k = 0; k < n; k++) tc[k] = a + ((double)k + mlp_rng_uniform(&w->rng)) * h;
}

/* The weights of the current phase and, in *nc, its collocation count:
** pretrain fits the data alone; physics and lbfgs weigh every term, the
** physics term with the effective lam_p, the IC term only when soft. */
static pinn_weights pinn_wtrain_weights(const pinn_wtrain *w, size_t *nc)
{
    const pinn_config *c = w->cfg;
    int pre = w->phase == PINN_PRETRAIN, soft_ic = !c->hard_ic && c->lambda_ic > 0;
    *nc = !pre && c->lambda_physics > 0 ? (size_t)c->n_collocation : 0;
    pinn_weights lam = {pre ? 1.0 : c->lambda_data, *nc ? w->lam_p : 0.0,
                        !pre && soft_ic ? c->lambda_ic : 0.0};
    return lam;
}

/* Euclidean norm of v[0..n). */
static double pinn_wtrain_l2(const double *v, size_t n)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++) s += v[i] * v[i];
    return sqrt(s);
}

/* Gradient balancing after a forward: lam_p moves (moving average) towards
** the ratio of the data term's gradient norm (weighted by ld) to the
** physics term's. Uses w->grad as scratch. */
static void pinn_wtrain_balance(pinn_wtrain *w, double ld)
{
    pinn_weights only_data = {ld, 0.0, 0.0}, only_physics = {0.0, 1.0, 0.0};
    pinn_eval_backward(w->ev, &w->net, &only_data, w->grad);
    double gd = pinn_wtrain_l2(w->grad, w->n_params);
    pinn_eval_backward(w->ev, &w->net, &only_physics, w->grad);
    double gp = pinn_wtrain_l2(w->grad, w->n_params);
    if (gp > 0 && isfinite(gd / gp)) w->lam_p = 0.9 * w->lam_p + 0.1 * (gd / gp);
}

/* One AdamW epoch of the pretrain or physics phase (total epochs): lr
** decayed exponentially over the phase, collocation resampled, one
** forward and backward, one step. */
static pinn_status pinn_wtrain_adam_epoch(pinn_wtrain *w, long total)
{
    const pinn_config *c = w->cfg;
    int physics = w->phase == PINN_PHYSICS;
    double base = physics ? c->physics_lr : c->lr;
    double lr =
        c->lr_decay == 1.0 ? base : base * pow(c->lr_decay, (double)w->epoch / (double)total);
    size_t nc;
    pinn_weights lam = pinn_wtrain_weights(w, &nc);
    if (nc) pinn_wtrain_sample_colloc(w, w->tc);
    pinn_losses L;
    pinn_eval_forward(w->ev, &w->net, w->tc, nc, lam.data > 0, lam.ic > 0, &L);
    if (physics && c->grad_balance && nc && lam.data > 0 && w->epoch % 10 == 0) {
        pinn_wtrain_balance(w, lam.data);
        lam.physics = w->lam_p;
    }
    pinn_eval_backward(w->ev, &w->net, &lam, w->grad);
    L.total = pinn_losses_total(&L, &lam);
    w->last = L;
    w->last_lr = lr;
    if (!isfinite(L.total)) return PINN_EDIVERGED;
    adamw_params ap = {lr, c->beta1, c->beta2, c->adam_eps, c->weight_decay};
    adamw_step(&w->opt, &ap, w->net.params, w->grad);
    return PINN_OK;
}

/* The L-BFGS objective at x: the phase's total on its fixed collocation. */
static int pinn_wtrain_lbfgs_fn(const double *x, double *f, double *g, void *ctx)
{
    pinn_wtrain *w = ctx;
    memcpy(w->net.params, x, w->n_params * sizeof(double));
    size_t nc;
    pinn_weights lam = pinn_wtrain_weights(w, &nc);
    pinn_losses L;
    pinn_eval_forward(w->ev, &w->net, w->lb_tc, nc, lam.data > 0, lam.ic > 0, &L);
    pinn_eval_backward(w->ev, &w->net, &lam, g);
    L.total = pinn_losses_total(&L, &lam);
    w->last = L;
    *f = L.total;
    w->evaluations[PINN_LBFGS]++;
    return 0;
}

/* Start of the L-BFGS phase: state, the fixed collocation set, the first
** evaluation at the current weights. */
static pinn_status pinn_wtrain_lbfgs_start(pinn_wtrain *w)
{
    if (!w->lb && pinn_wtrain_lbfgs_alloc(w) != 0) return PINN_ENOMEM;
    pinn_wtrain_sample_colloc(w, w->lb_tc);
    memcpy(w->lb_x, w->net.params, w->n_params * sizeof(double));
    if (lbfgs_begin(w->lb, w->lb_x, pinn_wtrain_lbfgs_fn, w) != LBFGS_OK) return PINN_EDIVERGED;
    w->lb_active = 1;
    return PINN_OK;
}

/* One L-BFGS iteration of a phase of total iterations. Converged or
** stalled, the phase is over: marking it complete (epoch = total) keeps a
** checkpoint taken now from iterating again on resume. */
static pinn_status pinn_wtrain_lbfgs_iteration(pinn_wtrain *w, long total)
{
    if (!w->lb_active) {
        pinn_status s = pinn_wtrain_lbfgs_start(w);
        if (s != PINN_OK) return s;
    }
    lbfgs_status ls = lbfgs_iterate(w->lb, w->lb_x, pinn_wtrain_lbfgs_fn, w);
    memcpy(w->net.params, w->lb_x, w->n_params * sizeof(double));
    w->last.total = lbfgs_f(w->lb);
    w->last_lr = lbfgs_last_step(w->lb);
    assert(ls != LBFGS_ABORTED); /* the objective never aborts */
    if (ls == LBFGS_OK) {
        w->epoch++;
        w->epochs[PINN_LBFGS]++;
    } else {
        w->epoch = total;
    }
    return PINN_OK;
}

/* Epoch by epoch, the cancel flag before each. */
pinn_status pinn_wtrain_advance(pinn_wtrain *w, long max_epochs, const atomic_int *cancel)
{
    assert(max_epochs >= 1 && w->phase >= 0 && w->phase < PINN_N_PHASES && w->ev);
    long total = pinn_config_phase_epochs(w->cfg, w->phase);
    for (long i = 0; i < max_epochs && w->epoch < total; i++) {
        if (cancel && atomic_load(cancel) != 0) return PINN_CANCELLED;
        pinn_status s;
        if (w->phase == PINN_LBFGS) {
            s = pinn_wtrain_lbfgs_iteration(w, total);
        } else if ((s = pinn_wtrain_adam_epoch(w, total)) == PINN_OK) {
            w->epoch++;
            w->epochs[w->phase]++;
            w->evaluations[w->phase]++;
        }
        if (s != PINN_OK) return s;
    }
    return PINN_OK;
}
