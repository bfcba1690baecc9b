/*
** pinn.h: the physics-informed neural network trainer for the pendulum.
**
** Given a reference trajectory (the RK45 run of a simulation spec) and a
** training configuration, pinn_train fits networks N(tau) whose output is
** the z-scored state, with the loss of docs/MODEL.md:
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
#include "pinn_config.h"
#include "pinn_loss.h"
#include "pinn_model.h"
#include "pinn_norm.h"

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

#endif
