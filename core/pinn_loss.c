/*
** pinn_loss.c: the loss terms of a batch and their gradient (see
** pinn_loss.h), as a list of steps, each a function that says the shapes
** it reads and writes (in the manner of llm.c's train_gpt2.c):
**
**   forward                                     reads -> writes
**     pinn_inputs_forward        times          -> x    n_in x cols
**     mlp_forward                x              -> out  4 x cols
**     pinn_norm_output           out, tau = x   -> yh   4 x cols
**     pinn_data_loss_forward     yh, y_data     -> L.data,    gd 4 x cols
**     pinn_ic_loss_forward       yh, y0         -> L.ic,      gi 4 x cols
**     pinn_physics_loss_forward  yh, t_c        -> L.physics, gp 4 x cols
**   backward
**     pinn_losses_backward       gd, gp, gi, weights -> gout 4 x cols
**     pinn_norm_output_backward  gout           -> gout (dL/dout)
**     mlp_backward               gout           -> grad n_params
**
** A batch is one matrix per layer in mlp.h's column layout,
** [data | IC | colloc | colloc tangent], cols = nd + 2 nc, where the IC
** column is one more "data" column at t0 when the soft IC term is on. Each
** term's forward also writes its (unweighted) gradient with respect to yh,
** because the residuals it needs are at hand; backward only weighs and
** chains, so one forward serves several backwards (gradient balancing).
**
** Tuned for the training loop: an evaluator allocates everything once per
** window, the data columns' inputs are computed once and copied per call,
** and each step is one pass over contiguous rows.
*/
#include "pinn_loss.h"

#include <assert.h>
#include <stdlib.h>
#include <string.h>

#include "pinn_config.h"

#define D PENDULUM_DIM

struct pinn_eval {
    pinn_batch b; /* shallow copy; pointers borrowed */
    double sc[D]; /* physics residual divisors */
    int n_in;
    size_t max_d, max_c; /* data columns (incl. IC), collocation columns */
    mlp_work *work;
    double *xd;           /* inputs of the data columns, then the IC column: n_in x max_d */
    double *x;            /* batch input: n_in x cols */
    double *yh;           /* transformed output [yhat | dyhat]: 4 x cols */
    double *gd, *gp, *gi; /* per-term dL/dyh: data, physics, IC (4 x cols each) */
    double *gout;         /* dL/dyh of the weighted total, then dL/dout: 4 x cols */
    double *res;          /* physics residuals r of the last forward: 4 x max_c */
    /* shape of the last forward */
    size_t n_data;         /* data columns used (0 when the data term is off) */
    int use_ic;            /* the IC column follows them */
    size_t nd, nc;         /* n_data + use_ic, collocation columns */
    const double *tc_last; /* the collocation times of the last forward (borrowed) */
    pinn_losses L;
};

/* w->data L->data + w->physics L->physics + w->ic L->ic, in this order. */
double pinn_losses_total(const pinn_losses *L, const pinn_weights *w)
{
    return w->data * L->data + w->physics * L->physics + w->ic * L->ic;
}

/* The scratch, then the evaluator. */
void pinn_eval_free(pinn_eval *e)
{
    if (!e) return;
    mlp_work_free(e->work);
    free(e->xd);
    free(e->x);
    free(e->yh);
    free(e->res);
    free(e);
}

/* The scratch of e for networks like net: 0, or -1 on no memory. The five
** 4 x cols matrices are one block, yh first. */
static int pinn_eval_alloc(pinn_eval *e, const mlp *net)
{
    size_t cols = e->max_d + 2 * e->max_c, m = D * cols;
    e->work = mlp_work_new(net, e->max_d, e->max_c);
    e->xd = malloc((size_t)e->n_in * e->max_d * sizeof(double));
    e->x = malloc((size_t)e->n_in * cols * sizeof(double));
    e->yh = malloc(5 * m * sizeof(double));
    e->res = malloc(D * (e->max_c ? e->max_c : 1) * sizeof(double));
    if (!e->work || !e->xd || !e->x || !e->yh || !e->res) return -1;
    e->gd = e->yh + m;
    e->gp = e->gd + m;
    e->gi = e->gp + m;
    e->gout = e->gi + m;
    return 0;
}

