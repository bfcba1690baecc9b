/*
** ode_bench.c: the measuring half of `make bench`'s ODE section.
**
** Solves the standard pendulum (y0 = [0.5, 1.2, 0, 0], t = 0..100, end
** point only) with our seven methods (ode_solve) and with GSL odeiv2's
** rkf45, rkck and rk8pd, at every tolerance given on the command line
** (rtol = atol = TOL), and prints one JSON document on stdout: per solver
** and tolerance the median time per solve (CPU time of the solving
** thread), RHS evaluations, accepted and rejected steps, the end point and
** its error against a reference. The
** report (ode_report.py) joins this with SciPy's numbers and prints the
** tables, ratios and PASS/MISSED lines; ode.sh runs both.
**
** The reference end point is our dop853 at rtol 2.2e-14, atol 1e-16,
** cross-checked by an independent computation: classical RK4 in long
** double (its own copy of the equations of motion, 64-bit mantissa) with
** 2^20 and 2^21 fixed steps, Richardson-extrapolated. The two must agree to
** REF_AGREE or the program fails, because the error column would then be
** measuring the reference instead of the solvers.
**
** usage: ode_bench [--min-time SECONDS] TOL...
** Exit status: 0, or 1 when a solve fails or the references disagree.
*/
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>

#include "ode.h"
#include "pendulum.h"

#define T_END 100.0
/* Local errors grow 100-fold and more over the span: dop853 at rtol
** 1e-13 lands 1e-11 away from the long-double solution, at the rtol floor
** (100 eps, ode.h) about 3e-12 away. So the reference runs at the floor. */
#define REF_RTOL (100.0 * DBL_EPSILON)
#define REF_ATOL 1e-16
#define REF_AGREE 1e-11     /* the two references must agree to this (max abs) */
#define RK4_LOG2_STEPS 20   /* coarse long-double run: 2^20 steps, fine: 2^21 */
#define MIN_REPEATS 5
#define MAX_REPEATS 20000 /* per cell; 0.3 s of the fastest solve is ~1500 */
#define GSL_HSTART 1e-6     /* GSL has no automatic first step; see bench_gsl */

static const double bench_y0[PENDULUM_DIM] = {0.5, 1.2, 0.0, 0.0};

/* ---- the problem, through callbacks that count evaluations -------------- */

typedef struct bench_ctx {
    pendulum_params p;
    long nfev;
} bench_ctx;

/* The same body serves both libraries: only the signatures differ. */
static int bench_rhs_ours(double t, const double *y, double *dydt, void *ctx)
{
    bench_ctx *c = ctx;
    c->nfev++;
    pendulum_rhs(&c->p, t, y, dydt);
    return 0;
}

static int bench_rhs_gsl(double t, const double y[], double dydt[], void *ctx)
{
    bench_ctx *c = ctx;
    c->nfev++;
    pendulum_rhs(&c->p, t, y, dydt);
    return GSL_SUCCESS;
}

/* ---- solvers ------------------------------------------------------------ */

typedef struct bench_solver {
    const char *name;                /* as reported */
    const char *impl;                /* "pendulumd" or "gsl" */
    ode_method method;               /* ours */
    const gsl_odeiv2_step_type *gsl; /* NULL for ours */
} bench_solver;

typedef struct bench_run {
    double y[PENDULUM_DIM];
    long nfev, naccept, nreject;
} bench_run;

/* One solve with our solver. Returns 0 on success. */
static int bench_ours(ode_method m, double rtol, double atol, bench_run *r)
{
    bench_ctx ctx;
    ode_options opt;
    ode_stats st;
    double t_eval = T_END, a;
    pendulum_params_default(&ctx.p);
    ctx.nfev = 0;
    ode_options_default(&opt, &a); /* writes solve_ivp's default atol into a */
    a = atol;
    opt.method = m;
    opt.rtol = rtol;
    double out[PENDULUM_DIM];
    ode_status s = ode_solve(bench_rhs_ours, &ctx, PENDULUM_DIM, 0.0, bench_y0, T_END, &t_eval, 1,
                             out, &opt, &st);
    if (s != ODE_SUCCESS) {
        fprintf(stderr, "event=solve_failed solver=%s tol=%g status=%s\n", ode_method_name(m),
                rtol, ode_status_name(s));
        return -1;
    }
    if (st.nfev != ctx.nfev) {
        fprintf(stderr, "event=nfev_mismatch solver=%s stats=%ld callback=%ld\n",
                ode_method_name(m), st.nfev, ctx.nfev);
        return -1;
    }
    memcpy(r->y, out, sizeof out);
    r->nfev = ctx.nfev;
    r->naccept = st.naccept;
    r->nreject = st.nreject;
    return 0;
}

