/*
** fits.h: least-squares parameter fits of the pendulum to measured data,
** the work behind POST /v1/fits and `pendulumd fit`.
**
** A fit request (spec_parse_fit) and its runs (datasets) become one
** fit_problem (core/fit.h: Levenberg-Marquardt on forward sensitivities);
** its outcome becomes one result document (estimates with standard errors
** and 95% intervals, correlation, cost, residual RMS, identifiability and
** warnings) and, on request, the residual arrays. The daemon and the
** command line render through the same functions, so they print the same
** document.
**
** In the daemon a fit is a job of the training worker pool: jobs.c claims
** queued fits (store_fit_claim) and hands each to fits_run, which writes
** progress, the best-fit simulation and the outcome through the worker's
** connection. A fit stopped by the shutdown goes back to the queue and
** starts again after a restart (fits are short: no checkpoints).
*/
#ifndef FITS_H
#define FITS_H

#include <jansson.h>
#include <stdatomic.h>

#include "fit.h"
#include "fits_pinn.h"
#include "log.h"
#include "spec.h"
#include "store.h"

/* The dataset view of a stored row (with arrays): arrays borrowed from r
** (do not spec_dataset_free d), sigma parsed from its JSON. */
void fits_dataset_view(const store_dataset *r, spec_dataset *d);

/* {"x": 0.001, ...}: the sigma of the measured columns that have one. */
json_t *fits_sigma_json(const double *sigma);

/* What fits_solve produced: the engine's result and the documents. */
typedef struct fits_outcome {
    fit_result res;    /* fit_result_free'd by fits_outcome_free */
    json_t *result;    /* the result document (owned), NULL on failure */
    json_t *residuals; /* {"runs": [{"t", "x", ...}]} (owned) */
    int ok;            /* the fit succeeded: result and residuals are set */
    char error[512];   /* why it failed, when !ok */
} fits_outcome;

void fits_outcome_free(fits_outcome *o);

/* Fit f to its runs ds[f->n_runs] (borrowed) with hooks (may be NULL).
** Fills *o (fits_outcome_free it whatever the result). Returns the
** engine's status (FIT_BAD_INPUT with o->error for a problem it refused). */
fit_status fits_solve(const spec_fit *f, const spec_dataset *const *ds, const fit_hooks *hooks,
                      fits_outcome *o);

/* The PINN route ("method": "pinn") of f on its run ds[0] (borrowed), the
** problem built as for fits_solve, with hooks (may be NULL). Fills *o
** (fits_pinn_outcome_free it whatever the result); returns the engine's
** status. */
pinn_status fits_solve_pinn(const spec_fit *f, const spec_dataset *const *ds,
                            const pinn_inv_hooks *hooks, fits_pinn_outcome *o);

/* The best-fit trajectory of run r as a simulation spec over its span
** (1001 points, or n when the run has more: at most max_points). */
void fits_simulation_spec(const spec_fit *f, const fit_result *res, const spec_dataset *d, int r,
                          size_t max_points, sim_spec *out);

/* Run claimed fit job (its spec re-read and datasets loaded through s) to
** its end: succeeded, failed, cancelled, or back in the queue when cancel
** was set by the shutdown rather than by a user. threads: the job's share
** of the training threads (a PINN fit trains its ensemble members side by
** side on up to that many; least squares uses one). */
void fits_run(store *s, const store_fit *job, atomic_int *cancel, const spec_limits *lim,
              const logger *log, int threads);

#endif
