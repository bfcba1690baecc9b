/*
** pinn.h: the physics-informed neural network trainer for the pendulum.
**
** Given a reference trajectory (the RK45 run of a simulation spec) and a
** training configuration, pinn_train fits networks N(tau) whose output is
** the z-scored state, with the loss of docs/model.md:
**
**   tau = (t - mu_t) / s_t,  y = mu_y + s_y * yhat,  dy/dt = s_y dyhat/dtau / s_t
**   L_data    = mean over points and 4 components of (yhat - yref_z)^2
**   L_physics = mean over collocation times and components of
**               ((dy/dt - f(y, t)) / r)^2,  f = pendulum_rhs,
**               r = s_y (or, with residual_scaling, the per-component RMS of
**               f over the reference data)
**   L_ic      = mean over components of ((y(t0) - y0) / s_y)^2
**   total     = lambda_data L_data + lambda_physics L_physics + lambda_ic L_ic
**
** dyhat/dtau is exact (forward-mode tangent through the network, mlp.h);
** the physics residual and its gradient use pendulum_rhs and
** pendulum_jacobian, the one definition of the physics.
**
** Phases, in order, for each time window: "pretrain" (AdamW on L_data),
** "physics" (AdamW on the total, collocation resampled every epoch,
** stratified-random), "lbfgs" (full-batch L-BFGS with strong-Wolfe line
** search on the total, fixed collocation). Options: time features (sin/cos
** of t at the linearised normal-mode frequencies and harmonics as extra
** inputs), a hard initial condition (yhat = yhat0 + (tau - tau0) N(tau),
** which removes L_ic), per-component residual scaling, gradient-norm
** balancing of lambda_physics, and time windows (a network per window, each
** anchored at the reference state at its left end; prediction picks the
** window).
**
** Pure computation: no I/O, no threads (the caller sets the BLAS thread
** count), no clocks except for the phase timings in pinn_report. Hooks give
** progress, checkpoints (a byte buffer) and cancellation. The same data,
** config and seed (and BLAS thread count) give bit-identical models, and a
** run resumed from a checkpoint continues bit-identically.
*/
#ifndef PINN_H
#define PINN_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "mlp.h"
#include "pendulum.h"

#define PINN_MAX_FREQ    16 /* time-feature frequencies (2 modes x harmonics) */
#define PINN_MAX_WINDOWS 64

typedef enum { PINN_PRETRAIN = 0, PINN_PHYSICS = 1, PINN_LBFGS = 2, PINN_N_PHASES = 3 } pinn_phase;

/* "pretrain", "physics", "lbfgs"; "?" otherwise. */
const char *pinn_phase_name(pinn_phase p);

typedef enum {
    PINN_OK = 0,
    PINN_CANCELLED, /* the cancel flag was set, or a hook returned non-zero */
    PINN_EINVAL,    /* bad data or config (see the error message) */
    PINN_ENOMEM,
    PINN_EDIVERGED, /* the loss became NaN / Inf */
    PINN_EBADRESUME /* the resume buffer is corrupt or from another data/config */
} pinn_status;

/* "ok", "cancelled", "invalid", "no_memory", "diverged", "bad_resume". */
const char *pinn_status_name(pinn_status s);

/* Every hyper-parameter of a training run. Field names follow the training
** spec (network.* and training.* in issue 3). */
typedef struct pinn_config {
    /* network.* */
    int hidden_layers; /* >= 1, hidden layers + 1 <= MLP_MAX_LAYERS */
    int width;         /* units per hidden layer, >= 1 */
    int time_features; /* harmonics per normal mode: inputs tau plus sin/cos(k w_m t),
                          k = 1..time_features, m = both modes; 0 = tau only */
    /* training.* */
    long pretrain_epochs;  /* AdamW epochs on L_data, >= 0 */
    long physics_epochs;   /* AdamW epochs on the total, >= 0 */
    long lbfgs_iterations; /* L-BFGS iterations on the total, >= 0 */
    double lr;             /* AdamW learning rate of the pretrain phase, > 0 */
    double physics_lr;     /* AdamW learning rate of the physics phase, > 0 */
    double lr_decay;       /* lr at the end of each AdamW phase / lr at its start,
                              exponential in between; 1 = constant, (0, 1] */
    double weight_decay;   /* AdamW decoupled weight decay, >= 0 */
    double beta1, beta2;   /* AdamW moments, [0, 1) */
    double adam_eps;       /* AdamW epsilon, > 0 */
    double lambda_data;    /* >= 0 */
    double lambda_physics; /* >= 0 */
    double lambda_ic;      /* >= 0 (ignored with hard_ic) */
    int n_collocation;     /* collocation points per window, >= 1 */
    int hard_ic;           /* 0/1: output transform that satisfies the IC exactly */
    int windows;           /* time windows, 1..PINN_MAX_WINDOWS */
    int residual_scaling;  /* 0/1: physics residual scaled per component by the RMS
                              of f over the reference data instead of s_y */
    int grad_balance;      /* 0/1: in the physics phase, rescale lambda_physics so that
                              its gradient norm matches the data term's (moving average) */
    int lbfgs_history;     /* L-BFGS memory m, 1..1000 */
    uint64_t seed;         /* initialisation and collocation sampling */
    int threads;           /* informational: the caller sets the BLAS thread count */
    long progress_every;   /* progress hook every K epochs/iterations (0: phase ends only) */
    long checkpoint_every; /* checkpoint hook every K epochs/iterations (0: never,
                              except on cancellation) */
} pinn_config;

