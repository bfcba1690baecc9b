/*
** pinn_train.h: training runs: pinn_train (from scratch or from a
** checkpoint) with its hooks (progress, checkpoints, cancellation) and
** report, and pinn_checkpoint_model (the model inside a checkpoint).
**
** Windows are independent once their start states are known (each is
** anchored at the reference state at its left edge), so up to
** cfg->threads of them train side by side, in rounds: each window in
** training advances on its own to the next epoch where one of its hooks
** may be due (hooks->parallel runs the advances, one task per window),
** then the hooks run here, serially, in window order. Each window draws
** from its own generator, so the same data, config and seed give the same
** model whatever the thread count (and BLAS thread count, for the one
** network of a one-window run), and a run resumed from a checkpoint
** repeats the arithmetic of one that never stopped.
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
    long work_done;        /* epochs and iterations done over every window and phase
                              (a phase that stopped early counts whole) */
    long work_total;       /* planned over every window and phase */
    int in_training;       /* windows in training now (side by side) */
    int windows_done;      /* windows finished (their weights final) */
} pinn_progress;

/* Return 0 to continue; non-zero stops training with PINN_CANCELLED. */
typedef int (*pinn_progress_fn)(const pinn_progress *p, void *ctx);
/* A complete training state (resumable with pinn_train). The buffer is
** borrowed for the duration of the call. Return 0, or non-zero to stop. */
typedef int (*pinn_checkpoint_fn)(const unsigned char *state, size_t len, const pinn_progress *p,
                                  void *ctx);

/* Whether a checkpoint is due now (non-zero: encode the state and call the
** checkpoint hook). Asked every checkpoint_every epochs, so that a state of
** tens of megabytes is built only when it will be kept. */
typedef int (*pinn_checkpoint_due_fn)(const pinn_progress *p, void *ctx);

/* One task of a round: the advance of the i-th window in training. */
typedef void (*pinn_task_fn)(void *arg, int i);
/* Run task(arg, i) for every i in [0, n) and return when all have
** returned. The tasks touch disjoint state; any thread may run any task. */
typedef void (*pinn_parallel_fn)(void *ctx, int n, pinn_task_fn task, void *arg);

typedef struct pinn_hooks {
    pinn_progress_fn progress; /* may be NULL */
    void *progress_ctx;
    pinn_checkpoint_fn checkpoint; /* may be NULL */
    void *checkpoint_ctx;
    const atomic_int *cancel;              /* may be NULL; non-zero stops at the next epoch,
                                              after one last checkpoint hook call */
    pinn_checkpoint_due_fn checkpoint_due; /* may be NULL: always due; gets checkpoint_ctx */
    pinn_parallel_fn parallel;             /* may be NULL: one window at a time, in the caller */
    void *parallel_ctx;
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

/* A warm start: pinn_train with every window starting from the weights of
** the same window of init (borrowed for the call) instead of Glorot draws;
** init NULL is pinn_train. init must have the architecture cfg gives
** (pinn_init_check; else PINN_EINVAL); its physics, spans and
** normalisation may differ (the weights are taken as they are, in network
** units). A resume must pass the same init: a checkpoint does not record
** it, and windows not started yet start from it. */
pinn_status pinn_train_from(const pinn_data *data, const pinn_config *cfg, const pinn_hooks *hooks,
                            const pinn_model *init, const unsigned char *resume, size_t resume_len,
                            pinn_model **out, pinn_report *report, char *err, size_t err_size);

/* NULL when init's networks fit a run of *cfg on physics *p (the same
** windows, hidden layers, width, time features and hard_ic); else a
** message (in why[size]) naming the first mismatch, e.g. "width 16 is not
** 32". */
const char *pinn_init_check(const pinn_model *init, const pinn_config *cfg,
                            const pendulum_params *p, char *why, size_t size);

/* The model as it stands in a checkpoint of a run on *data with *cfg:
** windows 0..k, the current window k as trained so far (a preview; also
** how the accuracy script measures the "paper" preset after each phase, by
** checkpointing at the phase ends). On PINN_OK *out is a new model. */
pinn_status pinn_checkpoint_model(const pinn_data *data, const pinn_config *cfg,
                                  const unsigned char *state, size_t len, pinn_model **out,
                                  char *err, size_t err_size);

/* pinn_checkpoint_model of only the finished windows at the start (0..k-1,
** all finished): what a model still in training can answer for (partial
** predictions). PINN_EBADRESUME with a sentence in err when window 0 has
** not finished, or the state is not a checkpoint of *data and *cfg. */
pinn_status pinn_checkpoint_finished(const pinn_data *data, const pinn_config *cfg,
                                     const unsigned char *state, size_t len, pinn_model **out,
                                     char *err, size_t err_size);

#endif
