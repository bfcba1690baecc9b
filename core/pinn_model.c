/*
** pinn_model.c: trained models: allocation, prediction at arbitrary times
** (the window containing each time, then the maps of pinn_norm.h) and
** error metrics (see pinn_model.h).
**
** Tuned for concurrent predictions on a shared, read-only model, from a
** handful of points (an HTTP request) to a long grid: the scratch is
** allocated per call and sized to the request, at most one chunk of
** PINN_PREDICT_CHUNK points, and the points of a window go through its
** network in chunks so that one dgemm per layer serves many of them.
*/
#include "pinn_model.h"

#include <assert.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define D PENDULUM_DIM

/* The aliases of PINN_NORM_MEMBERS are the norm's own fields. */
_Static_assert(offsetof(pinn_window, mu_t) == offsetof(pinn_window, norm.mu_t) &&
                   offsetof(pinn_window, s_y) == offsetof(pinn_window, norm.s_y),
               "pinn_window: the norm aliases must overlay the norm");

/* Each window's network, the window array, the model. */
void pinn_model_free(pinn_model *m)
{
    if (!m) return;
    for (int w = 0; w < m->n_windows; w++) mlp_free(&m->windows[w].net);
    free(m->windows);
    free(m);
}

/* tau and a sin/cos pair per frequency. */
int pinn_model_n_inputs(const pinn_model *m) { return 1 + 2 * m->n_freq; }

/* Input layer, hidden layers, the 4 outputs. */
int pinn_model_net_sizes(int hidden_layers, int width, int n_freq, int *sizes)
{
    assert(hidden_layers >= 1 && hidden_layers + 1 <= MLP_MAX_LAYERS);
    sizes[0] = 1 + 2 * n_freq;
    for (int l = 1; l <= hidden_layers; l++) sizes[l] = width;
    sizes[hidden_layers + 1] = D;
    return hidden_layers + 1;
}

/* Architecture and features from the arguments, windows zeroed. */
pinn_model *pinn_model_new(const pendulum_params *p, const pinn_config *cfg, int n_freq,
                           const double *freq, int n_windows)
{
    assert(n_windows >= 1 && n_freq >= 0 && n_freq <= PINN_MAX_FREQ);
    pinn_model *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->params = *p;
    m->hidden_layers = cfg->hidden_layers;
    m->width = cfg->width;
    m->hard_ic = cfg->hard_ic;
    m->n_freq = n_freq;
    memcpy(m->freq, freq, (size_t)n_freq * sizeof *freq);
    m->windows = calloc((size_t)n_windows, sizeof *m->windows);
    if (!m->windows) {
        free(m);
        return NULL;
    }
    m->n_windows = n_windows;
    int sizes[MLP_MAX_LAYERS + 1];
    int n_layers = pinn_model_net_sizes(cfg->hidden_layers, cfg->width, n_freq, sizes);
    for (int w = 0; w < n_windows; w++) {
        if (mlp_init(&m->windows[w].net, n_layers, sizes) != 0) {
            pinn_model_free(m);
            return NULL;
        }
    }
    return m;
}

/* The window that serves time t: the last one starting at or before t. */
static int pinn_pick_window(const pinn_model *m, double t)
{
    int w = 0;
    while (w + 1 < m->n_windows && t >= m->windows[w + 1].t_start) w++;
    return w;
}

#define PINN_PREDICT_CHUNK 512

/* The scratch of one pinn_predict call: one chunk of at most cap points
** of one window. */
typedef struct pinn_predict_chunk {
    size_t cap;
    double *x;      /* network input: n_in x 2 cap */
    double *yh;     /* transformed output: 4 x 2 cap */
    double *t;      /* the chunk's times */
    size_t *idx;    /* their positions in the request */
    mlp_work *work; /* made with the first window's network (all share the shape) */
} pinn_predict_chunk;

/* Scratch for at most one chunk, and no more than the request needs: a
** 10-point prediction should not pay for 512. Returns 0 or -1. */
static int pinn_predict_chunk_init(pinn_predict_chunk *ch, const pinn_model *m, size_t n,
                                   int with_dydt)
{
    memset(ch, 0, sizeof *ch);
    ch->cap = n < PINN_PREDICT_CHUNK ? n : PINN_PREDICT_CHUNK;
    size_t cols = 2 * ch->cap;
    ch->x = calloc((size_t)pinn_model_n_inputs(m) * cols, sizeof(double));
    ch->t = malloc(ch->cap * sizeof(double));
    ch->idx = malloc(ch->cap * sizeof(size_t));
    ch->yh = malloc(D * cols * sizeof(double));
    if (!ch->x || !ch->t || !ch->idx || !ch->yh) return -1;
    /* with dydt the points are collocation columns (primal + tangent), else data columns */
    const mlp *net = &m->windows[0].net;
    ch->work = mlp_work_new(net, with_dydt ? 0 : ch->cap, with_dydt ? ch->cap : 0);
    return ch->work ? 0 : -1;
}