/* Residual divisors and the cached inputs of the data and IC columns. */
pinn_eval *pinn_eval_new(const mlp *net, const pinn_batch *b, size_t max_c)
{
    int n_in = 1 + 2 * b->n_freq;
    if (net->sizes[0] != n_in || net->sizes[net->n_layers] != D) return NULL;
    pinn_eval *e = calloc(1, sizeof *e);
    if (!e) return NULL;
    e->b = *b;
    e->n_in = n_in;
    e->max_d = b->n_data + 1;
    e->max_c = max_c;
    for (int c = 0; c < D; c++) e->sc[c] = b->r_scale[c] > 0 ? b->r_scale[c] : b->norm.s_y[c];
    if (pinn_eval_alloc(e, net) != 0) {
        pinn_eval_free(e);
        return NULL;
    }
    const pinn_norm *nm = &b->norm;
    pinn_norm_input_columns(nm, b->n_freq, b->freq, b->t_data, b->n_data, e->max_d, e->xd, NULL);
    pinn_norm_input_columns(nm, b->n_freq, b->freq, &nm->t0, 1, e->max_d, e->xd + b->n_data, NULL);
    return e;
}

/* x (n_in x cols): the cached inputs of the n_data data columns and of the
** IC column, then the inputs of the nc collocation times t_c and their
** tau-derivatives (the tangent columns). */
static void pinn_inputs_forward(pinn_eval *e, const double *t_c)
{
    const pinn_batch *b = &e->b;
    size_t cols = e->nd + 2 * e->nc;
    for (int i = 0; i < e->n_in; i++) {
        double *row = e->x + (size_t)i * cols;
        const double *cached = e->xd + (size_t)i * e->max_d;
        memcpy(row, cached, e->n_data * sizeof(double));
        if (e->use_ic) row[e->n_data] = cached[b->n_data];
    }
    pinn_norm_input_columns(&b->norm, b->n_freq, b->freq, t_c, e->nc, cols, e->x + e->nd,
                            e->x + e->nd + e->nc);
}

/* L.data = sum w (yhat - yref_z)^2 over the samples of nonzero weight,
** and gd, for a batch with w_data. */
static void pinn_weighted_data_loss(pinn_eval *e)
{
    const pinn_batch *b = &e->b;
    size_t cols = e->nd + 2 * e->nc, n = e->n_data;
    double s = 0.0;
    for (int c = 0; c < D; c++) {
        const double *y = e->yh + (size_t)c * cols, *yr = b->y_data + (size_t)c * b->n_data;
        const double *wc = b->w_data + (size_t)c * b->n_data;
        double *g = e->gd + (size_t)c * cols;
        for (size_t k = 0; k < n; k++) {
            if (!(wc[k] > 0)) continue; /* unobserved: y_data may be NaN */
            double r = y[k] - pinn_norm_yhat(&b->norm, c, yr[k]);
            s += wc[k] * r * r;
            g[k] = 2.0 * wc[k] * r;
        }
    }
    e->L.data = s;
}

/* L.data and gd (4 x cols, zero outside the first n_data columns) from
** yh's data columns (4 x n_data) against y_data (4 x n_data, physical
** units, z-scored here). */
static void pinn_data_loss_forward(pinn_eval *e)
{
    const pinn_batch *b = &e->b;
    size_t cols = e->nd + 2 * e->nc, n = e->n_data;
    memset(e->gd, 0, D * cols * sizeof(double));
    e->L.data = 0.0;
    if (!n) return;
    if (b->w_data) {
        pinn_weighted_data_loss(e);
        return;
    }
    double s = 0.0, w = 2.0 / (double)(D * n);
    for (int c = 0; c < D; c++) {
        const double *y = e->yh + (size_t)c * cols, *yr = b->y_data + (size_t)c * b->n_data;
        double *g = e->gd + (size_t)c * cols;
        for (size_t k = 0; k < n; k++) {
            double r = y[k] - pinn_norm_yhat(&b->norm, c, yr[k]);
            s += r * r;
            g[k] = w * r;
        }
    }
    e->L.data = s / (double)(D * n);
}

