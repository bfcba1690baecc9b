/*
** ode.c: the adaptive Runge-Kutta driver behind ode.h.
**
** The driver is generic: step-size control, error norm (dop853 blends a
** 5th- and a 3rd-order estimate, as Hairer's code does), dense output and
** the solve loops. The stages of a step are not: each tableau brings its
** own step routine (rk_tableau.c) with the coefficients compiled in and the
** zero terms left out, because for a handful of components those sums,
** not the arithmetic of the driver, are the cost beside f itself.
** Workspace is allocated once per integration, so a step does no
** allocation, and state arrays and stage rows move by pointer, not memcpy.
*/
#include "ode.h"

#include <assert.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rk_tableau.h"

#define ODE_SAFETY            0.9
#define ODE_MIN_FACTOR        0.2
#define ODE_MAX_FACTOR        10.0
#define ODE_DEFAULT_MAX_STEPS 10000000L

struct ode_stepper {
    const rk_tableau *tab;
    size_t n;
    ode_options opt;
    double t, t_old, t_bound, h_abs, h_prev;
    double error_exponent;
    double *mem;                       /* the one workspace block the arrays live in */
    double *y, *y_old, *y_new, *y_tmp; /* y, y_old and y_new rotate on acceptance */
    double *atol;                      /* n absolute tolerances (a scalar expanded) */
    double *dense;                     /* RK_DENSE_ROWS rows of n, built lazily */
    double *err, *err3;                /* error sums of the last trial step */
    rk_step_io io;
    int defers_last; /* RK_DEFERS_LAST: k_s is evaluated only for a kept step */
    int stepped, dense_ready, done;
    ode_status failed; /* sticky: a failed stepper stays failed */
    ode_stats stats;
};

static const rk_tableau *ode_tableau(ode_method m)
{
    switch (m) {
    case ODE_DOPRI5: return &rk_dopri5;
    case ODE_RKF45: return &rk_rkf45;
    case ODE_DOP853: return &rk_dop853;
    case ODE_TSIT5: return &rk_tsit5;
    case ODE_VERN7: return &rk_vern7;
    case ODE_VERN8: return &rk_vern8;
    case ODE_VERN9: return &rk_vern9;
    }
    return NULL;
}

void ode_options_default(ode_options *o, double *atol_storage)
{
    *atol_storage = 1e-6;
    o->method = ODE_DOPRI5;
    o->rtol = 1e-3;
    o->atol = atol_storage;
    o->n_atol = 1;
    o->first_step = 0.0;
    o->max_step = 0.0;
    o->max_steps = 0;
}

const char *ode_method_name(ode_method m)
{
    const rk_tableau *t = ode_tableau(m);
    return t ? t->name : "unknown";
}

int ode_method_parse(const char *name, ode_method *out)
{
    for (int m = 0; m < ODE_N_METHODS; m++) {
        if (strcmp(name, ode_method_name((ode_method)m)) == 0) {
            *out = (ode_method)m;
            return 0;
        }
    }
    return -1;
}

int ode_method_order(ode_method m)
{
    const rk_tableau *t = ode_tableau(m);
    return t ? t->order : 0;
}

const char *ode_status_name(ode_status s)
{
    static const char *const names[] = {"success",    "step_limit", "step_underflow", "nonfinite",
                                        "rhs_failed", "bad_input",  "no_memory",      "event"};
    return (unsigned)s < sizeof names / sizeof names[0] ? names[s] : "unknown";
}

/* ---- helpers ----------------------------------------------------------- */

/* fmax and fmin without the libm call GCC emits for them (their NaN rules
** cost a call; every operand here is a number). */
static inline double ode_max(double a, double b) { return a > b ? a : b; }
static inline double ode_min(double a, double b) { return a < b ? a : b; }

static double ode_atol(const ode_options *o, size_t i)
{
    return o->n_atol == 1 ? o->atol[0] : o->atol[i];
}

static int ode_all_finite(const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static int ode_eval(ode_stepper *s, double t, const double *y, double *dydt)
{
    s->stats.nfev++;
    return s->io.f(t, y, dydt, s->io.ctx);
}

/* v / sc, except that 0 / 0 is 0: with atol = 0 a component that is exactly
** zero has a zero scale, and its zero error must not become a NaN (solve_ivp
** produces one there and the step size collapses). */
static inline double ode_ratio(double v, double sc) { return v == 0.0 ? 0.0 : v / sc; }

/* RMS norm of v / (atol + rtol |ref|). */
static double ode_scaled_norm(const ode_stepper *s, const double *v, const double *ref)
{
    double sum = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        double sc = s->atol[i] + s->opt.rtol * fabs(ref[i]);
        double q = ode_ratio(v[i], sc);
        sum += q * q;
    }
    return sqrt(sum / (double)s->n);
}

