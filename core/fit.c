/*
** fit.c: Levenberg-Marquardt with an SVD step and an SVD covariance, and
** the pendulum's least-squares problem (residuals and sensitivity Jacobian
** over several runs with missing samples) on top of it.
**
** The engine follows Moré's scaled LM (scaling D = running maximum of the
** column norms of J) with Nielsen's damping update: lambda shrinks by
** max(1/3, 1 - (2 rho - 1)^3) after a step with gain ratio rho and doubles
** geometrically after a rejected one. One SVD of J D^-1 per iteration gives
** the step for every lambda tried in it. The problems are small (n of a
** few dozen at most) and every evaluation costs an ODE solve, so the linear
** algebra is never the bottleneck; robustness and honest covariances are
** what it is tuned for.
*/
#include "fit.h"

#include <assert.h>
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "msg.h"

/* LAPACK (OpenBLAS ships it), Fortran calling convention with the hidden
** lengths of the character arguments. */
void dgesvd_(const char *jobu, const char *jobvt, const int *m, const int *n, double *a,
             const int *lda, double *s, double *u, const int *ldu, double *vt, const int *ldvt,
             double *work, const int *lwork, int *info, size_t jobu_len, size_t jobvt_len);

#define LM_MAX_FAILS   20   /* consecutive failed evaluations before giving up */
#define LM_MAX_REJECTS 60   /* consecutive rejected steps before giving up */
#define LM_NULL_ENTRY  1e-3 /* a value is in a null direction if |v_j| exceeds this */

const char *fit_status_name(fit_status s)
{
    static const char *const names[] = {"success",   "max_iter",  "no_progress", "diverged",
                                        "bad_start", "cancelled", "bad_input",   "no_memory"};
    return (unsigned)s < sizeof names / sizeof names[0] ? names[s] : "?";
}

void fit_options_default(fit_options *o)
{
    o->max_iter = 200;
    o->ftol = 1e-10;
    o->xtol = 1e-10;
    o->gtol = 1e-10;
    o->rank_rtol = 0.0;
    sens_options_default(&o->ode);
}

void fit_result_free(fit_result *r)
{
    free(r->estimate);
    free(r->names);
    free(r->y0);
    r->estimate = r->std_error = r->cov = r->corr = r->singular = r->residuals = NULL;
    r->unidentified = NULL;
    r->names = NULL;
    r->y0 = NULL;
}

/* One block for the n- and m-sized arrays of the result. */
static int fit_result_alloc(fit_result *r, int n, size_t m)
{
    size_t nn = (size_t)n * (size_t)n, count = 3 * (size_t)n + 2 * nn + m;
    memset(r, 0, sizeof *r);
    r->n = n;
    r->m = m;
    r->estimate = calloc(count * sizeof(double) + (size_t)n, 1);
    if (!r->estimate) return -1;
    r->std_error = r->estimate + n;
    r->singular = r->std_error + n;
    r->cov = r->singular + n;
    r->corr = r->cov + nn;
    r->residuals = r->corr + nn;
    r->unidentified = (unsigned char *)(r->residuals + m);
    for (int q = 0; q < PENDULUM_DIM; q++) r->rms[q] = NAN;
    return 0;
}

/* ---- Engine workspace ------------------------------------------------------ */

typedef struct lm_work {
    size_t m;
    int n;
    double *x, *r, *J;      /* current point: residuals and Jacobian (column-major) */
    double *xt, *rt, *Jt;   /* trial point */
    double *D;              /* Moré's scaling */
    double *A, *U, *s, *VT; /* SVD of J diag(1/scale) */
    double *g, *p, *Jp;     /* U^T r, the step, J times the step taken */
    double *svd_work;
    int lwork;
    double cost;
    double *block; /* the one allocation behind the arrays (which lm_accept swaps) */
} lm_work;

static void lm_work_free(lm_work *w)
{
    free(w->block);
    free(w->svd_work);
}

/* Ask dgesvd for its workspace size; returns 0 or -1. */
static int lm_svd_query(lm_work *w)
{
    int m = (int)w->m, n = w->n, lwork = -1, info = 0;
    double size = 0.0;
    dgesvd_("S", "S", &m, &n, w->A, &m, w->s, w->U, &m, w->VT, &n, &size, &lwork, &info, 1, 1);
    if (info != 0 || !(size >= 1.0) || size > (double)INT_MAX) return -1;
    w->lwork = (int)size;
    w->svd_work = malloc((size_t)w->lwork * sizeof(double));
    return w->svd_work ? 0 : -1;
}

