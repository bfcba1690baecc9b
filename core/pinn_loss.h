/*
** pinn_loss.h: the three loss terms of one window's network and their
** gradient with respect to its parameters (docs/MODEL.md):
**
**   L_data    = mean over points and 4 components of (yhat - yref_z)^2
**   L_physics = mean over collocation times and components of
**               ((dy/dt - f(y, t)) / r)^2,  f = pendulum_rhs,
**               r = s_y (or, with residual_scaling, the per-component RMS of
**               f over the reference data)
**   L_ic      = mean over components of ((y(t0) - y0) / s_y)^2
**   total     = lambda_data L_data + lambda_physics L_physics + lambda_ic L_ic
**
** with y, yhat and dy/dt the maps of pinn_norm.h. dyhat/dtau is exact
** (forward-mode tangent through the network, mlp.h); the residual and its
** gradient use pendulum_rhs and pendulum_jacobian, the one definition of
** the physics.
**
** pinn_loss_eval is the public entry (tests and reference drivers); the
** trainer keeps a pinn_eval per window so that its scratch is allocated
** once, and calls the same forward and backward.
*/
#ifndef PINN_LOSS_H
#define PINN_LOSS_H

#include <stddef.h>

#include "mlp.h"
#include "pendulum.h"
#include "pinn_norm.h"

/* Everything the loss needs besides the network. Pointers are borrowed. */
typedef struct pinn_batch {
    const pendulum_params *params;
    PINN_NORM_MEMBERS;            /* norm: z-scores, and the IC (t0, y0; also the hard-IC anchor) */
    double r_scale[PENDULUM_DIM]; /* physics residual divisors; 0 entries mean s_y */
    int hard_ic;
    int n_freq;         /* time features: net inputs are 1 + 2 n_freq */
    const double *freq; /* n_freq angular frequencies (rad/s) */
    size_t n_data;
    const double *t_data; /* n_data times */
    const double *y_data; /* 4 columns of n_data, physical units */
    const double *w_data; /* NULL: L_data is the mean above; else 4 columns of n_data weights
                             >= 0 and L_data = sum w (yhat - yref_z)^2, a zero weight marking
                             a sample that is not observed (its y_data is never read, so NaN
                             is fine there) */
    size_t n_colloc;
    const double *t_colloc;                        /* n_colloc times */
    double lambda_data, lambda_physics, lambda_ic; /* lambda_ic ignored with hard_ic */
} pinn_batch;

typedef struct pinn_losses {
    double total, data, physics, ic; /* unweighted terms; total is the weighted sum */
} pinn_losses;

/* Loss terms of net on batch *b and, if grad is not NULL, the gradient of
** the total with respect to net->params (n_params values). Returns 0, or -1
** on no memory / mismatched input count. */
int pinn_loss_eval(const mlp *net, const pinn_batch *b, pinn_losses *out, double *grad);

/* ---- for the trainer (pinn_wtrain.c) */

/* The weights of the three terms in a total. */
typedef struct pinn_weights {
    double data, physics, ic;
} pinn_weights;

/* The weighted total of the terms of *L under *w: the one formula that both
** the reported loss and (through pinn_eval_backward) the gradient use. */
double pinn_losses_total(const pinn_losses *L, const pinn_weights *w);

/* An evaluator: a batch's cached data inputs and the scratch of forward and
** backward, for up to the batch's data points and max_c collocation
** points. */
typedef struct pinn_eval pinn_eval;

/* A new evaluator for networks shaped like net on *b (copied shallowly:
** the arrays b points to must outlive it). NULL on no memory or when net's
** input or output count does not fit b. */
pinn_eval *pinn_eval_new(const mlp *net, const pinn_batch *b, size_t max_c);
void pinn_eval_free(pinn_eval *e); /* NULL is fine */

/* Forward on the batch's data points (if use_data), its IC (if use_ic) and
** the nc <= max_c collocation times t_c: the three unweighted terms into
** *out (out->total is left 0; terms that are off are 0). */
void pinn_eval_forward(pinn_eval *e, const mlp *net, const double *t_c, size_t nc, int use_data,
                       int use_ic, pinn_losses *out);

/* After pinn_eval_forward: the gradient of the total weighted by *w with
** respect to net->params, into grad (n_params values, overwritten). May be
** called several times with different weights after one forward. */
void pinn_eval_backward(pinn_eval *e, const mlp *net, const pinn_weights *w, double *grad);

/* ---- for the inverse problem (pinn_inv.c), after a forward with use_data */

/* The z-scored outputs yhat at the data columns: row c (component c) of
** the n_data values starts at the result + c * (*ld). Valid until the next
** forward on e. Terms the caller adds on these values (continuity between
** windows, a soft start state) come back through pinn_eval_backward_ext. */
const double *pinn_eval_yhat(const pinn_eval *e, size_t *ld);

/* pinn_eval_backward with an extra dL/dyhat on the data columns: g_data
** (4 rows of n_data, row stride n_data; NULL = none) is added to the
** weighted terms' gradient before the chain through the network. */
void pinn_eval_backward_ext(pinn_eval *e, const mlp *net, const pinn_weights *w,
                            const double *g_data, double *grad);

/* The gradient of lambda_physics L_physics of the last forward with
** respect to the 10 physical parameters (pendulum_param_names order) into
** g (overwritten), through pendulum_param_jacobian at the states of the
** collocation points. */
void pinn_eval_physics_param_grad(const pinn_eval *e, double lambda_physics, double g[10]);

#endif
