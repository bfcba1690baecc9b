/*
** fit.h: weighted nonlinear least squares for the pendulum's physical
** parameters, with honest error bars.
**
** One parameter set is fitted to one or several runs (sensor logs): each
** run has its own times (irregular, with gaps), any subset of the observed
** components x, theta, v, omega (NaN marks a missing sample) and its own
** start state, any components of which may be free. The residual of an
** observed sample is (model - observation) / sigma of its component.
**
** Two layers:
**   fit_lm_solve  the engine: Levenberg-Marquardt on any residual callback
**                 that returns its Jacobian (Nielsen's damping update on
**                 Moré's scaled problem, the step from one SVD of the
**                 column-scaled Jacobian per iteration (LAPACK dgesvd),
**                 box bounds by keeping the iterates strictly inside), then
**                 the covariance (J^T J)^-1 from the SVD with a rank test.
**   fit_solve     the pendulum problem on top of it: the Jacobian comes
**                 from the forward sensitivities (sens.h), never from
**                 finite differences.
** plus fit_structural_check, which tells from the request alone which free
** values no data can determine (k1 + k2, the common scale of masses,
** springs, dampings and force).
**
** Conventions follow SciPy: cost = 0.5 sum r^2; with absolute_sigma = 0 the
** covariance is scaled by chi2_reduced = 2 cost / (m - n), as curve_fit
** does. Tuned for small problems (n up to a few dozen free values, m up to
** ~1e5 residuals); dominated by the sensitivity solves. Pure computation:
** the results are allocated and owned by the fit_result.
*/
#ifndef FIT_H
#define FIT_H

#include <stdatomic.h>
#include <stddef.h>

#include "pendulum.h"
#include "sens.h"

#define FIT_NAME_MAX 32

typedef enum {
    FIT_SUCCESS = 0, /* converged (the message says by which criterion) */
    FIT_MAX_ITER,    /* max_iter Jacobians without convergence */
    FIT_NO_PROGRESS, /* no trial step reduced the cost, and the steps did not shrink to xtol */
    FIT_DIVERGED,    /* the model failed (solver failure, non-finite residuals) at every trial */
    FIT_BAD_START,   /* the model cannot be evaluated at the start values */
    FIT_CANCELLED,   /* the cancel flag was set */
    FIT_BAD_INPUT,   /* invalid problem (the message says what) */
    FIT_NO_MEMORY
} fit_status;

/* "success", "max_iter", "no_progress", "diverged", "bad_start", "cancelled",
** "bad_input", "no_memory"; "?" otherwise. */
const char *fit_status_name(fit_status s);

/* Called after every accepted step with the iteration count and the cost. */
typedef void (*fit_progress_fn)(int iteration, double cost, void *ctx);

typedef struct fit_hooks {
    fit_progress_fn progress; /* may be NULL */
    void *progress_ctx;
    const atomic_int *cancel; /* may be NULL; non-zero stops before the next iteration */
} fit_hooks;

typedef struct fit_options {
    int max_iter;     /* most iterations (Jacobian factorizations); default 200 */
    double ftol;      /* relative cost reduction (actual and predicted); default 1e-10 */
    double xtol;      /* relative scaled step; default 1e-10 */
    double gtol;      /* max cosine between a column of J and r; default 1e-10 */
    double rank_rtol; /* singular values <= rank_rtol * s_max count as zero; 0 selects
                         max(m, n) eps for fit_lm_solve and max(max(m, n) eps, 100 rtol)
                         for fit_solve, whose Jacobian is only as exact as the ODE */
    sens_options ode; /* the integration of fit_solve (dop853, rtol 1e-10, atol 1e-12) */
} fit_options;

void fit_options_default(fit_options *o);

typedef struct fit_result {
    fit_status status;
    char message[256];
    int n;             /* free values */
    size_t m;          /* residuals (observed samples) */
    double *estimate;  /* n: the values at the end (best so far when not converged) */
    double *std_error; /* n: sqrt(diag cov); +INF for a value that is not identifiable */
    double *cov;       /* n x n, row-major; NaN in the rows and columns of such values */
    double *corr;      /* n x n correlation, likewise */
    double *singular;  /* n singular values of the column-scaled weighted Jacobian, descending */
    double *residuals; /* m weighted residuals at the estimate */
    unsigned char *unidentified; /* n flags: in a null-space direction or structurally */
    double cost;                 /* 0.5 sum of squared weighted residuals */
    double chi2_reduced;         /* 2 cost / (m - n); NaN when m == n */
    int iterations, nfev, njev;  /* every evaluation brings its Jacobian: nfev == njev */
    int rank, identifiable;      /* identifiable: rank == n and no structural flag */
    /* fit_solve only (zero / NULL from fit_lm_solve): */
    char (*names)[FIT_NAME_MAX];  /* n names: "k1", "y0.theta" (one run) or "run0.y0.theta" */
    char unidentified_names[256]; /* ", "-separated names of the flagged values; "" if none */
    pendulum_params params;       /* all 10 parameters: fitted or fixed */
    double *y0;                   /* 4 per run: the fitted (or fixed) start states */
    double rms[PENDULUM_DIM];     /* unweighted residual RMS per component; NaN if unobserved */
    size_t n_obs[PENDULUM_DIM];   /* observed samples per component */
} fit_result;