static int lm_work_alloc(lm_work *w, size_t m, int n)
{
    size_t un = (size_t)n, mn = m * un, total = 0;
    memset(w, 0, sizeof *w);
    w->m = m;
    w->n = n;
    /* The arrays, in the order they are carved out of one block. */
    double **slot[] = {&w->x,  &w->xt, &w->D, &w->s,  &w->g, &w->p, &w->r,
                       &w->rt, &w->Jp, &w->J, &w->Jt, &w->A, &w->U, &w->VT};
    const size_t len[] = {un, un, un, un, un, un, m, m, m, mn, mn, mn, mn, un * un};
    for (size_t i = 0; i < sizeof len / sizeof len[0]; i++) total += len[i];
    w->block = calloc(total, sizeof(double));
    if (!w->block) return -1;
    double *q = w->block;
    for (size_t i = 0; i < sizeof len / sizeof len[0]; i++) *slot[i] = q, q += len[i];
    if (lm_svd_query(w) != 0) return lm_work_free(w), -1;
    return 0;
}

/* ---- Linear algebra ------------------------------------------------------- */

static double lm_dot(const double *a, const double *b, size_t n)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

static double lm_norm(const double *a, size_t n) { return sqrt(lm_dot(a, a, n)); }

/* SVD of J diag(1/scale) into U, s, VT (zero scales count as 1). 0 or LAPACK's info. */
static int lm_svd(lm_work *w, const double *J, const double *scale)
{
    int m = (int)w->m, n = w->n, info = 0;
    for (int j = 0; j < n; j++) {
        double d = scale[j] > 0.0 ? 1.0 / scale[j] : 1.0;
        for (size_t i = 0; i < w->m; i++) w->A[(size_t)j * w->m + i] = J[(size_t)j * w->m + i] * d;
    }
    dgesvd_("S", "S", &m, &n, w->A, &m, w->s, w->U, &m, w->VT, &n, w->svd_work, &w->lwork, &info, 1,
            1);
    return info;
}

/* V(j, k) from the column-major VT. */
static double lm_v(const lm_work *w, int j, int k) { return w->VT[(size_t)j * w->n + k]; }

/* Column norms of the current J into out (n values). */
static void lm_column_norms(const lm_work *w, double *out)
{
    for (int j = 0; j < w->n; j++) out[j] = lm_norm(w->J + (size_t)j * w->m, w->m);
}

/* The largest cosine between a column of J and r (MINPACK's gnorm). */
static double lm_gnorm(const lm_work *w)
{
    double rn = lm_norm(w->r, w->m), g = 0.0;
    for (int j = 0; j < w->n; j++) {
        const double *Jj = w->J + (size_t)j * w->m;
        double cn = lm_norm(Jj, w->m);
        if (cn > 0.0 && rn > 0.0) g = fmax(g, fabs(lm_dot(Jj, w->r, w->m)) / (cn * rn));
    }
    return g;
}

/* ---- Iteration ----------------------------------------------------------- */

typedef struct lm_ctx {
    const fit_lm_problem *pb;
    const fit_options *opt;
    const fit_hooks *hooks;
    fit_result *res;
    lm_work w;
    double lambda, nu;
} lm_ctx;

/* A trial point: the damped step for lambda, kept strictly inside the box.
** Leaves the step actually taken in w->p and returns |D p|. */
static double lm_trial(lm_ctx *c)
{
    lm_work *w = &c->w;
    const double *lo = c->pb->lower, *hi = c->pb->upper;
    double dn = 0.0;
    for (int j = 0; j < w->n; j++) {
        double pj = 0.0;
        for (int k = 0; k < w->n; k++) {
            double sk = w->s[k];
            if (sk > 0.0) pj -= lm_v(w, j, k) * sk * w->g[k] / (sk * sk + c->lambda);
        }
        double xj = w->x[j], t = xj + pj / w->D[j];
        if (lo && t < lo[j]) t = xj + 0.9 * (lo[j] - xj);
        if (hi && t > hi[j]) t = xj + 0.9 * (hi[j] - xj);
        w->xt[j] = t;
        w->p[j] = t - xj;
        dn += (w->D[j] * w->p[j]) * (w->D[j] * w->p[j]);
    }
    return sqrt(dn);
}

/* Evaluate at w->xt into rt, Jt; 0 when the model gave finite values. */
static int lm_eval_trial(lm_ctx *c)
{
    lm_work *w = &c->w;
    c->res->nfev++;
    c->res->njev++;
    if (c->pb->eval(w->xt, w->rt, w->Jt, c->pb->ctx) != 0) return -1;
    for (size_t i = 0; i < w->m * (size_t)w->n; i++)
        if (!isfinite(w->Jt[i])) return -1;
    for (size_t i = 0; i < w->m; i++)
        if (!isfinite(w->rt[i])) return -1;
    return 0;
}

