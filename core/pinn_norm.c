/*
** pinn_norm.c: the network's inputs of a time, the output transform (the
** hard initial condition) and its backward, and the z-score statistics of
** a window (see pinn_norm.h).
**
** Tuned for being the only copy: the losses and pinn_predict call these
** same functions, so an input feature or the hard-IC transform cannot be
** changed for training without prediction following. The batch loops run
** over mlp.h's column layout directly, without gathering.
*/
#include "pinn_norm.h"

#include <assert.h>
#include <math.h>
#include <string.h>

#include "pinn_config.h"

#define D PENDULUM_DIM

/* tau and the sin/cos features of t, with their tau-derivatives. */
void pinn_norm_inputs(const pinn_norm *n, int n_freq, const double *freq, double t, double *u,
                      double *du)
{
    u[0] = pinn_norm_tau(n, t);
    if (du) du[0] = 1.0;
    for (int j = 0; j < n_freq; j++) {
        double w = freq[j], ph = w * (t - n->t0), s = sin(ph), c = cos(ph);
        u[1 + 2 * j] = s;
        u[2 + 2 * j] = c;
        if (du) {
            du[1 + 2 * j] = w * n->s_t * c;
            du[2 + 2 * j] = -w * n->s_t * s;
        }
    }
}

/* pinn_norm_inputs of each t[k], scattered into column k of x (and dx). */
void pinn_norm_input_columns(const pinn_norm *n, int n_freq, const double *freq, const double *t,
                             size_t count, size_t ld, double *x, double *dx)
{
    assert(n_freq >= 0 && n_freq <= PINN_MAX_FREQ);
    int n_in = 1 + 2 * n_freq;
    double u[1 + 2 * PINN_MAX_FREQ] = {0}, du[1 + 2 * PINN_MAX_FREQ] = {0};
    for (size_t k = 0; k < count; k++) {
        pinn_norm_inputs(n, n_freq, freq, t[k], u, dx ? du : NULL);
        for (int i = 0; i < n_in; i++) {
            x[(size_t)i * ld + k] = u[i];
            if (dx) dx[(size_t)i * ld + k] = du[i];
        }
    }
}

/* yhat = yhat0 + (tau - tau0) N on the nd + nc primal columns, dyhat =
** N + (tau - tau0) dN on the nc tangent columns; a copy without hard IC. */
void pinn_norm_output(const pinn_norm *n, int hard_ic, const double *tau, const double *out,
                      size_t nd, size_t nc, double *yh)
{
    size_t cols = nd + 2 * nc;
    if (!hard_ic) {
        memcpy(yh, out, D * cols * sizeof(double));
        return;
    }
    double tau0 = pinn_norm_tau(n, n->t0);
    for (int c = 0; c < D; c++) {
        const double *o = out + (size_t)c * cols;
        double *y = yh + (size_t)c * cols, yhat0 = pinn_norm_yhat(n, c, n->y0[c]);
        for (size_t k = 0; k < nd + nc; k++) {
            double g = tau[k] - tau0;
            y[k] = yhat0 + g * o[k];
        }
        for (size_t k = 0; k < nc; k++) {
            double g = tau[nd + k] - tau0;
            y[nd + nc + k] = o[nd + k] + g * o[nd + nc + k];
        }
    }
}

/* The transposed Jacobian of the transform, column by column: g_N = gap
** g_yhat (+ g_dyhat on collocation columns), g_dN = gap g_dyhat, with
** gap = tau - tau0. */
void pinn_norm_output_backward(const pinn_norm *n, int hard_ic, const double *tau, size_t nd,
                               size_t nc, double *g)
{
    if (!hard_ic) return;
    size_t cols = nd + 2 * nc;
    double tau0 = pinn_norm_tau(n, n->t0);
    for (int c = 0; c < D; c++) {
        double *o = g + (size_t)c * cols;
        for (size_t k = 0; k < nd; k++) o[k] *= tau[k] - tau0;
        for (size_t k = 0; k < nc; k++) {
            double gap = tau[nd + k] - tau0, gdy = o[nd + nc + k];
            o[nd + k] = gap * o[nd + k] + gdy;
            o[nd + nc + k] = gap * gdy;
        }
    }
}

/* Mean (into *mean) and population standard deviation of v[0..n). */
static double pinn_norm_std(const double *v, size_t n, double *mean)
{
    double m = 0.0, s = 0.0;
    for (size_t k = 0; k < n; k++) m += v[k];
    m /= (double)n;
    for (size_t k = 0; k < n; k++) s += (v[k] - m) * (v[k] - m);
    *mean = m;
    return sqrt(s / (double)n);
}

/* A zero time scale becomes 1; a state scale negligible against its mean
** becomes |mean| (or 1 for a component that is identically 0). */
void pinn_norm_fit(pinn_norm *n, const double *t, const double *y, size_t nd)
{
    assert(nd >= 1);
    n->s_t = pinn_norm_std(t, nd, &n->mu_t);
    if (!(n->s_t > 0)) n->s_t = 1.0;
    for (int i = 0; i < D; i++) {
        double m, s = pinn_norm_std(y + (size_t)i * nd, nd, &m);
        n->mu_y[i] = m;
        n->s_y[i] = s > 1e-12 * (fabs(m) + 1e-300) ? s : (fabs(m) > 0 ? fabs(m) : 1.0);
    }
}
