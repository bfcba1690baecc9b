/*
** pinn_train.h: training runs: pinn_train (from scratch or from a
** checkpoint) with its hooks (progress, checkpoints, cancellation) and
** report, and pinn_checkpoint_model (the model inside a checkpoint).
**
** The windows are trained in order, each through its phases (pinn_wtrain.h
** describes them). The same data, config and seed (and BLAS thread count)
** give the same arithmetic, and a run resumed from a checkpoint repeats
** the arithmetic of one that never stopped (pinn.h says when that gives
** the same bits).
*/
#ifndef PINN_TRAIN_H
#define PINN_TRAIN_H

#include <stdatomic.h>
#include <stddef.h>

#include "pinn_config.h"
#include "pinn_model.h"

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