/* Predicted cost reduction of the step w->p under the linear model. */
static double lm_predicted(lm_work *w)
{
    memset(w->Jp, 0, w->m * sizeof *w->Jp);
    for (int j = 0; j < w->n; j++) {
        const double *Jj = w->J + (size_t)j * w->m;
        for (size_t i = 0; i < w->m; i++) w->Jp[i] += Jj[i] * w->p[j];
    }
    return -(lm_dot(w->r, w->Jp, w->m) + 0.5 * lm_dot(w->Jp, w->Jp, w->m));
}

static void lm_accept(lm_work *w, double cost)
{
    double *t;
    t = w->x, w->x = w->xt, w->xt = t;
    t = w->r, w->r = w->rt, w->rt = t;
    t = w->J, w->J = w->Jt, w->Jt = t;
    w->cost = cost;
}

static fit_status lm_done(lm_ctx *c, fit_status st, const char *why)
{
    msg_format(c->res->message, sizeof c->res->message, "%s", why);
    return st;
}

/* After an accepted step: converged by ftol or xtol? -1 when not. */
static int lm_converged(lm_ctx *c, double act, double pred, double cost_old, double dn, double xn)
{
    const fit_options *o = c->opt;
    if (fabs(act) <= o->ftol * cost_old && pred <= o->ftol * cost_old)
        return lm_done(c, FIT_SUCCESS, "converged: relative cost reduction below ftol");
    if (dn <= o->xtol * (xn + o->xtol))
        return lm_done(c, FIT_SUCCESS, "converged: relative step below xtol");
    return -1;
}

/* Try steps with growing lambda until one reduces the cost. Returns -1
** after an accepted step that did not converge, else the final status. */
static int lm_inner(lm_ctx *c)
{
    lm_work *w = &c->w;
    int fails = 0, failed = 0, rejects = 0;
    for (;;) {
        double dn = lm_trial(c), xn = 0.0;
        for (int j = 0; j < w->n; j++) xn += (w->D[j] * w->x[j]) * (w->D[j] * w->x[j]);
        xn = sqrt(xn);
        int ok = lm_eval_trial(c) == 0;
        double pred = lm_predicted(w);
        double cost_t = ok ? 0.5 * lm_dot(w->rt, w->rt, w->m) : INFINITY;
        double act = w->cost - cost_t;
        if (ok && pred > 0.0 && act > 1e-4 * pred) {
            double rho = act / pred, cost_old = w->cost, f = 2.0 * rho - 1.0;
            lm_accept(w, cost_t);
            c->lambda *= fmax(1.0 / 3.0, 1.0 - f * f * f);
            c->nu = 2.0;
            return lm_converged(c, act, pred, cost_old, dn, xn);
        }
        c->lambda *= c->nu;
        c->nu *= 2.0;
        fails = ok ? 0 : fails + 1;
        failed |= !ok;
        rejects++;
        /* A step that shrank to nothing is convergence only if the model
        ** could be evaluated on the way: otherwise the model fails around x. */
        if (fails >= LM_MAX_FAILS || (failed && rejects >= LM_MAX_REJECTS))
            return lm_done(c, FIT_DIVERGED, "the model failed at every trial step");
        if (ok && !failed && dn <= c->opt->xtol * (xn + c->opt->xtol))
            return lm_done(c, FIT_SUCCESS, "converged: relative step below xtol");
        if (rejects >= LM_MAX_REJECTS)
            return lm_done(c, FIT_NO_PROGRESS, "no step reduced the cost");
    }
}

static int lm_cancelled(const fit_hooks *h)
{
    return h && h->cancel && atomic_load(h->cancel) != 0;
}

/* One outer iteration: scaling, SVD, gradient test, inner loop. -1: go on. */
static int lm_iteration(lm_ctx *c)
{
    lm_work *w = &c->w;
    double *norms = w->xt; /* free between trials */
    lm_column_norms(w, norms);
    for (int j = 0; j < w->n; j++) w->D[j] = fmax(w->D[j], norms[j]);
    if (lm_svd(w, w->J, w->D) != 0) return lm_done(c, FIT_DIVERGED, "the SVD did not converge");
    for (int k = 0; k < w->n; k++) w->g[k] = lm_dot(w->U + (size_t)k * w->m, w->r, w->m);
    if (w->cost == 0.0) return lm_done(c, FIT_SUCCESS, "converged: zero residual");
    if (lm_gnorm(w) <= c->opt->gtol)
        return lm_done(c, FIT_SUCCESS, "converged: gradient below gtol");
    if (c->lambda < 0.0) c->lambda = 1e-3 * w->s[0] * w->s[0];
    if (!(c->lambda > 0.0)) c->lambda = 1e-3;
    c->res->iterations++;
    return lm_inner(c);
}