/* One solve with GSL odeiv2 through its driver.
**
** Error control: gsl_odeiv2_driver_alloc_y_new(eps_abs = atol, eps_rel =
** rtol), i.e. the standard control with a_y = 1, a_dydt = 0. Its per
** component scale D_i = eps_abs + eps_rel |y_i| is exactly our (and
** solve_ivp's) atol + rtol |y_i|, so the two codes are asked the same
** question. The remaining differences are GSL's own design and are left as
** they are: GSL takes the max norm over components (ours the RMS, so at the
** same nominal tolerance GSL is up to sqrt(4) = 2 times stricter), accepts
** a step while that ratio is <= 1.1, grows the step at most 5x (ours 10x)
** and only when the ratio is below 0.5. The yp (a_dydt = 1) or scaled
** variants would add an h |y'| term that ours does not have, so they are not
** the equivalent. GSL has no automatic first step: GSL_HSTART is small and
** the driver grows it 5x per step, so the ramp-up costs a handful of steps
** out of thousands.
**
** GSL's evolve counts attempted steps in count and rejections in
** failed_steps; accepted = count - failed_steps. The driver is allocated per
** solve, as ode_solve allocates its stepper per solve. */
static int bench_gsl(const gsl_odeiv2_step_type *type, double rtol, double atol, bench_run *r)
{
    bench_ctx ctx;
    pendulum_params_default(&ctx.p);
    ctx.nfev = 0;
    gsl_odeiv2_system sys = {bench_rhs_gsl, NULL, PENDULUM_DIM, &ctx};
    gsl_odeiv2_driver *d = gsl_odeiv2_driver_alloc_y_new(&sys, type, GSL_HSTART, atol, rtol);
    if (!d) {
        fprintf(stderr, "event=gsl_alloc_failed solver=%s\n", type->name);
        return -1;
    }
    double t = 0.0, y[PENDULUM_DIM];
    memcpy(y, bench_y0, sizeof y);
    int s = gsl_odeiv2_driver_apply(d, &t, T_END, y);
    if (s != GSL_SUCCESS || t != T_END) {
        fprintf(stderr, "event=solve_failed solver=gsl_%s tol=%g status=%d t=%.17g\n", type->name,
                rtol, s, t);
        gsl_odeiv2_driver_free(d);
        return -1;
    }
    memcpy(r->y, y, sizeof y);
    r->nfev = ctx.nfev;
    r->naccept = (long)(d->e->count - d->e->failed_steps);
    r->nreject = (long)d->e->failed_steps;
    gsl_odeiv2_driver_free(d);
    return 0;
}

static int bench_solve(const bench_solver *sv, double tol, bench_run *r)
{
    return sv->gsl ? bench_gsl(sv->gsl, tol, tol, r) : bench_ours(sv->method, tol, tol, r);
}

/* ---- timing ------------------------------------------------------------- */