/* L.ic and gi (4 x cols, zero outside the IC column) from yh's IC column
** (column n_data, 4 values) against the anchor y0 (4 values). */
static void pinn_ic_loss_forward(pinn_eval *e)
{
    const pinn_batch *b = &e->b;
    size_t cols = e->nd + 2 * e->nc, k = e->n_data;
    memset(e->gi, 0, D * cols * sizeof(double));
    e->L.ic = 0.0;
    if (!e->use_ic) return;
    double s = 0.0;
    for (int c = 0; c < D; c++) {
        double y = pinn_norm_y(&b->norm, c, e->yh[(size_t)c * cols + k]);
        double r = (y - b->norm.y0[c]) / b->norm.s_y[c];
        s += r * r;
        e->gi[(size_t)c * cols + k] = 2.0 / D * r;
    }
    e->L.ic = s / D;
}

/* Collocation point k at time t: reads yh's column nd + k (yhat, 4 values)
** and nd + nc + k (dyhat/dtau); adds the squared residuals to *s and
** writes gp at both columns, w times the derivatives of the squares. */
static void pinn_physics_point(pinn_eval *e, double t, size_t k, double w, double *s)
{
    const pinn_batch *b = &e->b;
    size_t nd = e->nd, nc = e->nc, cols = nd + 2 * nc;
    double y[D], f[D], J[D * D], r[D];
    for (int c = 0; c < D; c++) y[c] = pinn_norm_y(&b->norm, c, e->yh[(size_t)c * cols + nd + k]);
    pendulum_rhs(b->params, t, y, f);
    pendulum_jacobian(b->params, t, y, J);
    for (int c = 0; c < D; c++) {
        double dydt = pinn_norm_dydt(&b->norm, c, e->yh[(size_t)c * cols + nd + nc + k]);
        r[c] = (dydt - f[c]) / e->sc[c];
        e->res[(size_t)c * e->max_c + k] = r[c];
        *s += r[c] * r[c];
        e->gp[(size_t)c * cols + nd + nc + k] = pinn_norm_dydt(&b->norm, c, w * r[c] / e->sc[c]);
    }
    /* through f(y): dL/dyhat_j = -w sum_c (r_c / sc_c) J_cj dy_j/dyhat_j */
    for (int j = 0; j < D; j++) {
        double acc = 0.0;
        for (int c = 0; c < D; c++) acc += r[c] / e->sc[c] * J[c * D + j];
        e->gp[(size_t)j * cols + nd + k] = -w * acc * b->norm.s_y[j];
    }
}

/* L.physics and gp (4 x cols, zero outside the collocation and tangent
** columns) from yh's nc collocation and nc tangent columns at times t_c. */
static void pinn_physics_loss_forward(pinn_eval *e, const double *t_c)
{
    size_t cols = e->nd + 2 * e->nc, nc = e->nc;
    memset(e->gp, 0, D * cols * sizeof(double));
    e->L.physics = 0.0;
    if (!nc) return;
    double s = 0.0, w = 2.0 / (double)(D * nc);
    for (size_t k = 0; k < nc; k++) pinn_physics_point(e, t_c[k], k, w, &s);
    e->L.physics = s / (double)(D * nc);
}

/* The forward steps in order (the list at the top of this file). */
void pinn_eval_forward(pinn_eval *e, const mlp *net, const double *t_c, size_t nc, int use_data,
                       int use_ic, pinn_losses *out)
{
    assert(nc <= e->max_c);
    e->n_data = use_data ? e->b.n_data : 0;
    e->use_ic = use_ic;
    e->nd = e->n_data + (use_ic ? 1 : 0);
    e->nc = nc;
    e->tc_last = t_c;
    pinn_inputs_forward(e, t_c);
    const double *net_out = mlp_forward(net, e->work, e->x, e->nd, nc);
    pinn_norm_output(&e->b.norm, e->b.hard_ic, e->x, net_out, e->nd, nc, e->yh);
    pinn_data_loss_forward(e);
    pinn_ic_loss_forward(e);
    pinn_physics_loss_forward(e, t_c);
    *out = e->L;
}