static fit_status lm_iterate(lm_ctx *c)
{
    for (;;) {
        if (lm_cancelled(c->hooks)) return lm_done(c, FIT_CANCELLED, "cancelled");
        if (c->res->iterations >= c->opt->max_iter)
            return lm_done(c, FIT_MAX_ITER, "no convergence within max_iter iterations");
        int st = lm_iteration(c);
        if (st >= 0) return (fit_status)st;
        if (c->hooks && c->hooks->progress)
            c->hooks->progress(c->res->iterations, c->w.cost, c->hooks->progress_ctx);
    }
}

/* ---- Covariance ------------------------------------------------------------ */

/* Rank, null-space flags and the pseudo-inverse covariance at the current
** point, from the SVD of J with unit columns. */
static void lm_covariance(lm_ctx *c, double rank_rtol)
{
    lm_work *w = &c->w;
    fit_result *r = c->res;
    int n = w->n;
    lm_column_norms(w, w->D); /* the scaling is not needed any more */
    if (lm_svd(w, w->J, w->D) != 0) {
        r->rank = 0;
        for (int j = 0; j < n; j++) r->unidentified[j] = 1;
        return;
    }
    double tol = rank_rtol * w->s[0], scale = 1.0;
    r->rank = 0;
    for (int k = 0; k < n; k++) {
        r->singular[k] = w->s[k];
        if (w->s[k] > tol) r->rank++;
    }
    for (int k = r->rank; k < n; k++)
        for (int j = 0; j < n; j++)
            if (fabs(lm_v(w, j, k)) > LM_NULL_ENTRY) r->unidentified[j] = 1;
    if (!c->pb->absolute_sigma) scale = r->chi2_reduced;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0.0, di = w->D[i] > 0 ? w->D[i] : 1.0, dj = w->D[j] > 0 ? w->D[j] : 1.0;
            for (int k = 0; k < r->rank; k++)
                s += lm_v(w, i, k) * lm_v(w, j, k) / (w->s[k] * w->s[k]);
            r->cov[(size_t)i * n + j] = s * scale / (di * dj);
        }
}

/* std_error and correlation from cov; NaN / INF for flagged values. */
static void lm_correlation(fit_result *r)
{
    int n = r->n;
    for (int i = 0; i < n; i++)
        r->std_error[i] = r->unidentified[i] ? INFINITY : sqrt(r->cov[(size_t)i * n + i]);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            size_t ij = (size_t)i * n + j;
            if (r->unidentified[i] || r->unidentified[j]) {
                r->cov[ij] = r->corr[ij] = NAN;
                continue;
            }
            double d = r->std_error[i] * r->std_error[j];
            r->corr[ij] = d > 0.0 ? r->cov[ij] / d : (i == j ? 1.0 : 0.0);
        }
}

static void lm_summary(lm_ctx *c, double rank_rtol)
{
    fit_result *r = c->res;
    lm_work *w = &c->w;
    memcpy(r->estimate, w->x, (size_t)w->n * sizeof *w->x);
    memcpy(r->residuals, w->r, w->m * sizeof *w->r);
    r->cost = w->cost;
    r->chi2_reduced = w->m > (size_t)w->n ? 2.0 * w->cost / (double)(w->m - (size_t)w->n) : NAN;
    lm_covariance(c, rank_rtol);
    lm_correlation(r);
    r->identifiable = r->rank == w->n;
}

static int lm_problem_valid(const fit_lm_problem *pb, const double *x0)
{
    if (!pb || !x0 || !pb->eval || pb->n < 1 || pb->m < (size_t)pb->n || pb->m > INT_MAX) return 0;
    if ((size_t)pb->n > SIZE_MAX / sizeof(double) / pb->m / 8) return 0;
    for (int j = 0; j < pb->n; j++) {
        if (!isfinite(x0[j])) return 0;
        if (pb->lower && !(x0[j] >= pb->lower[j])) return 0;
        if (pb->upper && !(x0[j] <= pb->upper[j])) return 0;
    }
    return 1;
}

/* The start point: evaluate, then iterate and summarise. */
static fit_status lm_run(lm_ctx *c, const double *x0, double rank_rtol)
{
    lm_work *w = &c->w;
    memcpy(w->xt, x0, (size_t)w->n * sizeof *x0);
    if (lm_eval_trial(c) != 0) {
        memcpy(c->res->estimate, x0, (size_t)w->n * sizeof *x0);
        return c->res->status =
                   lm_done(c, FIT_BAD_START, "the model cannot be evaluated at the start values");
    }
    lm_accept(w, 0.5 * lm_dot(w->rt, w->rt, w->m));
    c->lambda = -1.0;
    c->nu = 2.0;
    fit_status st = lm_iterate(c);
    lm_summary(c, rank_rtol);
    return c->res->status = st;
}

