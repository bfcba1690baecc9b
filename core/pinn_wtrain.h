/*
** pinn_wtrain.h: the training of one time window, for pinn_train.c and
** pinn_ckpt.c (not part of the public API).
**
** A window's training depends only on the reference data, the config and
** its own state: its slice of the data (anchored at the reference state at
** its left edge), its network, AdamW and L-BFGS state, collocation,
** scratch and position in the random stream all live in one pinn_wtrain.
** pinn_wtrain_advance runs up to K epochs of the current phase and
** returns; the caller (pinn_train.c) calls the hooks in between. Nothing
** here calls a hook or formats a message, so windows could advance side by
** side.
**
** Phases, in order: "pretrain" (AdamW on L_data), "physics" (AdamW on the
** total, collocation resampled every epoch, stratified-random), "lbfgs"
** (full-batch L-BFGS with strong-Wolfe line search on the total, with one
** fixed collocation set).
*/
#ifndef PINN_WTRAIN_H
#define PINN_WTRAIN_H

#include <stdatomic.h>
#include <stddef.h>

#include "adamw.h"
#include "lbfgs.h"
#include "mlp.h"
#include "pinn_config.h"
#include "pinn_loss.h"
#include "pinn_norm.h"

/* Window w's share of the reference data: samples [e_w, e_{w+1}] with
** e_w = round(w (n - 1) / W) (neighbours share their edge sample), its
** span, and its normalisation anchored at (t0, y0) for window 0 and at the
** reference state at its left edge for the others. */
typedef struct pinn_slice {
    size_t k0, nd;                /* first sample, samples */
    double t_start, t_end;        /* the window's span */
    pinn_norm norm;               /* anchor and z-scores of the samples */
    double r_scale[PENDULUM_DIM]; /* RMS of f over the samples (residual_scaling), else 0 */
    double *t, *y;                /* owned copies: nd times, 4 x nd states */
} pinn_slice;

/* Window w of the run of *c on *d into *s. Returns 0, or -1 on no memory
** (then *s is empty). */
int pinn_slice_init(pinn_slice *s, const pinn_data *d, const pinn_config *c, int w);
void pinn_slice_free(pinn_slice *s); /* *s becomes empty; an empty slice is fine */

/* One window's training state. The fields marked (ckpt) are what a
** checkpoint holds; the rest is rebuilt by pinn_wtrain_begin. */
typedef struct pinn_wtrain {
    /* the run (borrowed) */
    const pinn_data *data;
    const pinn_config *cfg;
    int n_freq;
    const double *freq; /* n_freq time-feature frequencies */
    size_t n_params;
    /* position and optimiser state (ckpt) */
    int window, phase; /* phase PINN_N_PHASES: all phases of the window have run */
    long epoch;        /* epochs (iterations) done in this phase */
    mlp_rng rng;       /* the window's initialisation and collocation draws */
    double lam_p;      /* effective lambda_physics (grad_balance changes it) */
    pinn_losses last;  /* the last evaluation (kept across windows until the next) */
    double last_lr;    /* the last AdamW lr, or L-BFGS step length */
    mlp net;
    adamw opt;
    lbfgs *lb;     /* lbfgs phase only */
    double *lb_x;  /* its iterate */
    double *lb_tc; /* its fixed collocation */
    int lb_active; /* lbfgs_begin has run in this phase */
    /* the window's problem and scratch */
    pinn_slice slice;
    pinn_batch batch;
    pinn_eval *ev;
    double *tc;   /* collocation times of an AdamW epoch */
    double *grad; /* n_params */
    /* a warm start: the weights window w->window starts from (borrowed, n_params),
       NULL for Glorot draws; set by pinn_train before pinn_wtrain_fresh */
    const double *init;
    /* work done, for pinn_report (summed over the windows this slot trained) */
    long epochs[PINN_N_PHASES], evaluations[PINN_N_PHASES];
    double seconds[PINN_N_PHASES];
} pinn_wtrain;

/* The state of a run of *c (valid) on *d with the n_freq features freq
** (borrowed) and networks of sizes[0..n_layers]: net, optimiser, scratch
** allocated, the random stream seeded, position window 0, pretrain,
** epoch 0. Returns 0, or -1 on no memory (pinn_wtrain_free is still due). */
int pinn_wtrain_init(pinn_wtrain *w, const pinn_data *d, const pinn_config *c, int n_freq,
                     const double *freq, int n_layers, const int *sizes);
void pinn_wtrain_free(pinn_wtrain *w);

/* Set up window w->window's problem (slice, batch, evaluator). Returns
** PINN_OK or PINN_ENOMEM. */
pinn_status pinn_wtrain_begin(pinn_wtrain *w);

/* A fresh start of window w->window: its own generator seeded from the
** config's seed and the window index (so that windows can train in any
** order or side by side), Glorot weights drawn from it (then replaced by
** w->init when set: the draws still advance the generator, so the
** collocation stream is the same as a cold start's), AdamW state cleared,
** lambda_physics back to the config's. */
void pinn_wtrain_fresh(pinn_wtrain *w);

/* End of a phase: AdamW state cleared, L-BFGS state dropped. */
void pinn_wtrain_end_phase(pinn_wtrain *w);

/* Run up to max_epochs (>= 1) epochs (L-BFGS iterations) of the current
** phase, stopping early at the end of the phase; an L-BFGS phase that
** converges or stalls ends with epoch = its total. cancel (may be NULL)
** is read before each epoch. Returns PINN_OK; PINN_CANCELLED when *cancel
** was set (before the epoch it would have run: the state is consistent
** and checkpointable); PINN_EDIVERGED (a non-finite loss: in an AdamW
** phase at epoch w->epoch, in the lbfgs phase at its start); PINN_ENOMEM. */
pinn_status pinn_wtrain_advance(pinn_wtrain *w, long max_epochs, const atomic_int *cancel);

/* Allocate the L-BFGS state (for pinn_ckpt_decode, which restores it).
** Returns 0 or -1 on no memory. */
int pinn_wtrain_lbfgs_alloc(pinn_wtrain *w);

#endif