/* Row i of the stage array. */
static double *ode_k(const ode_stepper *s, int i) { return s->io.k[i]; }

/* out = y + h * sum_{j < nrow} w[j] k_j, each component summed in stage
** order, the increment before y: the generic form of rk_tableau.c's
** compiled stages, for the dense-output stages of dop853, which run only
** in steps that have an output point. */
static void ode_combine(const ode_stepper *s, const double *y, double h, const double *w, int nrow,
                        double *out)
{
    for (size_t i = 0; i < s->n; i++) {
        double acc = 0.0;
        for (int j = 0; j < nrow; j++) acc += w[j] * ode_k(s, j)[i];
        out[i] = y[i] + h * acc;
    }
}

/* The stages of one step of size h from (t, y); k_0 must hold f(t, y).
** Leaves y_new in `out` and the error sums, and f(t + h, y_new) in k_s
** unless the method defers it (ode_rk_last). */
static int ode_rk_stages(ode_stepper *s, double t, const double *y, double h, double *out)
{
    s->io.nfev = 0;
    int rc = s->tab->step(&s->io, t, y, h, out, s->err, s->err3);
    s->stats.nfev += s->io.nfev;
    return rc;
}

/* k_s = f(t + h, y_new) of a step kept, for the methods whose step routine
** leaves it out (RK_DEFERS_LAST: not in their error estimate); the same
** arguments as inside the routine, so the same value. Returns 0 or -1. */
static int ode_rk_last(ode_stepper *s, double t, double h, const double *y_new)
{
    if (!s->defers_last) return 0;
    return ode_eval(s, t + h, y_new, ode_k(s, s->tab->stages));
}

/* Scaled error norm of the step just computed (y -> y_new, size h): the
** embedded estimate h sum_j e[j] k_j (and for dop853 the 3rd-order one) in
** the RMS norm scaled by atol + rtol max(|y|, |y_new|). */
static double ode_error_norm(ode_stepper *s, const double *y_new, double h)
{
    size_t n = s->n;
    double e5 = 0.0, e3 = 0.0;
    for (size_t i = 0; i < n; i++) {
        double sc = s->atol[i] + s->opt.rtol * ode_max(fabs(s->y[i]), fabs(y_new[i]));
        double q5 = ode_ratio(s->err[i], sc);
        e5 += q5 * q5;
        if (s->tab->e3) {
            double q3 = ode_ratio(s->err3[i], sc);
            e3 += q3 * q3;
        }
    }
    if (!s->tab->e3) return fabs(h) * sqrt(e5 / (double)n);
    /* DOP853: err = |h| e5^2 / sqrt((e5^2 + 0.01 e3^2) n) */
    double denom = e5 + 0.01 * e3;
    if (!(denom > 0.0)) return denom == 0.0 ? 0.0 : NAN; /* a NaN must reject the step */
    return fabs(h) * e5 / sqrt(denom * (double)n);
}

/* Hairer's starting step (Solving ODEs I, II.4), as in solve_ivp. */
static int ode_initial_step(ode_stepper *s, double *h_out)
{
    size_t n = s->n;
    double *f0 = ode_k(s, 0), *y1 = s->y_tmp, *f1 = ode_k(s, 1);
    double span = s->t_bound - s->t;
    double d0 = ode_scaled_norm(s, s->y, s->y), d1 = ode_scaled_norm(s, f0, s->y);
    /* d1 is infinite when a component with a zero scale (atol 0, value 0)
    ** starts to move: the heuristic has nothing to go on, start small. */
    double h0 = (d0 < 1e-5 || d1 < 1e-5 || !isfinite(d1)) ? 1e-6 : 0.01 * d0 / d1;
    h0 = fmin(h0, span);
    for (size_t i = 0; i < n; i++) y1[i] = s->y[i] + h0 * f0[i];
    if (ode_eval(s, s->t + h0, y1, f1)) return -1;
    for (size_t i = 0; i < n; i++) y1[i] = f1[i] - f0[i];
    double d2 = ode_scaled_norm(s, y1, s->y) / h0;
    double h1;
    if (d1 <= 1e-15 && d2 <= 1e-15)
        h1 = fmax(1e-6, h0 * 1e-3);
    else
        h1 = pow(0.01 / fmax(d1, d2), 1.0 / (s->tab->error_order + 1));
    *h_out = fmin(fmin(100.0 * h0, h1), span);
    if (!(*h_out > 0.0)) *h_out = h0; /* d2 infinite, as d1 above */
    return 0;
}

