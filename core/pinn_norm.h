/*
** pinn_norm.h: a window's normalisation, and the one map between physical
** units and the network's that training and prediction both go through.
**
** A window's network reads tau = (t - mu_t) / s_t and, with time features,
** sin/cos(w_j (t - t0)); it writes the z-scored state yhat, so that
**
**   y = mu_y + s_y yhat,   dy/dt = s_y dyhat/dtau / s_t.
**
** With a hard initial condition the network output N is first transformed,
**
**   yhat = yhat0 + (tau - tau0) N,   dyhat = N + (tau - tau0) dN,
**
** where (tau0, yhat0) is the anchor (t0, y0) mapped, so that y(t0) = y0
** whatever the weights. The losses (pinn_loss.c) and pinn_predict
** (pinn_model.c) use these functions and nothing else for the maps, so
** training and prediction cannot disagree about them.
**
** Tuned for the inner loops of the losses: the scalar maps are static
** inline, and each is written as one expression in a fixed order, so that
** every caller rounds exactly as every other (results are bit-identical
** wherever a map is used).
*/
#ifndef PINN_NORM_H
#define PINN_NORM_H

#include <stddef.h>

#include "pendulum.h"

/* The fields of a normalisation, for pinn_norm and PINN_NORM_MEMBERS. */
#define PINN_NORM_FIELDS                                                                           \
    double t0, y0[PENDULUM_DIM];                  /* anchor: the IC (hard or soft) */              \
    double mu_t, s_t;                             /* time: tau = (t - mu_t) / s_t */               \
    double mu_y[PENDULUM_DIM], s_y[PENDULUM_DIM]; /* state: y = mu_y + s_y yhat */

/* One window's anchor and z-scores. s_t > 0 and s_y[c] > 0. */
typedef struct pinn_norm {
    PINN_NORM_FIELDS
} pinn_norm;

/* A pinn_norm member `norm` whose fields can also be named directly
** (x.mu_t is x.norm.mu_t), in the way of Linux's struct_group(): public
** structs embed the type and keep the field names their users have. */
#define PINN_NORM_MEMBERS                                                                          \
    union {                                                                                        \
        pinn_norm norm;                                                                            \
        struct {                                                                                   \
            PINN_NORM_FIELDS                                                                       \
        };                                                                                         \
    }

/* tau of time t. */
static inline double pinn_norm_tau(const pinn_norm *n, double t) { return (t - n->mu_t) / n->s_t; }

/* Component c of the physical state of the z-scored value yhat. */
static inline double pinn_norm_y(const pinn_norm *n, int c, double yhat)
{
    return n->mu_y[c] + n->s_y[c] * yhat;
}

/* Component c of the z-scored value of the physical state y. */
static inline double pinn_norm_yhat(const pinn_norm *n, int c, double y)
{
    return (y - n->mu_y[c]) / n->s_y[c];
}

/* Component c of dy/dt from dyhat/dtau. The map is linear and scalar, so
** it is also its own adjoint: it takes dL/d(dy/dt) to dL/d(dyhat/dtau). */
static inline double pinn_norm_dydt(const pinn_norm *n, int c, double dyhat)
{
    return n->s_y[c] * dyhat / n->s_t;
}

/* The network inputs of time t: u[0] = tau, then sin, cos of w_j (t - t0)
** for the n_freq frequencies freq (rad/s); du (may be NULL) their
** tau-derivatives. u and du hold 1 + 2 n_freq values. */
void pinn_norm_inputs(const pinn_norm *n, int n_freq, const double *freq, double t, double *u,
                      double *du);

/* The inputs of times t[0..count) as columns of a row-major input matrix
** with row stride ld: x[i * ld + k] is input i of t[k], dx[i * ld + k]
** (dx may be NULL) its tau-derivative. */
void pinn_norm_input_columns(const pinn_norm *n, int n_freq, const double *freq, const double *t,
                             size_t count, size_t ld, double *x, double *dx);

/* The output transform over a batch in mlp.h's column layout, 4 rows of
** cols = nd + 2 nc (nd data columns, nc collocation columns, their nc
** tangents): reads out (the network output, 4 x cols) and tau (the tau of
** the nd + nc primal columns, i.e. input row 0), writes yh (4 x cols):
** yhat and dyhat/dtau. Without hard_ic yh is a copy of out. */
void pinn_norm_output(const pinn_norm *n, int hard_ic, const double *tau, const double *out,
                      size_t nd, size_t nc, double *yh);

/* Backward of pinn_norm_output: g (4 x cols) holds dL/dyh and becomes
** dL/dout in place. */
void pinn_norm_output_backward(const pinn_norm *n, int hard_ic, const double *tau, size_t nd,
                               size_t nc, double *g);

/* z-score statistics of nd samples (times t, states y: 4 columns of nd)
** into n's mu_t, s_t, mu_y, s_y: means and population standard
** deviations (numpy's std), with a fallback scale where one is zero. The
** anchor is left to the caller. */
void pinn_norm_fit(pinn_norm *n, const double *t, const double *y, size_t nd);

#endif