/* CPU time of this thread, not wall time: the machine is shared, and a
** solve that outlasts the scheduler's slice (a few ms) is otherwise timed
** with the other processes' turns in it (measured: the cells above ~2 ms
** came out 5-8 times slower per evaluation than their neighbours). GSL's
** solves and ours are timed the same way. */
static double bench_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int bench_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double bench_median(double *v, long n)
{
    qsort(v, (size_t)n, sizeof *v, bench_cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Every cell (solver x tolerance) of the sweep: a first (untimed) solve
** per cell gives runs[c] and warms caches, then rounds in which each cell
** that still needs samples solves once, until each has MIN_REPEATS solves
** and min_time seconds. Interleaving all the cells, not only the solvers of
** one tolerance, means that a change in the machine's load (it is shared)
** hits every cell alike, also the ones at other tolerances that the
** work-precision interpolation (ode_report.py) joins with this one. Cell
** c = tolerance index * nsolvers + solver. times: ncells rows of
** MAX_REPEATS. Writes the medians into med[c] and the counts into reps[c];
** returns -1 on a failed solve. */
static int bench_time_all(const bench_solver *solvers, size_t nsolvers, const double *tols,
                          size_t ntol, double min_time, double *times, bench_run *runs,
                          double *med, long *reps)
{
    bench_run scratch;
    size_t ncells = nsolvers * ntol;
    double *total = calloc(ncells, sizeof *total);
    if (!total) return -1;
    int rc = 0;
    for (size_t c = 0; c < ncells && !rc; c++) {
        rc = bench_solve(&solvers[c % nsolvers], tols[c / nsolvers], &runs[c]);
        reps[c] = 0;
    }
    for (int busy = !rc; busy;) {
        busy = 0;
        for (size_t c = 0; c < ncells; c++) {
            if ((reps[c] >= MIN_REPEATS && total[c] >= min_time) || reps[c] >= MAX_REPEATS)
                continue;
            busy = 1;
            double t0 = bench_now();
            if (bench_solve(&solvers[c % nsolvers], tols[c / nsolvers], &scratch)) {
                rc = -1;
                busy = 0;
                break;
            }
            double dt = bench_now() - t0;
            times[c * MAX_REPEATS + (size_t)reps[c]++] = dt;
            total[c] += dt;
        }
    }
    for (size_t c = 0; c < ncells && !rc; c++)
        med[c] = bench_median(times + c * MAX_REPEATS, reps[c]);
    free(total);
    return rc;
}

/* ---- the long-double cross-check ------------------------------------------ */

/* pendulum_rhs (core/pendulum.c, docs/MODEL.md) again, in long double: the
** reference has to be independent of the double-precision code it checks. */
static void ref_rhs(const pendulum_params *p, long double t, const long double *y, long double *f)
{
    long double s = sinl(y[1]), c = cosl(y[1]);
    long double M = p->M, m = p->m, l = p->l, K = (long double)p->k1 + p->k2;
    long double force = p->F0 != 0.0 ? p->F0 * cosl(p->Omega * t) : 0.0L;
    long double D = M + m * s * s;
    long double R1 = m * l * y[3] * y[3] * s - K * y[0] + force - p->c_x * y[2];
    long double R2 = -p->g * s - p->c_theta * y[3] / (m * l);
    f[0] = y[2];
    f[1] = y[3];
    f[2] = (R1 - m * c * R2) / D;
    f[3] = ((M + m) * R2 - c * R1) / (l * D);
}

/* Classical RK4 in long double, nsteps equal steps over [0, T_END]. */
static void ref_rk4(const pendulum_params *p, long nsteps, long double *y)
{
    long double h = (long double)T_END / nsteps, k1[4], k2[4], k3[4], k4[4], tmp[4];
    for (int i = 0; i < 4; i++) y[i] = bench_y0[i];
    for (long n = 0; n < nsteps; n++) {
        long double t = n * h;
        ref_rhs(p, t, y, k1);
        for (int i = 0; i < 4; i++) tmp[i] = y[i] + 0.5L * h * k1[i];
        ref_rhs(p, t + 0.5L * h, tmp, k2);
        for (int i = 0; i < 4; i++) tmp[i] = y[i] + 0.5L * h * k2[i];
        ref_rhs(p, t + 0.5L * h, tmp, k3);
        for (int i = 0; i < 4; i++) tmp[i] = y[i] + h * k3[i];
        ref_rhs(p, t + h, tmp, k4);
        for (int i = 0; i < 4; i++) y[i] += h / 6.0L * (k1[i] + 2.0L * (k2[i] + k3[i]) + k4[i]);
    }
}

static double bench_max_abs_diff(const double *a, const double *b)
{
    double m = 0.0;
    for (int i = 0; i < PENDULUM_DIM; i++) m = fmax(m, fabs(a[i] - b[i]));
    return m;
}

typedef struct bench_ref {
    double y[PENDULUM_DIM];       /* dop853 at REF_RTOL/REF_ATOL: the reference */
    double y_rk4[PENDULUM_DIM];   /* long-double RK4, Richardson-extrapolated */
    double rk4_richardson;        /* |fine - coarse| / 15: error estimate of the fine run */
    double agreement;             /* max |y - y_rk4| */
    long nfev;
    double seconds;
} bench_ref;

static int bench_reference(bench_ref *ref)
{
    bench_run r;
    double t0 = bench_now();
    if (bench_ours(ODE_DOP853, REF_RTOL, REF_ATOL, &r)) return -1;
    memcpy(ref->y, r.y, sizeof r.y);
    ref->nfev = r.nfev;
    pendulum_params p;
    pendulum_params_default(&p);
    long double coarse[4], fine[4];
    ref_rk4(&p, 1L << RK4_LOG2_STEPS, coarse);
    ref_rk4(&p, 1L << (RK4_LOG2_STEPS + 1), fine);
    ref->rk4_richardson = 0.0;
    for (int i = 0; i < 4; i++) {
        long double d = (fine[i] - coarse[i]) / 15.0L;
        ref->y_rk4[i] = (double)(fine[i] + d);
        ref->rk4_richardson = fmax(ref->rk4_richardson, (double)fabsl(d));
    }
    ref->agreement = bench_max_abs_diff(ref->y, ref->y_rk4);
    ref->seconds = bench_now() - t0;
    return 0;
}

/* ---- output ------------------------------------------------------------- */

static void bench_print_vec(const char *key, const double *v)
{
    printf("\"%s\": [%.17g, %.17g, %.17g, %.17g]", key, v[0], v[1], v[2], v[3]);
}

int main(int argc, char **argv)
{
    double min_time = 0.3;
    int first_tol = 1;
    if (argc > 2 && strcmp(argv[1], "--min-time") == 0) {
        min_time = atof(argv[2]);
        first_tol = 3;
    }
    if (first_tol >= argc) {
        fprintf(stderr, "usage: ode_bench [--min-time SECONDS] TOL...\n");
        return 2;
    }
    gsl_set_error_handler_off();
    const bench_solver solvers[] = {
        {"dopri5", "pendulumd", ODE_DOPRI5, NULL},
        {"rkf45", "pendulumd", ODE_RKF45, NULL},
        {"dop853", "pendulumd", ODE_DOP853, NULL},
        {"tsit5", "pendulumd", ODE_TSIT5, NULL},
        {"vern7", "pendulumd", ODE_VERN7, NULL},
        {"vern8", "pendulumd", ODE_VERN8, NULL},
        {"vern9", "pendulumd", ODE_VERN9, NULL},
        {"gsl_rkf45", "gsl", ODE_DOPRI5, gsl_odeiv2_step_rkf45},
        {"gsl_rkck", "gsl", ODE_DOPRI5, gsl_odeiv2_step_rkck},
        {"gsl_rk8pd", "gsl", ODE_DOPRI5, gsl_odeiv2_step_rk8pd},
    };
    size_t nsolvers = sizeof solvers / sizeof solvers[0];
    size_t ntol = (size_t)(argc - first_tol), ncells = nsolvers * ntol;
    double *tols = malloc(ntol * sizeof *tols), *med = malloc(ncells * sizeof *med);
    double *times = malloc(ncells * MAX_REPEATS * sizeof *times);
    bench_run *runs = malloc(ncells * sizeof *runs);
    long *reps = malloc(ncells * sizeof *reps);
    int failed = !tols || !med || !times || !runs || !reps;
    for (size_t a = 0; a < ntol && !failed; a++) tols[a] = atof(argv[first_tol + (int)a]);

    bench_ref ref;
    if (failed || bench_reference(&ref)) {
        free(tols), free(med), free(times), free(runs), free(reps);
        return 1;
    }
    fprintf(stderr, "event=reference agreement=%.3g rk4_richardson=%.3g seconds=%.2f\n",
            ref.agreement, ref.rk4_richardson, ref.seconds);
    printf("{\n\"t_end\": %.17g,\n", T_END);
    bench_print_vec("y0", bench_y0);
    printf(",\n\"reference\": {");
    bench_print_vec("y", ref.y);
    printf(", ");
    bench_print_vec("y_rk4_ld", ref.y_rk4);
    printf(", \"method\": \"dop853 rtol %g atol %g\", \"nfev\": %ld, \"cross_check\": "
           "\"classical RK4 in long double, 2^%d and 2^%d steps, Richardson-extrapolated\", "
           "\"rk4_richardson_estimate\": %.3g, \"agreement\": %.3g, \"required\": %.3g},\n",
           REF_RTOL, REF_ATOL, ref.nfev, RK4_LOG2_STEPS, RK4_LOG2_STEPS + 1, ref.rk4_richardson,
           ref.agreement, REF_AGREE);
    printf("\"min_time\": %g,\n\"results\": [", min_time);
    failed = !(ref.agreement <= REF_AGREE);
    if (failed)
        fprintf(stderr, "event=reference_disagrees agreement=%.3g required=%.3g\n", ref.agreement,
                REF_AGREE);
    if (!failed && bench_time_all(solvers, nsolvers, tols, ntol, min_time, times, runs, med, reps))
        failed = 1;
    for (size_t c = 0; c < ncells && !failed; c++) {
        const bench_solver *sv = &solvers[c % nsolvers];
        const bench_run *r = &runs[c];
        double tol = tols[c / nsolvers];
        printf("%s\n{\"solver\": \"%s\", \"impl\": \"%s\", \"tol\": %g, \"time\": %.6g, "
               "\"repeats\": %ld, \"nfev\": %ld, \"naccept\": %ld, \"nreject\": %ld, "
               "\"err\": %.6g, ",
               c ? "," : "", sv->name, sv->impl, tol, med[c], reps[c], r->nfev, r->naccept,
               r->nreject, bench_max_abs_diff(r->y, ref.y));
        bench_print_vec("y", r->y);
        printf("}");
        fprintf(stderr, "event=cell solver=%s tol=%g time_us=%.1f repeats=%ld nfev=%ld\n",
                sv->name, tol, 1e6 * med[c], reps[c], r->nfev);
    }
    printf("\n]\n}\n");
    free(tols), free(med), free(times), free(runs), free(reps);
    return failed ? 1 : 0;
}