/* ---- stepper ----------------------------------------------------------- */

static int ode_options_valid(const ode_options *o, size_t n)
{
    if (!ode_tableau(o->method) || !o->atol || (o->n_atol != 1 && o->n_atol != n)) return 0;
    if (!(o->rtol >= 0.0) || !isfinite(o->rtol)) return 0;
    for (size_t i = 0; i < o->n_atol; i++)
        if (!(o->atol[i] >= 0.0) || !isfinite(o->atol[i])) return 0;
    if (!(o->first_step >= 0.0) || !(o->max_step >= 0.0) || o->max_steps < 0) return 0;
    return 1;
}

static ode_stepper *ode_stepper_alloc(const rk_tableau *tab, size_t n)
{
    size_t rows = (size_t)tab->stages + 1 + (size_t)tab->extra;
    size_t total = 5 * n + rows * n + RK_DENSE_ROWS * n + 2 * n;
    ode_stepper *s = calloc(1, sizeof *s);
    double *mem = calloc(total, sizeof *mem);
    if (!s || !mem) {
        free(s);
        free(mem);
        return NULL;
    }
    s->mem = mem;
    s->y = mem;
    s->y_old = mem + n;
    s->y_new = mem + 2 * n;
    s->y_tmp = mem + 3 * n;
    s->atol = mem + 4 * n;
    for (size_t r = 0; r < rows; r++) s->io.k[r] = mem + (5 + r) * n;
    s->dense = mem + (5 + rows) * n;
    s->err = s->dense + RK_DENSE_ROWS * n;
    s->err3 = s->err + n;
    return s;
}

ode_stepper *ode_stepper_new(ode_rhs_fn f, void *ctx, size_t n, double t0, const double *y0,
                             double t_bound, const ode_options *opt, ode_status *status)
{
    *status = ODE_BAD_INPUT;
    if (!f || n == 0 || !y0 || !opt || !ode_options_valid(opt, n)) return NULL;
    if (!isfinite(t0) || !isfinite(t_bound) || !(t_bound > t0) || !ode_all_finite(y0, n))
        return NULL;
    const rk_tableau *tab = ode_tableau(opt->method);
    ode_stepper *s = ode_stepper_alloc(tab, n);
    if (!s) {
        *status = ODE_NO_MEMORY;
        return NULL;
    }
    s->tab = tab;
    s->n = n;
    s->io.f = f;
    s->io.ctx = ctx;
    s->io.n = n;
    s->io.y_tmp = s->y_tmp;
    s->opt = *opt;
    s->opt.rtol = fmax(opt->rtol, 100.0 * DBL_EPSILON);
    if (s->opt.max_step == 0.0) s->opt.max_step = INFINITY;
    if (s->opt.max_steps == 0) s->opt.max_steps = ODE_DEFAULT_MAX_STEPS;
    s->t = s->t_old = t0;
    s->t_bound = t_bound;
    s->error_exponent = -1.0 / (tab->error_order + 1);
    s->defers_last = RK_DEFERS_LAST(tab->e, tab->e3, tab->stages);
    memcpy(s->y, y0, n * sizeof *y0);
    for (size_t i = 0; i < n; i++) s->atol[i] = ode_atol(opt, i);
    *status = ODE_RHS_FAILED;
    if (ode_eval(s, t0, s->y, ode_k(s, 0))) goto fail;
    if (opt->first_step > 0.0)
        s->h_abs = fmin(opt->first_step, t_bound - t0);
    else if (ode_initial_step(s, &s->h_abs))
        goto fail;
    *status = ODE_SUCCESS;
    return s;
fail:
    ode_stepper_free(s);
    return NULL;
}

void ode_stepper_free(ode_stepper *s)
{
    if (!s) return;
    free(s->mem);
    free(s);
}

int ode_stepper_done(const ode_stepper *s) { return s->done; }
double ode_stepper_t(const ode_stepper *s) { return s->t; }
double ode_stepper_t_old(const ode_stepper *s) { return s->t_old; }
const double *ode_stepper_y(const ode_stepper *s) { return s->y; }
const ode_stats *ode_stepper_stats(const ode_stepper *s) { return &s->stats; }

/* Make the trial step just computed (in y_new) current: the three state
** arrays rotate instead of being copied, because at a few components a copy
** costs as much as the arithmetic of a stage. */
static void ode_accept(ode_stepper *s, double t_new, double h)
{
    double *spare = s->y_old;
    s->y_old = s->y;
    s->y = s->y_new;
    s->y_new = spare;
    s->t_old = s->t;
    s->t = t_new;
    s->h_prev = h;
    s->stepped = 1;
    s->dense_ready = 0;
    s->stats.naccept++;
    if (t_new >= s->t_bound) s->done = 1;
}

