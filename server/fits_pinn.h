/*
** fits_pinn.h: the documents of the PINN route of fits ("method": "pinn",
** core/pinn_inv.h), beside fits.h's least-squares ones.
**
** The estimates of this route are an ensemble's: "value" is the mean over
** the members (trainings from different seeds), "spread" their sample
** standard deviation, "stderr" and "ci95" null: a seed-to-seed spread
** measures the optimiser, not the noise of the data, so it is not
** presented as a standard error (docs/API.md). The network of the member
** with the lowest loss becomes a normal model (fits.c stores it and sets
** "model_id"), so that predict, compare and export work on it.
*/
#ifndef FITS_PINN_H
#define FITS_PINN_H

#include <jansson.h>

#include "fit.h"
#include "pinn_inv.h"

/* What fits_pinn_solve produced. */
typedef struct fits_pinn_outcome {
    pinn_inv_result res; /* pinn_inv_result_free'd by fits_pinn_outcome_free */
    json_t *result;      /* the result document (owned), NULL on failure */
    json_t *residuals;   /* {"runs": [{"t", "x", ...}]}: model - data (owned) */
    int ok;              /* succeeded: result and residuals are set */
    char error[512];     /* why it failed, when !ok */
} fits_pinn_outcome;

void fits_pinn_outcome_free(fits_pinn_outcome *o);

/* Fit *pb (fits.c's problem of the request, one run) with *cfg and hooks
** (may be NULL). Fills *o (fits_pinn_outcome_free it whatever the result); returns the
** engine's status. */
pinn_status fits_pinn_solve(const fit_problem *pb, const pinn_inv_config *cfg,
                            const pinn_inv_hooks *hooks, fits_pinn_outcome *o);

/* The stored model's spec document: its source (this fit) and shape. */
json_t *fits_pinn_model_spec(const char *fit_id, const pinn_model *m);

#endif