fit_status fit_lm_solve(const fit_lm_problem *pb, const double *x0, const fit_options *opt,
                        const fit_hooks *hooks, fit_result *r)
{
    fit_options dflt;
    if (!opt) fit_options_default(&dflt), opt = &dflt;
    memset(r, 0, sizeof *r);
    for (int q = 0; q < PENDULUM_DIM; q++) r->rms[q] = NAN;
    if (!lm_problem_valid(pb, x0)) {
        r->status = FIT_BAD_INPUT;
        msg_format(r->message, sizeof r->message, "%s", "invalid problem or start point");
        return r->status;
    }
    lm_ctx c = {pb, opt, hooks, r, {0}, -1.0, 2.0};
    if (fit_result_alloc(r, pb->n, pb->m) != 0 || lm_work_alloc(&c.w, pb->m, pb->n) != 0) {
        fit_result_free(r);
        r->status = FIT_NO_MEMORY;
        msg_format(r->message, sizeof r->message, "%s", "out of memory");
        return r->status;
    }
    double eps_tol = (double)(pb->m > (size_t)pb->n ? pb->m : (size_t)pb->n) * DBL_EPSILON;
    fit_status st = lm_run(&c, x0, opt->rank_rtol > 0.0 ? opt->rank_rtol : eps_tol);
    lm_work_free(&c.w);
    assert(st == r->status);
    return st;
}

/* ---- The pendulum problem -------------------------------------------------- */

enum { FIT_F0 = 8, FIT_OMEGA = 9 };

void fit_problem_init(fit_problem *pb)
{
    memset(pb, 0, sizeof *pb);
    pendulum_params_default(&pb->params);
    for (int j = 0; j < 10; j++) {
        pb->lower[j] = j == FIT_F0 ? -INFINITY : 0.0;
        pb->upper[j] = INFINITY;
    }
}

static int fit_run_nfree(const fit_run *run)
{
    int n = 0;
    for (int q = 0; q < PENDULUM_DIM; q++) n += run->y0_free[q] != 0;
    return n;
}

static int fit_nparams(const fit_problem *pb)
{
    int n = 0;
    for (int j = 0; j < 10; j++) n += pb->param_free[j] != 0;
    return n;
}

int fit_problem_nfree(const fit_problem *pb)
{
    int n = fit_nparams(pb);
    for (size_t r = 0; r < pb->n_runs; r++) n += fit_run_nfree(&pb->runs[r]);
    return n;
}

static size_t fit_run_nobs(const fit_run *run)
{
    size_t m = 0;
    for (int q = 0; q < PENDULUM_DIM; q++)
        for (size_t k = 0; run->obs[q] && k < run->n; k++) m += isfinite(run->obs[q][k]) != 0;
    return m;
}

/* Everything the residual callback needs; buf holds one run's solution. */
typedef struct fit_ctx {
    const fit_problem *pb;
    const sens_options *ode;
    int n, np, pidx[10];
    double w[PENDULUM_DIM]; /* 1 / sigma */
    size_t m;
    double *buf;
} fit_ctx;

static void fit_params_at(const fit_ctx *c, const double *x, pendulum_params *p)
{
    *p = c->pb->params;
    for (int j = 0; j < c->np; j++) *pendulum_param_ref(p, c->pidx[j]) = x[j];
}

/* A run's start state at x (its free components from x[col...]), and the
** sensitivity quantities of its free components appended to q. */
static int fit_run_start(const fit_run *run, const double *x, int col, double *y0, int *q)
{
    int k = 0;
    for (int i = 0; i < PENDULUM_DIM; i++) {
        y0[i] = run->y0_free[i] ? x[col + k] : run->y0[i];
        if (run->y0_free[i]) q[k++] = SENS_Y0 + i;
    }
    return k;
}

/* Residual rows of one run from c->buf, from row on; returns the next row. */
static size_t fit_run_rows(const fit_ctx *c, const fit_run *run, int nq, int col, size_t row,
                           double *r, double *J)
{
    size_t n = run->n;
    for (int q = 0; q < PENDULUM_DIM; q++) {
        const double *o = run->obs[q];
        for (size_t k = 0; o && k < n; k++) {
            if (!isfinite(o[k])) continue;
            r[row] = (c->buf[q * n + k] - o[k]) * c->w[q];
            for (int j = 0; j < nq; j++) {
                size_t cj = (size_t)(j < c->np ? j : col + (j - c->np));
                J[cj * c->m + row] = c->buf[(4 + 4 * (size_t)j + q) * n + k] * c->w[q];
            }
            row++;
        }
    }
    return row;
}