/* The last step's f(t + h, y_new) becomes this step's k_0: a swap of rows,
** made when the next step starts because dense output still reads both. */
static void ode_fsal(ode_stepper *s)
{
    double *k0 = s->io.k[0];
    s->io.k[0] = s->io.k[s->tab->stages];
    s->io.k[s->tab->stages] = k0;
}

static ode_status ode_stepper_try(ode_stepper *s)
{
    size_t n = s->n;
    int rejected = 0, nonfinite = 0;
    double *y_new = s->y_new;
    /* 10 ulp of t, as solve_ivp (without a libm call per step) */
    double min_step = ode_max(10.0 * DBL_EPSILON * fabs(s->t), DBL_MIN);
    double h_abs = ode_min(s->h_abs, s->opt.max_step);
    /* k_0 = f(t, y): from the constructor, or the last step's FSAL stage. */
    if (s->stepped) ode_fsal(s);
    for (;;) {
        if (h_abs < min_step) return nonfinite ? ODE_NONFINITE : ODE_STEP_UNDERFLOW;
        if (s->stats.naccept + s->stats.nreject >= s->opt.max_steps) return ODE_STEP_LIMIT;
        double t_new = s->t + h_abs;
        if (t_new > s->t_bound) t_new = s->t_bound;
        double h = t_new - s->t;
        if (ode_rk_stages(s, s->t, s->y, h, y_new)) return ODE_RHS_FAILED;
        double err = ode_error_norm(s, y_new, h);
        nonfinite = !isfinite(err) || !ode_all_finite(y_new, n);
        /* f(t + h, y_new) too (the next step starts from it): evaluated
        ** here, for a step the error keeps, when the method defers it. */
        if (!nonfinite && err < 1.0) {
            if (ode_rk_last(s, s->t, h, y_new)) return ODE_RHS_FAILED;
            nonfinite = !ode_all_finite(ode_k(s, s->tab->stages), n);
        }
        if (!nonfinite && err < 1.0) {
            double factor = err == 0.0
                                ? ODE_MAX_FACTOR
                                : ode_min(ODE_MAX_FACTOR, ODE_SAFETY * pow(err, s->error_exponent));
            if (rejected) factor = ode_min(1.0, factor);
            s->h_abs = h * factor;
            ode_accept(s, t_new, h);
            return ODE_SUCCESS;
        }
        double shrink = nonfinite
                            ? ODE_MIN_FACTOR
                            : ode_max(ODE_MIN_FACTOR, ODE_SAFETY * pow(err, s->error_exponent));
        h_abs = h * shrink;
        rejected = 1;
        s->stats.nreject++;
    }
}

ode_status ode_stepper_step(ode_stepper *s)
{
    if (s->failed || s->done) return s->failed;
    ode_status st = ode_stepper_try(s);
    if (st != ODE_SUCCESS) s->failed = st;
    return st;
}

/* ---- dense output ------------------------------------------------------ */

static void ode_dense_poly(const ode_stepper *s, double x, double *y)
{
    const rk_tableau *tb = s->tab;
    int deg = tb->dense_degree;
    double h = s->t - s->t_old;
    for (size_t i = 0; i < s->n; i++) {
        double acc = 0.0;
        for (int j = 0; j <= tb->stages; j++) {
            /* sum_q p[j][q] x^(q+1) by Horner */
            const double *p = tb->p + (size_t)j * deg;
            double poly = 0.0;
            for (int q = deg - 1; q >= 0; q--) poly = (poly + p[q]) * x;
            acc += poly * ode_k(s, j)[i];
        }
        y[i] = s->y_old[i] + h * acc;
    }
}

static void ode_dense_hermite(const ode_stepper *s, double x, double *y)
{
    double h = s->t - s->t_old;
    const double *f0 = ode_k(s, 0), *f1 = ode_k(s, s->tab->stages);
    double h00 = (1.0 + 2.0 * x) * (1.0 - x) * (1.0 - x), h10 = x * (1.0 - x) * (1.0 - x);
    double h01 = x * x * (3.0 - 2.0 * x), h11 = x * x * (x - 1.0);
    for (size_t i = 0; i < s->n; i++)
        y[i] = h00 * s->y_old[i] + h01 * s->y[i] + h * (h10 * f0[i] + h11 * f1[i]);
}

