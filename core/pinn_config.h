/*
** pinn_config.h: what a training run is given: its hyper-parameters (with
** the two presets and their validation) and the reference trajectory, and
** the hashes that tie a checkpoint to both.
**
** Part of the PINN trainer (pinn.h is the umbrella header). The config is
** a plain struct of numbers so that server/spec.c can fill and report it
** field by field; everything that reads it trusts pinn_config_validate.
*/
#ifndef PINN_CONFIG_H
#define PINN_CONFIG_H

#include <stddef.h>
#include <stdint.h>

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
** spec of `pendulumd train` and POST /v1/models (network.* and training.*,
** see README.md and docs/API.md). */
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
    int threads;           /* windows trained side by side (pinn_hooks.parallel), or the
                              BLAS threads the caller gives a one-window run; 0: as
                              many as the caller has (pinn_train itself takes 0 as 1).
                              The model does not depend on it. */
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

/* ---- for the other pinn_ files */

/* Epochs (iterations for PINN_LBFGS) that phase p runs under *cfg. */
long pinn_config_phase_epochs(const pinn_config *cfg, int p);

/* The time-feature frequencies of *cfg on the physics *p into freq
** (PINN_MAX_FREQ entries): k w_m for k = 1..time_features and both normal
** modes, a zero mode frequency (from a zero stiffness) skipped. Returns
** how many. */
int pinn_config_features(const pinn_config *cfg, const pendulum_params *p, double *freq);

/* NULL when *d can be trained on with the (valid) *cfg, else a static
** sentence saying what is wrong. */
const char *pinn_data_validate(const pinn_data *d, const pinn_config *cfg);

/* FNV-1a hashes that a checkpoint stores and a resume compares: of every
** config field that changes the computation (not the hook intervals nor
** the informational thread count), and of the reference data. */
uint64_t pinn_config_hash(const pinn_config *cfg);
uint64_t pinn_data_hash(const pinn_data *d);

#endif