static int fit_eval(const double *x, double *r, double *J, void *vctx)
{
    fit_ctx *c = vctx;
    pendulum_params p;
    fit_params_at(c, x, &p);
    if (pendulum_params_validate(&p, NULL)) return -1;
    memset(J, 0, c->m * (size_t)c->n * sizeof *J);
    size_t row = 0;
    int col = c->np;
    for (size_t i = 0; i < c->pb->n_runs; i++) {
        const fit_run *run = &c->pb->runs[i];
        int q[SENS_N_QUANTITIES];
        double y0[PENDULUM_DIM];
        memcpy(q, c->pidx, (size_t)c->np * sizeof *q);
        int ny = fit_run_start(run, x, col, y0, q + c->np);
        if (sens_solve(&p, run->t0, y0, q, c->np + ny, run->t, run->n, c->buf, c->ode, NULL) !=
            ODE_SUCCESS)
            return -1;
        row = fit_run_rows(c, run, c->np + ny, col, row, r, J);
        col += ny;
    }
    assert(row == c->m && col == c->n);
    return 0;
}

/* ---- Validation ------------------------------------------------------------ */

static int fit_bad(char *msg, size_t size, const char *what, size_t run)
{
    msg_format(msg, size, "runs[%zu]: %s", run, what);
    return -1;
}

static int fit_run_valid(const fit_run *run, size_t i, char *msg, size_t size)
{
    if (run->n < 1 || !run->t) return fit_bad(msg, size, "no samples", i);
    if (!isfinite(run->t0) || !(run->t0 <= run->t[0]) || !(run->t[run->n - 1] > run->t0))
        return fit_bad(msg, size, "t0 must be finite, <= t[0] and < the last time", i);
    for (size_t k = 0; k < run->n; k++)
        if (!isfinite(run->t[k]) || (k > 0 && !(run->t[k] > run->t[k - 1])))
            return fit_bad(msg, size, "times must be finite and strictly increasing", i);
    for (int q = 0; q < PENDULUM_DIM; q++) {
        if (!isfinite(run->y0[q])) return fit_bad(msg, size, "y0 must be finite", i);
        for (size_t k = 0; run->obs[q] && k < run->n; k++)
            if (isinf(run->obs[q][k]))
                return fit_bad(msg, size, "observations must be finite or NaN (missing)", i);
    }
    return 0;
}

static int fit_params_valid(const fit_problem *pb, char *msg, size_t size)
{
    const char *why = NULL, *bad = pendulum_params_validate(&pb->params, &why);
    if (bad) return msg_format(msg, size, "params.%s %s", bad, why), -1;
    pendulum_params p = pb->params;
    for (int j = 0; j < 10; j++) {
        double v = *pendulum_param_ref(&p, j);
        if (pb->param_free[j] &&
            !(pb->lower[j] < pb->upper[j] && pb->lower[j] <= v && v <= pb->upper[j]))
            return msg_format(msg, size, "%s: need lower < upper and the start value within them",
                              pendulum_param_names[j]),
                   -1;
    }
    return 0;
}

static int fit_sigma_valid(const fit_problem *pb, char *msg, size_t size)
{
    for (int q = 0; q < PENDULUM_DIM; q++) {
        int observed = 0;
        for (size_t r = 0; r < pb->n_runs; r++) observed |= pb->runs[r].obs[q] != NULL;
        if (!isfinite(pb->sigma[q]) || pb->sigma[q] < 0.0 ||
            (pb->absolute_sigma && observed && !(pb->sigma[q] > 0.0)))
            return msg_format(msg, size, "sigma.%s must be finite and %s", pendulum_state_names[q],
                              pb->absolute_sigma ? "> 0 (absolute_sigma)" : ">= 0"),
                   -1;
    }
    return 0;
}

/* 0 with *m the number of residuals, or -1 with a message. */
static int fit_validate(const fit_problem *pb, size_t *m, char *msg, size_t size)
{
    *m = 0;
    if (!pb->runs || pb->n_runs < 1) return msg_format(msg, size, "no runs"), -1;
    if (fit_params_valid(pb, msg, size) || fit_sigma_valid(pb, msg, size)) return -1;
    for (size_t i = 0; i < pb->n_runs; i++) {
        if (fit_run_valid(&pb->runs[i], i, msg, size)) return -1;
        *m += fit_run_nobs(&pb->runs[i]);
    }
    int n = fit_problem_nfree(pb);
    if (n < 1) return msg_format(msg, size, "nothing is free"), -1;
    if (*m < (size_t)n)
        return msg_format(msg, size, "%zu observed samples for %d free values", *m, n), -1;
    return 0;
}

/* ---- Identifiability from the request ------------------------------------- */

/* Append text to the NUL-terminated buf, after sep when buf is not empty. */
static void fit_append(char *buf, size_t size, const char *sep, const char *text)
{
    size_t len = strlen(buf);
    if (len + 1 < size) msg_format(buf + len, size - len, "%s%s", len ? sep : "", text);
}