/* The tableau's extra stages of the last step (rows s+1.., each from all
** the rows before it): dense output only, so only for steps that use it. */
static int ode_dense_extra_stages(ode_stepper *s)
{
    const rk_tableau *tb = s->tab;
    double h = s->h_prev;
    for (int e = 0; e < tb->extra; e++) {
        int row = tb->stages + 1 + e;
        ode_combine(s, s->y_old, h, tb->a + (size_t)row * RK_MAX_STAGES, row, s->y_tmp);
        if (ode_eval(s, s->t_old + tb->c[row] * h, s->y_tmp, ode_k(s, row))) return -1;
    }
    return 0;
}

/* DOP853's 7 interpolation rows (Hairer's CONTD8), from 3 extra stages. */
static int ode_dense_dop853_build(ode_stepper *s)
{
    const rk_tableau *tb = s->tab;
    size_t n = s->n;
    double h = s->h_prev;
    if (ode_dense_extra_stages(s)) return -1;
    const double *f_old = ode_k(s, 0), *f_new = ode_k(s, tb->stages);
    int rows = tb->stages + 1 + tb->extra;
    for (size_t i = 0; i < n; i++) {
        double dy = s->y[i] - s->y_old[i];
        s->dense[0 * n + i] = dy;
        s->dense[1 * n + i] = h * f_old[i] - dy;
        s->dense[2 * n + i] = 2.0 * dy - h * (f_new[i] + f_old[i]);
        for (int r = 0; r < 4; r++) {
            double acc = 0.0;
            for (int j = 0; j < rows; j++)
                acc += tb->d[(size_t)r * RK_MAX_STAGES + j] * ode_k(s, j)[i];
            s->dense[(size_t)(3 + r) * n + i] = h * acc;
        }
    }
    return 0;
}

static void ode_dense_dop853(const ode_stepper *s, double x, double *y)
{
    size_t n = s->n;
    for (size_t i = 0; i < n; i++) {
        double acc = 0.0;
        for (int r = 6; r >= 0; r--) {
            acc += s->dense[(size_t)r * n + i];
            acc *= ((6 - r) % 2 == 0) ? x : (1.0 - x);
        }
        y[i] = s->y_old[i] + acc;
    }
}

/* RK_DENSE_POWERS: dense row q-1 = h sum_i p[i][q-1] k_i, the coefficient
** of theta^q, over every row including the extra stages. */
static int ode_dense_powers_build(ode_stepper *s)
{
    const rk_tableau *tb = s->tab;
    int deg = tb->dense_degree, rows = tb->stages + 1 + tb->extra;
    double h = s->h_prev;
    assert(deg <= RK_DENSE_ROWS && rows <= RK_MAX_STAGES);
    if (ode_dense_extra_stages(s)) return -1;
    for (int q = 0; q < deg; q++) {
        double *out = s->dense + (size_t)q * s->n;
        for (size_t i = 0; i < s->n; i++) {
            double acc = 0.0;
            for (int j = 0; j < rows; j++) {
                double w = tb->p[(size_t)j * deg + q];
                if (w != 0.0) acc += w * ode_k(s, j)[i];
            }
            out[i] = h * acc;
        }
    }
    return 0;
}

static void ode_dense_powers(const ode_stepper *s, double x, double *y)
{
    int deg = s->tab->dense_degree;
    for (size_t i = 0; i < s->n; i++) {
        double acc = 0.0;
        for (int q = deg - 1; q >= 0; q--) acc = (acc + s->dense[(size_t)q * s->n + i]) * x;
        y[i] = s->y_old[i] + acc;
    }
}

ode_status ode_stepper_dense(ode_stepper *s, double t, double *y)
{
    if (!s->stepped || !(t >= s->t_old) || !(t <= s->t)) return ODE_BAD_INPUT;
    double x = (t - s->t_old) / (s->t - s->t_old);
    const rk_tableau *tb = s->tab;
    if (!s->dense_ready && (tb->dense == RK_DENSE_DOP853 || tb->dense == RK_DENSE_POWERS)) {
        int rc =
            tb->dense == RK_DENSE_DOP853 ? ode_dense_dop853_build(s) : ode_dense_powers_build(s);
        if (rc) return ODE_RHS_FAILED;
        s->dense_ready = 1;
    }
    switch (tb->dense) {
    case RK_DENSE_POLY: ode_dense_poly(s, x, y); break;
    case RK_DENSE_HERMITE3: ode_dense_hermite(s, x, y); break;
    case RK_DENSE_DOP853: ode_dense_dop853(s, x, y); break;
    case RK_DENSE_POWERS: ode_dense_powers(s, x, y); break;
    }
    return ODE_SUCCESS;
}

/* ---- events ------------------------------------------------------------ */