/* gout (4 x cols) = w->data gd + w->physics gp + w->ic gi over every
** column: dL/dyh of the weighted total. */
static void pinn_losses_backward(pinn_eval *e, const pinn_weights *w)
{
    size_t n = D * (e->nd + 2 * e->nc);
    for (size_t i = 0; i < n; i++)
        e->gout[i] = w->data * e->gd[i] + w->physics * e->gp[i] + w->ic * e->gi[i];
}

/* The backward steps in order. */
void pinn_eval_backward(pinn_eval *e, const mlp *net, const pinn_weights *w, double *grad)
{
    pinn_eval_backward_ext(e, net, w, NULL, grad);
}

const double *pinn_eval_yhat(const pinn_eval *e, size_t *ld)
{
    *ld = e->nd + 2 * e->nc;
    return e->yh;
}

/* The backward steps, with g_data added to gout's data columns. */
void pinn_eval_backward_ext(pinn_eval *e, const mlp *net, const pinn_weights *w,
                            const double *g_data, double *grad)
{
    pinn_losses_backward(e, w);
    size_t cols = e->nd + 2 * e->nc;
    for (int c = 0; g_data && c < D; c++)
        for (size_t k = 0; k < e->n_data; k++)
            e->gout[(size_t)c * cols + k] += g_data[(size_t)c * e->n_data + k];
    pinn_norm_output_backward(&e->b.norm, e->b.hard_ic, e->x, e->nd, e->nc, e->gout);
    mlp_backward(net, e->work, e->gout, grad);
}

/* dL/dp = -lambda 2 / (4 nc) sum_k sum_c (r_c / sc_c) df_c/dp at the
** collocation states: the residual is dy/dt - f(y, t; p). */
void pinn_eval_physics_param_grad(const pinn_eval *e, double lambda_physics, double g[10])
{
    const pinn_batch *b = &e->b;
    size_t nd = e->nd, nc = e->nc, cols = nd + 2 * nc;
    for (int j = 0; j < 10; j++) g[j] = 0.0;
    if (!nc) return;
    double w = -2.0 * lambda_physics / (double)(D * nc), y[D], Jp[D * 10];
    for (size_t k = 0; k < nc; k++) {
        for (int c = 0; c < D; c++)
            y[c] = pinn_norm_y(&b->norm, c, e->yh[(size_t)c * cols + nd + k]);
        pendulum_param_jacobian(b->params, e->tc_last[k], y, Jp);
        for (int c = 2; c < D; c++) { /* rows 0, 1 of Jp are zero */
            double a = w * e->res[(size_t)c * e->max_c + k] / e->sc[c];
            for (int j = 0; j < 10; j++) g[j] += a * Jp[c * 10 + j];
        }
    }
}

/* A one-off evaluator; all three terms, the IC one unless the IC is hard. */
int pinn_loss_eval(const mlp *net, const pinn_batch *b, pinn_losses *out, double *grad)
{
    pinn_eval *e = pinn_eval_new(net, b, b->n_colloc);
    if (!e) return -1;
    int use_ic = !b->hard_ic;
    if (b->n_data == 0 && b->n_colloc == 0 && !use_ic) {
        memset(out, 0, sizeof *out);
        if (grad) memset(grad, 0, net->n_params * sizeof *grad);
        pinn_eval_free(e);
        return 0;
    }
    pinn_weights w = {b->lambda_data, b->lambda_physics, b->hard_ic ? 0.0 : b->lambda_ic};
    pinn_eval_forward(e, net, b->t_colloc, b->n_colloc, b->n_data > 0, use_ic, out);
    out->total = pinn_losses_total(out, &w);
    if (grad) pinn_eval_backward(e, net, &w, grad);
    pinn_eval_free(e);
    return 0;
}
