/*
** pinn_inv.h: parameter identification with a PINN (the inverse problem):
** a network per time window and the free physical parameters trained
** together on measured data (docs/PINN.md, "Fits").
**
** The joint vector of one ensemble member is [the weights of every window,
** the free parameters], the positive ones (every parameter that must be
** >= 0 and starts above 0) as logarithms. Its loss is
**
**   L = L_data + lambda_physics L_physics + lambda_continuity L_cont
**       + lambda_ic L_ic
**
**   L_data    = kappa / N sum over observed samples ((y - y_obs) / sigma_c)^2,
**               kappa = min_c (sigma_c / s_c)^2, so that it is in the
**               z-units of the forward trainer (pinn_loss.h); only the
**               non-missing samples of observed components count
**   L_physics = pinn_loss.h's residual, averaged over the windows, with
**               the trainable parameters inside f(y, t; p)
**   L_cont    = mean over window boundaries and the 4 states of the
**               squared jump (z-units) between the two windows' values
**   L_ic      = mean over the fixed start-state components of
**               ((y(t0) - y0_c) / s_c)^2; the free ones are read off the
**               first window at t0 after training (the start state is unknown)
**
** Windows cannot train independently here (the parameters are shared, and
** measured data has no start state per window), so the continuity term
** ties them. Each term is pinn_loss's forward and backward (the window's
** boundary times are zero-weight data columns whose outputs the continuity
** and IC terms read), summed in window order: the result is the same for
** any thread count. Training is AdamW (a data-only warm-up, then the
** total) and L-BFGS on the joint vector. Several seeds give an ensemble:
** their mean is the estimate and their sample standard deviation the
** spread (a seed-to-seed spread, not a statistical standard error).
**
** Pure computation; hooks->parallel runs the members side by side.
*/
#ifndef PINN_INV_H
#define PINN_INV_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "fit.h"
#include "pinn_config.h"
#include "pinn_model.h"
#include "pinn_train.h"

#define PINN_INV_MAX_SEEDS 16
/* A fit whose best member ends with a physics or continuity loss above
** this (z-units; a converged fit reaches ~1e-6) has not found a solution
** of the equations: it ends PINN_EDIVERGED, never with its estimates. */
#define PINN_INV_MAX_PHYSICS 1e-3

/* The settings of a PINN fit (the "pinn" object of a fit request). */
typedef struct pinn_inv_config {
    int windows;              /* time windows over the span, 1..PINN_MAX_WINDOWS */
    int hidden_layers, width; /* per window's network (tanh) */
    int time_features;        /* harmonics of the start values' normal modes, as pinn_config */
    int n_collocation;        /* collocation points per window */
    long pretrain_epochs;     /* AdamW on L_data + continuity (+ IC), params frozen */
    long adam_epochs;         /* AdamW on the total, params trained */
    long lbfgs_iterations;    /* L-BFGS on the total */
    double lr;                /* AdamW learning rate */
    double lr_decay;          /* lr at the end of the AdamW phase / lr at its start */
    double lambda_physics, lambda_continuity, lambda_ic;
    int lbfgs_history;
    int seeds;     /* ensemble members, 1..PINN_INV_MAX_SEEDS */
    uint64_t seed; /* member s draws from seed + s */
} pinn_inv_config;

/* The defaults (those that meet the synthetic target of docs/PINN.md). */
void pinn_inv_config_default(pinn_inv_config *c);

/* The field table of pinn_inv_config, in pinn_config.h's form (offset is
** into pinn_inv_config, section "pinn"). Static; *n gets its length. */
const pinn_config_field *pinn_inv_fields(size_t *n);
double pinn_inv_field_get(const pinn_inv_config *c, const pinn_config_field *f);
void pinn_inv_field_set(pinn_inv_config *c, const pinn_config_field *f, double v);

/* NULL when *c is valid, else the bad field's name with the rule in why. */
const char *pinn_inv_config_validate(const pinn_inv_config *c, char *why, size_t size);

/* Called between rounds, serially: work done / planned (epochs and
** iterations summed over members) and the mean loss of the members. */
typedef void (*pinn_inv_progress_fn)(long done, long total, double loss, void *ctx);

typedef struct pinn_inv_hooks {
    pinn_inv_progress_fn progress; /* may be NULL */
    void *progress_ctx;
    const atomic_int *cancel;  /* may be NULL; non-zero stops after the round */
    pinn_parallel_fn parallel; /* may be NULL: one member at a time */
    void *parallel_ctx;
} pinn_inv_hooks;

typedef struct pinn_inv_result {
    pinn_status status;
    char message[256];
    int n, seeds;                /* free values (fit_result order), members */
    char (*names)[FIT_NAME_MAX]; /* n names, as fit_result's */
    double *value;               /* n: ensemble mean */
    double *spread;              /* n: sample std over members (0 with one) */
    double *member;              /* seeds x n: each member's values */
    double *member_loss;         /* seeds: final total loss */
    int best;                    /* member of lowest loss: the model */
    pinn_model *model;           /* owned: the best member's networks */
    pendulum_params params;      /* all 10 parameters, means for the free ones */
    double y0[PENDULUM_DIM];     /* start state: means for the free components */
    double rms[PENDULUM_DIM];    /* best member's data residual RMS; NaN unobserved */
    size_t n_obs[PENDULUM_DIM];  /* observed samples per component */
    double chi2_reduced;         /* best member: sum (r / sigma)^2 / (N - n) */
    double loss_data, loss_physics, loss_continuity, loss_ic; /* best member, unweighted */
    long epochs, iterations, evaluations; /* per member (AdamW epochs, L-BFGS iterations) */
} pinn_inv_result;

void pinn_inv_result_free(pinn_inv_result *r); /* arrays and model; the struct is the caller's */

/* Fit the free values of *pb (one run, fit.h's problem: the same request
** as the least-squares route) with *cfg. Bounds of *pb are checked on the
** result: an estimate outside them ends PINN_EDIVERGED, and so does a
** best member above PINN_INV_MAX_PHYSICS. Returns r->status
** (PINN_EINVAL with a message naming the field for a problem this route
** cannot fit, PINN_EDIVERGED for a non-finite loss, PINN_CANCELLED);
** pinn_inv_result_free *r whatever it is. */
pinn_status pinn_inv_fit(const fit_problem *pb, const pinn_inv_config *cfg,
                         const pinn_inv_hooks *hooks, pinn_inv_result *r);

/* ---- for tests: one member's loss at a joint vector */

typedef struct pinn_inv pinn_inv;

/* A member's problem for *pb and *cfg (member index s); NULL with a
** message on bad input or no memory. */
pinn_inv *pinn_inv_new(const fit_problem *pb, const pinn_inv_config *cfg, int s, char *err,
                       size_t err_size);
void pinn_inv_free(pinn_inv *v);
size_t pinn_inv_size(const pinn_inv *v); /* length of the joint vector */
double *pinn_inv_vector(pinn_inv *v);    /* the member's joint vector (initialised) */

/* The total (and its terms, if terms is not NULL: data, physics,
** continuity, ic) at x and its gradient g (may be NULL). Returns 0, or -1
** when the loss is not finite. */
int pinn_inv_loss(pinn_inv *v, const double *x, double *total, double terms[4], double *g);

#endif