/* Names of the presets: "paper", "accurate"; NULL-terminated. */
extern const char *const pinn_preset_names[];

/* Fill *cfg with the named preset. Returns 0, or -1 for an unknown name
** (then *cfg is untouched). pinn_config_default is the "paper" preset. */
int pinn_config_preset(const char *name, pinn_config *cfg);
void pinn_config_default(pinn_config *cfg);

/* Check every field. Returns NULL when *cfg is valid, else the field name
** (as in pinn_config) of the first bad one, with a static description of
** the constraint in *why (if not NULL). server/spec.c reports it. */
const char *pinn_config_validate(const pinn_config *cfg, const char **why);

/* The reference trajectory to train on (sim_result's layout). Borrowed:
** pinn_train copies what it keeps. */
typedef struct pinn_data {
    pendulum_params params;  /* the physics of the residual */
    double t0, t1;           /* span: collocation in [t0, t1], IC at t0 */
    double y0[PENDULUM_DIM]; /* initial state at t0 */
    size_t n;                /* samples, >= 2 */
    const double *t;         /* n increasing times in [t0, t1] */
    const double *y;         /* 4 columns of n: y[c * n + k] */
} pinn_data;

/* One time window of a model: a network and its normalisation. */
typedef struct pinn_window {
    double t_start, t_end;                        /* the window's span */
    double t0, y0[PENDULUM_DIM];                  /* anchor: the IC (hard or soft) of this window */
    double mu_t, s_t;                             /* time normalisation */
    double mu_y[PENDULUM_DIM], s_y[PENDULUM_DIM]; /* state normalisation */
    mlp net;                                      /* n_in = 1 + 2 n_freq inputs, 4 outputs */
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

/* What the progress and checkpoint hooks see. */
typedef struct pinn_progress {
    pinn_phase phase;
    int window, n_windows; /* current window (0-based) and count */
    long epoch;            /* epochs / iterations done in this phase and window
                              (epochs_total once L-BFGS has stopped early) */
    long epochs_total;     /* planned for this phase */
    double loss;           /* weighted total of the last evaluation */
    double loss_data, loss_physics, loss_ic;
    double lambda_physics; /* effective (changes with grad_balance) */
    double lr;             /* current AdamW lr (the last step length for lbfgs) */
} pinn_progress;

/* Return 0 to continue; non-zero stops training with PINN_CANCELLED. */
typedef int (*pinn_progress_fn)(const pinn_progress *p, void *ctx);
/* A complete training state (resumable with pinn_train). The buffer is
** borrowed for the duration of the call. Return 0, or non-zero to stop. */
typedef int (*pinn_checkpoint_fn)(const unsigned char *state, size_t len, const pinn_progress *p,
                                  void *ctx);

typedef struct pinn_hooks {
    pinn_progress_fn progress; /* may be NULL */
    void *progress_ctx;
    pinn_checkpoint_fn checkpoint; /* may be NULL */
    void *checkpoint_ctx;
    const atomic_int *cancel; /* may be NULL; non-zero stops at the next epoch,
                                 after one last checkpoint hook call */
} pinn_hooks;

/* Per-phase figures of one pinn_train call (summed over windows; after a
** resume only the work done in this call). */
typedef struct pinn_report {
    long epochs[PINN_N_PHASES];      /* epochs (lbfgs: iterations) run */
    double seconds[PINN_N_PHASES];   /* wall time (CLOCK_MONOTONIC) */
    long evaluations[PINN_N_PHASES]; /* loss+gradient evaluations */
    pinn_progress last;              /* the state when training ended */
} pinn_report;

/* Train. hooks may be NULL. resume (resume_len bytes, may be NULL) is a
** checkpoint from an earlier call with the same data and config (progress
** and checkpoint intervals and threads may differ); training continues from
** it exactly. report may be NULL. err (err_size bytes, may be NULL) gets a
** message on failure. On PINN_OK *out is a new model (pinn_model_free);
** otherwise *out is NULL. */
pinn_status pinn_train(const pinn_data *data, const pinn_config *cfg, const pinn_hooks *hooks,
                       const unsigned char *resume, size_t resume_len, pinn_model **out,
                       pinn_report *report, char *err, size_t err_size);

/* The model as it stands in a checkpoint of a run on *data with *cfg:
** windows 0..k, the current window k as trained so far (a preview; also
** how the accuracy script measures the "paper" preset after each phase, by
** checkpointing at the phase ends). On PINN_OK *out is a new model. */
pinn_status pinn_checkpoint_model(const pinn_data *data, const pinn_config *cfg,
                                  const unsigned char *state, size_t len, pinn_model **out,
                                  char *err, size_t err_size);

/* ---- Loss and gradient of one batch (for tests and reference drivers;
** training uses the same code with persistent scratch). */

/* Everything the loss needs besides the network. Pointers are borrowed. */
typedef struct pinn_batch {
    const pendulum_params *params;
    double mu_t, s_t;
    double mu_y[PENDULUM_DIM], s_y[PENDULUM_DIM];
    double r_scale[PENDULUM_DIM]; /* physics residual divisors; 0 entries mean s_y */
    double t0, y0[PENDULUM_DIM];  /* IC (and hard-IC anchor) */
    int hard_ic;
    int n_freq;         /* time features: net inputs are 1 + 2 n_freq */
    const double *freq; /* n_freq angular frequencies (rad/s) */
    size_t n_data;
    const double *t_data; /* n_data times */
    const double *y_data; /* 4 columns of n_data, physical units */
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

#endif