/* The bookkeeping of one solve's events: g - value at the start of the
** current step, and per step the roots found, in one block. */
typedef struct ode_ev_run {
    ode_events *ev;
    double *g_old; /* count values */
    double *root;  /* count roots of this step */
    size_t *order; /* the events with a root, sorted by it */
    double *y;     /* n: the state at a root */
    double *mem;   /* g_old, root and y */
} ode_ev_run;

static double ode_event_g(const ode_event *e, double t, const double *y)
{
    return (e->g ? e->g(t, y, e->ctx) : y[e->component]) - e->value;
}

static int ode_events_valid(const ode_events *ev, size_t n)
{
    if (ev->count && (!ev->spec || !ev->hits)) return 0;
    for (size_t i = 0; i < ev->count; i++) {
        const ode_event *e = &ev->spec[i];
        if (e->direction < -1 || e->direction > 1 || e->terminal < 0) return 0;
        if (!e->g && e->component >= n) return 0;
    }
    return 1;
}

void ode_event_hits_free(ode_event_hits *h)
{
    free(h->t);
    free(h->y);
    memset(h, 0, sizeof *h);
}

static int ode_event_push(ode_event_hits *h, double t, const double *y, size_t n)
{
    if (h->count == h->cap) {
        size_t cap = h->cap ? 2 * h->cap : 8;
        double *nt = realloc(h->t, cap * sizeof *nt);
        if (nt) h->t = nt;
        double *ny = nt ? realloc(h->y, cap * n * sizeof *ny) : NULL;
        if (!ny) return -1;
        h->y = ny;
        h->cap = cap;
    }
    h->t[h->count] = t;
    memcpy(h->y + h->count * n, y, n * sizeof *y);
    h->count++;
    return 0;
}

/* g - value of one event on the last step's continuous extension. */
typedef struct ode_root_fn {
    ode_stepper *s;
    const ode_event *e;
    double *y;
    ode_status st;
} ode_root_fn;

static double ode_root_eval(ode_root_fn *r, double t)
{
    ode_status st = ode_stepper_dense(r->s, t, r->y);
    if (st != ODE_SUCCESS) {
        r->st = st;
        return 0.0; /* ends the search; the caller sees r->st */
    }
    return ode_event_g(r->e, t, r->y);
}

static int ode_same_sign(double a, double b)
{
    return (a > 0.0 && b > 0.0) || (a < 0.0 && b < 0.0);
}

/* Brent's zeroin (Brent 1973, ch. 4) on [a, b] with fa, fb of opposite
** signs (or fb zero): inverse quadratic interpolation, secant steps and
** bisection, to a bracket of a few ulp of t. */
static double ode_brent(ode_root_fn *r, double a, double b, double fa, double fb)
{
    double c = a, fc = fa, d = b - a, e = d;
    for (int it = 0; it < 200 && r->st == ODE_SUCCESS; it++) {
        if (ode_same_sign(fb, fc)) {
            c = a;
            fc = fa;
            d = e = b - a;
        }
        if (fabs(fc) < fabs(fb)) {
            a = b, b = c, c = a;
            fa = fb, fb = fc, fc = fa;
        }
        double tol = 2.0 * DBL_EPSILON * fabs(b) + DBL_MIN, xm = 0.5 * (c - b);
        if (fabs(xm) <= tol || fb == 0.0) break;
        if (fabs(e) >= tol && fabs(fa) > fabs(fb)) {
            double p, q, s = fb / fa;
            if (a == c) {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                double qa = fa / fc, rb = fb / fc;
                p = s * (2.0 * xm * qa * (qa - rb) - (b - a) * (rb - 1.0));
                q = (qa - 1.0) * (rb - 1.0) * (s - 1.0);
            }
            if (p > 0.0) q = -q;
            p = fabs(p);
            if (2.0 * p < ode_min(3.0 * xm * q - fabs(tol * q), fabs(e * q))) {
                e = d;
                d = p / q;
            } else {
                d = e = xm;
            }
        } else {
            d = e = xm;
        }
        a = b;
        fa = fb;
        b += fabs(d) > tol ? d : (xm > 0.0 ? tol : -tol);
        fb = ode_root_eval(r, b);
    }
    return b;
}

static int ode_ev_run_init(ode_ev_run *run, ode_events *ev, size_t n, double t0, const double *y0)
{
    size_t m = ev->count;
    memset(run, 0, sizeof *run);
    run->ev = ev;
    run->mem = calloc(2 * m + n, sizeof *run->mem);
    run->order = calloc(m + 1, sizeof *run->order);
    if (!run->mem || !run->order) return -1;
    run->g_old = run->mem;
    run->root = run->mem + m;
    run->y = run->mem + 2 * m;
    for (size_t i = 0; i < m; i++) run->g_old[i] = ode_event_g(&ev->spec[i], t0, y0);
    return 0;
}

