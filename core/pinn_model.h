/*
** pinn_model.h: a trained model (a network per time window with its
** normalisation) and what is done with one: prediction at arbitrary times,
** error metrics against a reference.
**
** pinn_train and pinn_checkpoint_model make models, model_io.h saves and
** loads them; a model is only read after that, so one may be shared by
** concurrent predictions.
*/
#ifndef PINN_MODEL_H
#define PINN_MODEL_H

#include <stddef.h>

#include "mlp.h"
#include "pendulum.h"
#include "pinn_config.h"
#include "pinn_norm.h"

/* One time window of a model: a network and its normalisation. */
typedef struct pinn_window {
    double t_start, t_end; /* the window's span */
    PINN_NORM_MEMBERS;     /* norm: the anchor (the IC, hard or soft, of this window) and the
                              z-scores; its fields are also w->t0, w->y0, w->mu_t, ... */
    mlp net;               /* n_in = 1 + 2 n_freq inputs, 4 outputs */
} pinn_window;

/* A trained model: a list of windows sharing architecture and features. */
typedef struct pinn_model {
    pendulum_params params; /* the physics it was trained on */
    int hidden_layers, width;
    int hard_ic;
    int n_freq;                 /* time-feature frequencies */
    double freq[PINN_MAX_FREQ]; /* rad/s; inputs sin/cos(freq[j] (t - window t0)) */
    int n_windows;
    pinn_window *windows; /* owned, n_windows, increasing t_start */
} pinn_model;

/* Free a model from pinn_train or model_load (NULL is fine). */
void pinn_model_free(pinn_model *m);

/* Number of network inputs of the model's windows (1 + 2 n_freq). */
int pinn_model_n_inputs(const pinn_model *m);

/* Evaluate the model at n arbitrary times: y receives 4 columns of n
** (y[c * n + k]), dydt (may be NULL) the exact time derivative in the same
** layout. Each t picks the window containing it (the first or last window
** beyond the span). The model is only read: concurrent calls on one model
** are safe. Allocates its own scratch. Returns 0, or -1 on no memory. */
int pinn_predict(const pinn_model *m, const double *t, size_t n, double *y, double *dydt);

/* Error figures per component against a reference. */
typedef struct pinn_metrics {
    double mae[PENDULUM_DIM];
    double rmse[PENDULUM_DIM];
    double max_abs[PENDULUM_DIM];
    double rel_l2[PENDULUM_DIM]; /* ||y - y_ref||_2 / ||y_ref||_2 (0/0 counts as 0) */
} pinn_metrics;

/* Metrics of y against y_ref (both 4 columns of n). */
void pinn_metrics_compute(const double *y, const double *y_ref, size_t n, pinn_metrics *out);

/* Predict at t[0..n) and compare with y_ref (4 columns of n). Returns 0 or
** -1 on no memory. */
int pinn_evaluate(const pinn_model *m, const double *t, const double *y_ref, size_t n,
                  pinn_metrics *out);

/* ---- for the trainer */

/* The layer sizes of a window's network (hidden_layers tanh layers of
** width units after 1 + 2 n_freq inputs, 4 outputs) into sizes
** (MLP_MAX_LAYERS + 1 entries). Returns the number of weight layers. */
int pinn_model_net_sizes(int hidden_layers, int width, int n_freq, int *sizes);

/* A model of n_windows windows with the architecture of *cfg on the
** physics *p and the n_freq features freq, its networks allocated and
** zero: the caller sets each window's span, norm and parameters. NULL on
** no memory. */
pinn_model *pinn_model_new(const pendulum_params *p, const pinn_config *cfg, int n_freq,
                           const double *freq, int n_windows);

#endif