/* The scaling symmetry: x'' and theta'' are homogeneous of degree 0 in
** (M, m, K = k1 + k2, c_x, c_theta, F0) (docs/MODEL.md: R1, m l R2 and D
** all scale alike), so it survives when M and m are free, K can scale (k1
** or k2 free, or both zero) and each of c_x, c_theta, F0 is free or zero. */
static int fit_scale_free(const fit_problem *pb, int pmask[10])
{
    static const int group[5] = {0, 1, 6, 7, 8}; /* M, m, c_x, c_theta, F0 */
    const int *f = pb->param_free;
    pendulum_params p = pb->params;
    for (int i = 0; i < 5; i++)
        if (!f[group[i]] && *pendulum_param_ref(&p, group[i]) != 0.0) return 0;
    if (!f[3] && !f[4] && p.k1 + p.k2 != 0.0) return 0;
    int n = 0;
    for (int j = 0; j < 9; j++) /* all but g, l and Omega */
        if (j != 2 && j != 5 && f[j]) pmask[j] = 1, n++;
    return n;
}

/* Flags of the parameters no data can determine, with the reasons in why. */
static void fit_structural_params(const fit_problem *pb, int pmask[10], char *why, size_t size)
{
    const int *f = pb->param_free;
    if (f[3] && f[4]) {
        pmask[3] = pmask[4] = 1;
        fit_append(why, size, "; ", "k1 and k2 enter only as k1 + k2");
    }
    int scale[10] = {0};
    if (fit_scale_free(pb, scale)) {
        char names[128] = "";
        for (int j = 0; j < 10; j++)
            if (scale[j])
                pmask[j] = 1, fit_append(names, sizeof names, ", ", pendulum_param_names[j]);
        fit_append(why, size, "; ", names);
        fit_append(why, size, "", " are determined only up to a common factor (fix one)");
    }
    if (f[FIT_OMEGA] && !f[FIT_F0] && pb->params.F0 == 0.0) {
        pmask[FIT_OMEGA] = 1;
        fit_append(why, size, "; ", "Omega has no effect with F0 fixed at 0");
    }
}

int fit_structural_check(const fit_problem *pb, unsigned char *flags, char *why, size_t why_size)
{
    int pmask[10] = {0}, count = 0, i = 0;
    char buf[256] = "";
    fit_structural_params(pb, pmask, buf, sizeof buf);
    for (int j = 0; j < 10; j++) {
        if (!pb->param_free[j]) continue;
        if (flags) flags[i] = (unsigned char)pmask[j];
        count += pmask[j], i++;
    }
    for (size_t r = 0; r < pb->n_runs; r++) {
        int ny = fit_run_nfree(&pb->runs[r]), none = fit_run_nobs(&pb->runs[r]) == 0;
        for (int k = 0; k < ny; k++, i++)
            if (flags) flags[i] = (unsigned char)none;
        count += none * ny;
        if (none && ny) fit_append(buf, sizeof buf, "; ", "a run without observations");
    }
    if (why && why_size) msg_format(why, why_size, "%s", buf);
    return count;
}

/* ---- Fitting ---------------------------------------------------------------- */

/* The free values' names into r->names. */
static void fit_names(const fit_problem *pb, fit_result *r)
{
    int i = 0;
    for (int j = 0; j < 10; j++)
        if (pb->param_free[j])
            msg_format(r->names[i++], FIT_NAME_MAX, "%s", pendulum_param_names[j]);
    for (size_t k = 0; k < pb->n_runs; k++)
        for (int q = 0; q < PENDULUM_DIM; q++) {
            if (!pb->runs[k].y0_free[q]) continue;
            const char *name = sens_quantity_name(SENS_Y0 + q);
            if (pb->n_runs == 1)
                msg_format(r->names[i++], FIT_NAME_MAX, "%s", name);
            else
                msg_format(r->names[i++], FIT_NAME_MAX, "run%zu.%s", k, name);
        }
}

/* Fitted parameters and start states, from the estimate. */
static void fit_states(const fit_ctx *c, fit_result *r)
{
    fit_params_at(c, r->estimate, &r->params);
    int col = c->np, q[SENS_N_QUANTITIES];
    for (size_t k = 0; k < c->pb->n_runs; k++)
        col += fit_run_start(&c->pb->runs[k], r->estimate, col, r->y0 + 4 * k, q);
}

/* Unweighted residual RMS per component, walking the rows as fit_run_rows. */
static void fit_rms(const fit_ctx *c, fit_result *r)
{
    double ss[PENDULUM_DIM] = {0};
    size_t row = 0;
    for (size_t k = 0; k < c->pb->n_runs; k++) {
        const fit_run *run = &c->pb->runs[k];
        for (int q = 0; q < PENDULUM_DIM; q++)
            for (size_t i = 0; run->obs[q] && i < run->n; i++) {
                if (!isfinite(run->obs[q][i])) continue;
                double e = r->residuals[row++] / c->w[q];
                ss[q] += e * e;
                r->n_obs[q]++;
            }
    }
    for (int q = 0; q < PENDULUM_DIM; q++)
        r->rms[q] = r->n_obs[q] ? sqrt(ss[q] / (double)r->n_obs[q]) : NAN;
}