/* Whether g - value crosses zero from g_old to g_new in a wanted direction:
** a zero at the step's start (t0, or a zero already counted) is none. */
static int ode_event_crossed(const ode_event *e, double g_old, double g_new)
{
    if (g_old == 0.0 || isnan(g_old) || isnan(g_new) || ode_same_sign(g_old, g_new)) return 0;
    int dir = g_old < 0.0 ? 1 : -1;
    return e->direction == 0 || e->direction == dir;
}

/* The events with a root in the last step, located and sorted by time
** into run->order; returns how many, or -1 with *st set on a failure. */
static long ode_events_locate(ode_stepper *s, ode_ev_run *run, ode_status *st)
{
    const ode_events *ev = run->ev;
    size_t found = 0;
    for (size_t i = 0; i < ev->count; i++) {
        const ode_event *e = &ev->spec[i];
        double g_new = ode_event_g(e, s->t, s->y), g_old = run->g_old[i];
        run->g_old[i] = g_new;
        if (!ode_event_crossed(e, g_old, g_new)) continue;
        ode_root_fn r = {s, e, run->y, ODE_SUCCESS};
        run->root[i] = g_new == 0.0 ? s->t : ode_brent(&r, s->t_old, s->t, g_old, g_new);
        if (r.st != ODE_SUCCESS) {
            *st = r.st;
            return -1;
        }
        size_t k = found++; /* insertion into the time order */
        while (k > 0 && run->root[run->order[k - 1]] > run->root[i]) {
            run->order[k] = run->order[k - 1];
            k--;
        }
        run->order[k] = i;
    }
    return (long)found;
}

/* Record the last step's events in time order; a terminal one sets
** *t_stop and the events after it are dropped. */
static ode_status ode_events_step(ode_stepper *s, ode_ev_run *run, double *t_stop)
{
    ode_status st = ODE_SUCCESS;
    long found = ode_events_locate(s, run, &st);
    ode_events *ev = run->ev;
    for (long k = 0; k < found; k++) {
        size_t i = run->order[k];
        double t = run->root[i];
        const double *y = s->y;
        if (t < s->t) {
            if ((st = ode_stepper_dense(s, t, run->y)) != ODE_SUCCESS) return st;
            y = run->y;
        }
        if (ode_event_push(&ev->hits[i], t, y, s->n)) return ODE_NO_MEMORY;
        long term = ev->spec[i].terminal;
        if (term > 0 && ev->hits[i].count == (size_t)term) {
            *t_stop = t;
            ev->stop_event = (long)i;
            return ODE_EVENT;
        }
    }
    return st;
}

/* ---- drivers ----------------------------------------------------------- */

static int ode_t_eval_valid(const double *t_eval, size_t n_eval, double t0, double t1)
{
    for (size_t k = 0; k < n_eval; k++) {
        if (!isfinite(t_eval[k]) || t_eval[k] < t0 || t_eval[k] > t1) return 0;
        if (k > 0 && !(t_eval[k] > t_eval[k - 1])) return 0;
    }
    return 1;
}

static void ode_store(double *y_out, size_t n, size_t n_eval, size_t k, const double *y)
{
    for (size_t i = 0; i < n; i++) y_out[i * n_eval + k] = y[i];
}

/* The samples t_eval[*k..] up to t_lim (<= the end of the last step). */
static ode_status ode_sample(ode_stepper *s, const double *t_eval, size_t n_eval, double t_lim,
                             double *y_out, size_t *k)
{
    for (; *k < n_eval && t_eval[*k] <= t_lim; (*k)++) {
        if (t_eval[*k] == s->t) {
            ode_store(y_out, s->n, n_eval, *k, s->y);
            continue;
        }
        ode_status st = ode_stepper_dense(s, t_eval[*k], s->y_tmp);
        if (st != ODE_SUCCESS) return st;
        ode_store(y_out, s->n, n_eval, *k, s->y_tmp);
    }
    return ODE_SUCCESS;
}

/* The caller's per-step function (ode_solve_observed). */
typedef struct ode_observer {
    ode_step_fn fn;
    void *ctx;
} ode_observer;