/* What pinn_predict_chunk_init allocated (also after it failed). */
static void pinn_predict_chunk_free(pinn_predict_chunk *ch)
{
    mlp_work_free(ch->work);
    free(ch->x);
    free(ch->yh);
    free(ch->t);
    free(ch->idx);
}

/* The next up to cap times of t[*k..n) that window w serves, into ch;
** *k moves past the last one taken. Returns how many. */
static size_t pinn_predict_gather(pinn_predict_chunk *ch, const pinn_model *m, int w,
                                  const double *t, size_t n, size_t *k)
{
    size_t cnt = 0;
    for (; *k < n && cnt < ch->cap; ++*k)
        if (pinn_pick_window(m, t[*k]) == w) {
            ch->t[cnt] = t[*k];
            ch->idx[cnt++] = *k;
        }
    return cnt;
}

/* The cnt gathered times through window pw: inputs (n_in x c2), network
** (4 x c2), the output transform (4 x c2), then physical units into y and
** dydt (4 columns of n) at the points' positions. */
static void pinn_predict_run(pinn_predict_chunk *ch, const pinn_model *m, const pinn_window *pw,
                             size_t cnt, size_t n, double *y, double *dydt)
{
    size_t nd = dydt ? 0 : cnt, nc = dydt ? cnt : 0, c2 = nd + 2 * nc;
    const pinn_norm *nm = &pw->norm;
    pinn_norm_input_columns(nm, m->n_freq, m->freq, ch->t, cnt, c2, ch->x, nc ? ch->x + cnt : NULL);
    const double *o = mlp_forward(&pw->net, ch->work, ch->x, nd, nc);
    pinn_norm_output(nm, m->hard_ic, ch->x, o, nd, nc, ch->yh);
    for (int c = 0; c < D; c++) {
        const double *yh = ch->yh + (size_t)c * c2;
        for (size_t j = 0; j < cnt; j++) {
            y[(size_t)c * n + ch->idx[j]] = pinn_norm_y(nm, c, yh[j]);
            if (dydt) dydt[(size_t)c * n + ch->idx[j]] = pinn_norm_dydt(nm, c, yh[cnt + j]);
        }
    }
}

/* Window by window, chunk by chunk. */
int pinn_predict(const pinn_model *m, const double *t, size_t n, double *y, double *dydt)
{
    if (n == 0 || m->n_windows < 1) return 0;
    pinn_predict_chunk ch;
    int rc = pinn_predict_chunk_init(&ch, m, n, dydt != NULL);
    for (int w = 0; rc == 0 && w < m->n_windows; w++) {
        size_t k = 0, cnt;
        while ((cnt = pinn_predict_gather(&ch, m, w, t, n, &k)) > 0)
            pinn_predict_run(&ch, m, &m->windows[w], cnt, n, y, dydt);
    }
    pinn_predict_chunk_free(&ch);
    return rc;
}

/* MAE, RMSE, max |error| (NaN-propagating) and relative L2, per component. */
void pinn_metrics_compute(const double *y, const double *y_ref, size_t n, pinn_metrics *out)
{
    memset(out, 0, sizeof *out);
    for (int c = 0; c < D; c++) {
        double sa = 0.0, s2 = 0.0, mx = 0.0, r2 = 0.0;
        for (size_t k = 0; k < n; k++) {
            double e = y[(size_t)c * n + k] - y_ref[(size_t)c * n + k];
            double a = fabs(e);
            sa += a;
            s2 += e * e;
            if (a > mx || a != a) mx = a;
            r2 += y_ref[(size_t)c * n + k] * y_ref[(size_t)c * n + k];
        }
        out->mae[c] = n ? sa / (double)n : 0.0;
        out->rmse[c] = n ? sqrt(s2 / (double)n) : 0.0;
        out->max_abs[c] = mx;
        out->rel_l2[c] = r2 > 0 ? sqrt(s2 / r2) : (s2 > 0 ? INFINITY : 0.0);
    }
}

/* pinn_predict, then pinn_metrics_compute. */
int pinn_evaluate(const pinn_model *m, const double *t, const double *y_ref, size_t n,
                  pinn_metrics *out)
{
    double *y = calloc(D * n + 1, sizeof(double));
    if (!y) return -1;
    int rc = pinn_predict(m, t, n, y, NULL);
    if (rc == 0) pinn_metrics_compute(y, y_ref, n, out);
    free(y);
    return rc;
}