/* Names, states, RMS and the structural flags merged into the result. */
static int fit_finish(const fit_ctx *c, fit_result *r)
{
    char why[256];
    r->names = calloc((size_t)r->n, sizeof *r->names);
    r->y0 = calloc(4 * c->pb->n_runs, sizeof *r->y0);
    unsigned char *flags = calloc((size_t)r->n, 1);
    if (!r->names || !r->y0 || !flags) return free(flags), -1;
    fit_names(c->pb, r);
    fit_states(c, r);
    fit_rms(c, r);
    int structural = fit_structural_check(c->pb, flags, why, sizeof why);
    for (int j = 0; j < r->n; j++) r->unidentified[j] |= flags[j];
    free(flags);
    lm_correlation(r);
    r->identifiable = r->rank == r->n && structural == 0;
    for (int j = 0; j < r->n; j++)
        if (r->unidentified[j])
            fit_append(r->unidentified_names, sizeof r->unidentified_names, ", ", r->names[j]);
    if (!r->identifiable) {
        fit_append(r->message, sizeof r->message, "; ", "not identifiable: ");
        fit_append(r->message, sizeof r->message, "", r->unidentified_names);
        if (structural) fit_append(r->message, sizeof r->message, " (", why);
        if (structural) fit_append(r->message, sizeof r->message, "", ")");
    }
    return 0;
}

/* The free vector's start values and bounds, and the callback context. */
static int fit_setup(const fit_problem *pb, size_t m, fit_ctx *c, double *x0, double *lo,
                     double *hi)
{
    size_t width = 0;
    memset(c, 0, sizeof *c);
    c->pb = pb;
    c->m = m;
    c->n = fit_problem_nfree(pb);
    pendulum_params p = pb->params;
    for (int j = 0; j < 10; j++) {
        if (!pb->param_free[j]) continue;
        lo[c->np] = pb->lower[j], hi[c->np] = pb->upper[j];
        x0[c->np] = *pendulum_param_ref(&p, j);
        c->pidx[c->np++] = j;
    }
    int col = c->np;
    for (size_t k = 0; k < pb->n_runs; k++) {
        const fit_run *run = &pb->runs[k];
        int ny = 0;
        for (int i = 0; i < PENDULUM_DIM; i++)
            if (run->y0_free[i])
                x0[col + ny] = run->y0[i], lo[col + ny] = -INFINITY, hi[col + ny++] = INFINITY;
        col += ny;
        size_t need = sens_width(c->np + ny) * run->n;
        width = need > width ? need : width;
    }
    for (int i = 0; i < PENDULUM_DIM; i++) c->w[i] = pb->sigma[i] > 0.0 ? 1.0 / pb->sigma[i] : 1.0;
    c->buf = malloc(width * sizeof *c->buf);
    return c->buf ? 0 : -1;
}

static fit_status fit_fail(fit_result *r, fit_status st, const char *msg)
{
    fit_result_free(r);
    r->status = st;
    msg_format(r->message, sizeof r->message, "%s", msg);
    return st;
}

fit_status fit_solve(const fit_problem *pb, const fit_options *opt, const fit_hooks *hooks,
                     fit_result *r)
{
    fit_options o;
    char msg[200];
    size_t m;
    if (opt)
        o = *opt;
    else
        fit_options_default(&o);
    memset(r, 0, sizeof *r);
    if (fit_validate(pb, &m, msg, sizeof msg)) return fit_fail(r, FIT_BAD_INPUT, msg);
    int n = fit_problem_nfree(pb);
    double *x0 = malloc(3 * (size_t)n * sizeof *x0);
    fit_ctx c = {0};
    if (!x0 || fit_setup(pb, m, &c, x0, x0 + n, x0 + 2 * n) != 0)
        return free(x0), free(c.buf), fit_fail(r, FIT_NO_MEMORY, "out of memory");
    c.ode = &o.ode;
    if (!(o.rank_rtol > 0.0)) o.rank_rtol = fmax((double)m * DBL_EPSILON, 100.0 * o.ode.rtol);
    fit_lm_problem lp = {m, n, fit_eval, &c, x0 + n, x0 + 2 * n, pb->absolute_sigma};
    fit_status st = fit_lm_solve(&lp, x0, &o, hooks, r);
    if (st != FIT_BAD_INPUT && st != FIT_NO_MEMORY && fit_finish(&c, r) != 0)
        st = fit_fail(r, FIT_NO_MEMORY, "out of memory");
    free(x0);
    free(c.buf);
    return st;
}