/* The integration loop: steps, observer, events, samples. */
static ode_status ode_drive(ode_stepper *s, const double *t_eval, size_t n_eval, double *y_out,
                            ode_ev_run *run, const ode_observer *obs, size_t *k)
{
    ode_status st = ODE_SUCCESS;
    while (!s->done) {
        st = ode_stepper_step(s);
        if (st != ODE_SUCCESS) return st;
        if (obs->fn && obs->fn(s, obs->ctx)) return ODE_RHS_FAILED;
        double t_lim = s->t;
        ode_status est = run ? ode_events_step(s, run, &t_lim) : ODE_SUCCESS;
        if (est != ODE_SUCCESS && est != ODE_EVENT) return est;
        if (run) run->ev->t_end = t_lim;
        st = ode_sample(s, t_eval, n_eval, t_lim, y_out, k);
        if (st != ODE_SUCCESS) return st;
        if (est == ODE_EVENT) return ODE_EVENT;
    }
    return st;
}

static void ode_events_reset(ode_events *ev, double t0)
{
    ev->n_done = 0;
    ev->t_end = t0;
    ev->stop_event = -1;
    if (ev->hits)
        for (size_t i = 0; i < ev->count; i++) memset(&ev->hits[i], 0, sizeof ev->hits[i]);
}

ode_status ode_solve_observed(ode_rhs_fn f, void *ctx, size_t n, double t0, const double *y0,
                              double t1, const double *t_eval, size_t n_eval, double *y_out,
                              const ode_options *opt, ode_events *ev, ode_step_fn on_step,
                              void *step_ctx, ode_stats *stats)
{
    const ode_observer obs = {on_step, step_ctx};
    ode_status st = ODE_BAD_INPUT;
    size_t k = 0;
    ode_ev_run run = {0};
    ode_stepper *s = NULL;
    if (stats) memset(stats, 0, sizeof *stats);
    if (n_eval && (!t_eval || !y_out)) return ODE_BAD_INPUT;
    if (ev) ode_events_reset(ev, t0);
    if (n_eval && !ode_t_eval_valid(t_eval, n_eval, t0, t1)) goto fill; /* no sample is reached */
    if (ev && !ode_events_valid(ev, n)) goto fill;
    s = ode_stepper_new(f, ctx, n, t0, y0, t1, opt, &st);
    if (!s) goto fill;
    st = ODE_NO_MEMORY;
    if (ev && ode_ev_run_init(&run, ev, n, t0, y0)) goto fill;
    for (; k < n_eval && t_eval[k] <= t0; k++) ode_store(y_out, n, n_eval, k, y0);
    st = ode_drive(s, t_eval, n_eval, y_out, ev ? &run : NULL, &obs, &k);
fill:
    if (stats && s) *stats = s->stats;
    if (ev) ev->n_done = k;
    ode_stepper_free(s);
    free(run.mem);
    free(run.order);
    for (; k < n_eval; k++)
        for (size_t i = 0; i < n; i++) y_out[i * n_eval + k] = NAN;
    return st;
}

ode_status ode_solve_events(ode_rhs_fn f, void *ctx, size_t n, double t0, const double *y0,
                            double t1, const double *t_eval, size_t n_eval, double *y_out,
                            const ode_options *opt, ode_events *ev, ode_stats *stats)
{
    return ode_solve_observed(f, ctx, n, t0, y0, t1, t_eval, n_eval, y_out, opt, ev, NULL, NULL,
                              stats);
}

ode_status ode_solve(ode_rhs_fn f, void *ctx, size_t n, double t0, const double *y0, double t1,
                     const double *t_eval, size_t n_eval, double *y_out, const ode_options *opt,
                     ode_stats *stats)
{
    return ode_solve_events(f, ctx, n, t0, y0, t1, t_eval, n_eval, y_out, opt, NULL, stats);
}

ode_status ode_solve_fixed(ode_method m, ode_rhs_fn f, void *ctx, size_t n, double t0,
                           const double *y0, double h, long nsteps, double *y_end, ode_stats *stats)
{
    double atol = 1.0;
    ode_options opt;
    ode_status st;
    ode_options_default(&opt, &atol);
    opt.method = m;
    opt.first_step = h;
    if (!(h > 0.0) || nsteps < 0) return ODE_BAD_INPUT;
    ode_stepper *s = ode_stepper_new(f, ctx, n, t0, y0, t0 + h * (double)(nsteps + 1), &opt, &st);
    if (!s) return st;
    st = ODE_SUCCESS;
    for (long i = 0; i < nsteps && st == ODE_SUCCESS; i++) {
        if (i > 0) ode_fsal(s);
        if (ode_rk_stages(s, s->t, s->y, h, s->y_new) || ode_rk_last(s, s->t, h, s->y_new))
            st = ODE_RHS_FAILED;
        else
            ode_accept(s, t0 + h * (double)(i + 1), h);
    }
    memcpy(y_end, s->y, n * sizeof *y_end);
    if (stats) *stats = s->stats;
    ode_stepper_free(s);
    return st;
}