/* Frees the arrays and zeroes the pointers; the struct is the caller's. */
void fit_result_free(fit_result *r);

/* ---- The engine ---------------------------------------------------------- */

/* Residuals r (m values) and Jacobian J (m x n, column-major:
** J[j * m + i] = d r_i / d x_j) at x. Return 0, or non-zero when the model
** cannot be evaluated at x (the trial step is then rejected). */
typedef int (*fit_eval_fn)(const double *x, double *r, double *J, void *ctx);

typedef struct fit_lm_problem {
    size_t m;            /* residuals, >= n */
    int n;               /* unknowns, >= 1 */
    fit_eval_fn eval;    /* called with arrays of the engine's */
    void *ctx;           /* passed to eval */
    const double *lower; /* n bounds or NULL (unbounded); -INFINITY allowed */
    const double *upper; /* n bounds or NULL; +INFINITY allowed */
    int absolute_sigma;  /* 0: scale the covariance by chi2_reduced */
} fit_lm_problem;

/* Minimise 0.5 |r(x)|^2 from x0 (n values, inside the bounds). A component
** that a step would take out of its box stops 90% of the way to the bound,
** so the iterates stay strictly inside (a positive parameter stays
** positive). Returns r->status and fills *r (fit_result_free it, whatever
** the status). hooks and opt may be NULL; every pointer is borrowed. */
fit_status fit_lm_solve(const fit_lm_problem *pb, const double *x0, const fit_options *opt,
                        const fit_hooks *hooks, fit_result *r);

/* ---- The pendulum problem ------------------------------------------------ */

typedef struct fit_run {
    double t0;                       /* start time; t0 <= t[0] < t[n-1] */
    double y0[PENDULUM_DIM];         /* start state: start values of free components */
    int y0_free[PENDULUM_DIM];       /* non-zero: the component is fitted */
    size_t n;                        /* samples */
    const double *t;                 /* n strictly increasing times; borrowed */
    const double *obs[PENDULUM_DIM]; /* n values each (NaN: missing), NULL: not observed */
} fit_run;

typedef struct fit_problem {
    pendulum_params params;      /* start values of the free parameters, values of the others */
    int param_free[10];          /* non-zero: fitted (pendulum_param_names order) */
    double lower[10], upper[10]; /* bounds of the free parameters */
    double sigma[PENDULUM_DIM];  /* per component; 0 means 1 when absolute_sigma is 0 */
    int absolute_sigma;          /* 1: sigma is the known noise level (every observed
                                    component needs sigma > 0); 0: sigma is a relative
                                    weight and the covariance is scaled by chi2_reduced */
    size_t n_runs;
    const fit_run *runs; /* n_runs, borrowed */
} fit_problem;

/* Standard parameters, nothing free, the physical bounds ([0, inf) except
** F0 in (-inf, inf)), sigma unknown (0, absolute_sigma 0), no runs. */
void fit_problem_init(fit_problem *pb);

/* The free values that no data can determine, from the problem alone:
** k1 and k2 both free (they enter only as k1 + k2); the common scale of
** M, m, K = k1 + k2, c_x, c_theta and F0 when M and m are free, a spring
** is free (or both are zero) and each of c_x, c_theta, F0 is free or zero
** (scaling them all by one factor leaves the equations of motion
** unchanged, so only ratios are determined: fix one, e.g. M); Omega free
** with F0 fixed at 0; start-state components of a run without observations.
** flags (n free values, in fit_result order, may be NULL) gets 1 for each
** such value; why (why_size bytes, may be NULL) a sentence naming them.
** Returns the number of flagged values. */
int fit_structural_check(const fit_problem *pb, unsigned char *flags, char *why, size_t why_size);

/* Number of free values of a problem: free parameters, then each run's
** free start-state components; the order of fit_result's arrays. */
int fit_problem_nfree(const fit_problem *pb);

/* Fit. Validates *pb (FIT_BAD_INPUT with a message naming the field), runs
** fit_lm_solve with the sensitivity Jacobian and fills the pendulum fields
** of *r. Returns r->status; fit_result_free *r whatever the status. opt and
** hooks may be NULL; every pointer is borrowed. */
fit_status fit_solve(const fit_problem *pb, const fit_options *opt, const fit_hooks *hooks,
                     fit_result *r);

#endif
