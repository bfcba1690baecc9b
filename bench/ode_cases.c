/*
** ode_cases.c: which method to use by default, measured on the product's
** own use: the five standard cases of data/cases.json (standard
** parameters, t = 0..10, 1001 output points from the dense output, as a
** simulation spec without options asks for), at rtol 1e-6 .. 1e-9 with
** atol = rtol / 1000 (the default spec's ratio: 1e-9 and 1e-12).
**
** Per method and tolerance it prints the CPU time of the five solves
** (median over interleaved rounds, as ode_bench.c times), their RHS
** evaluations (the dense output's extra stages included: at 1001 points
** nearly every step has an output time) and the largest error over all
** output points and components against dop853 at the rtol floor. A second
** table gives each method's time to reach the errors the default (dopri5)
** reaches, interpolated in log-log between the tolerances, as
** ode_report.py does for the end-point bench.
**
** The initial conditions are repeated here, not read from the JSON file
** (the bench programs link only core/, which has no JSON); the names match.
** usage: ode_cases [--min-time SECONDS]. Exit status 0, or 1 on a failed solve.
*/
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "ode.h"
#include "pendulum.h"

#define N_CASES  5
#define N_PTS    1001
#define T1       10.0
#define N_TOLS   4
#define REPS_MAX 2000

static const double cases_y0[N_CASES][PENDULUM_DIM] = {
    {0.05, 0.05, 0.0, 0.0}, {0.10, -0.20, 0.0, 0.0}, {0.0, 0.5, 0.5, 0.0},
    {0.30, 1.00, 0.0, 0.0}, {0.50, 2.00, 0.0, 0.0},
};
static const double cases_tols[N_TOLS] = {1e-6, 1e-7, 1e-8, 1e-9};

static int cases_rhs(double t, const double *y, double *dydt, void *ctx)
{
    pendulum_rhs(ctx, t, y, dydt);
    return 0;
}

static double cases_cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The five cases with one method and tolerance: the outputs (N_CASES x 4 x
** N_PTS) and the evaluations. Returns 0, or -1 on a failed solve. */
static int cases_solve(ode_method m, double rtol, double atol, const double *t_eval, double *out,
                       long *nfev)
{
    pendulum_params p;
    pendulum_params_default(&p);
    ode_options o;
    double a;
    ode_options_default(&o, &a);
    a = atol;
    o.method = m;
    o.rtol = rtol;
    *nfev = 0;
    for (int c = 0; c < N_CASES; c++) {
        ode_stats st;
        if (ode_solve(cases_rhs, &p, PENDULUM_DIM, 0.0, cases_y0[c], T1, t_eval, N_PTS,
                      out + (size_t)c * PENDULUM_DIM * N_PTS, &o, &st) != ODE_SUCCESS)
            return -1;
        *nfev += st.nfev;
    }
    return 0;
}

static double cases_max_err(const double *a, const double *b)
{
    double e = 0.0;
    for (size_t i = 0; i < (size_t)N_CASES * PENDULUM_DIM * N_PTS; i++)
        e = fmax(e, fabs(a[i] - b[i]));
    return e;
}

static int cases_cmp(const void *x, const void *y)
{
    double a = *(const double *)x, b = *(const double *)y;
    return (a > b) - (a < b);
}

/* log-log interpolation of cost against error between consecutive
** tolerances that bracket `target` (loosest first); -1 when none does. */
static double cases_cost_at(const double *err, const double *cost, double target)
{
    if (err[0] <= target) return cost[0];
    for (int k = 0; k + 1 < N_TOLS; k++) {
        if (err[k] >= target && target >= err[k + 1] && err[k] > err[k + 1]) {
            double w = log(err[k] / target) / log(err[k] / err[k + 1]);
            return exp((1 - w) * log(cost[k]) + w * log(cost[k + 1]));
        }
    }
    return -1.0;
}

int main(int argc, char **argv)
{
    double min_time = 0.3;
    if (argc == 3 && strcmp(argv[1], "--min-time") == 0) min_time = atof(argv[2]);
    size_t nout = (size_t)N_CASES * PENDULUM_DIM * N_PTS;
    double t_eval[N_PTS], *ref = malloc(nout * sizeof *ref), *out = malloc(nout * sizeof *out);
    double *times = malloc((size_t)ODE_N_METHODS * N_TOLS * REPS_MAX * sizeof *times);
    double err[ODE_N_METHODS][N_TOLS], med[ODE_N_METHODS][N_TOLS], total[ODE_N_METHODS][N_TOLS];
    long nfev[ODE_N_METHODS][N_TOLS], reps[ODE_N_METHODS][N_TOLS], nref;
    int rc = !ref || !out || !times;
    for (int k = 0; k < N_PTS; k++) t_eval[k] = T1 * (double)k / (N_PTS - 1);
    if (!rc) rc = cases_solve(ODE_DOP853, 100.0 * DBL_EPSILON, 1e-16, t_eval, ref, &nref);
    for (int m = 0; m < ODE_N_METHODS && !rc; m++)
        for (int k = 0; k < N_TOLS && !rc; k++) {
            double tol = cases_tols[k];
            rc = cases_solve((ode_method)m, tol, 1e-3 * tol, t_eval, out, &nfev[m][k]);
            err[m][k] = cases_max_err(out, ref);
            reps[m][k] = 0;
            total[m][k] = 0.0;
        }
    /* Rounds over every cell until each has 5 solves and min_time seconds. */
    for (int busy = !rc; busy && !rc;) {
        busy = 0;
        for (int c = 0; c < ODE_N_METHODS * N_TOLS && !rc; c++) {
            int m = c / N_TOLS, k = c % N_TOLS;
            if ((reps[m][k] >= 5 && total[m][k] >= min_time) || reps[m][k] >= REPS_MAX) continue;
            busy = 1;
            long nf;
            double t0 = cases_cpu();
            rc = cases_solve((ode_method)m, cases_tols[k], 1e-3 * cases_tols[k], t_eval, out, &nf);
            double dt = cases_cpu() - t0;
            times[(size_t)c * REPS_MAX + (size_t)reps[m][k]++] = dt;
            total[m][k] += dt;
        }
    }
    if (rc) {
        fprintf(stderr, "ode_cases: a solve failed\n");
    } else {
        printf("standard cases (data/cases.json: 5 initial conditions, t = 0..10, %d output "
               "points), atol = rtol / 1000;\nCPU time of the five solves (median), RHS "
               "evaluations, max error over all outputs vs dop853 at the rtol floor\n",
               N_PTS);
        printf("%-8s", "method");
        for (int k = 0; k < N_TOLS; k++) printf("   rtol %-25.0e", cases_tols[k]);
        printf("\n");
        for (int m = 0; m < ODE_N_METHODS; m++) {
            printf("%-8s", ode_method_name((ode_method)m));
            for (int k = 0; k < N_TOLS; k++) {
                size_t c = (size_t)m * N_TOLS + (size_t)k;
                qsort(times + c * REPS_MAX, (size_t)reps[m][k], sizeof *times, cases_cmp);
                med[m][k] = times[c * REPS_MAX + (size_t)reps[m][k] / 2];
                printf("   %7.1f us %6ld %8.1e  ", 1e6 * med[m][k], nfev[m][k], err[m][k]);
            }
            printf("\n");
        }
        printf("time to dopri5's error at each rtol, interpolated (x dopri5's time)\n");
        for (int m = 0; m < ODE_N_METHODS; m++) {
            printf("%-8s", ode_method_name((ode_method)m));
            for (int k = 0; k < N_TOLS; k++) {
                double t = cases_cost_at(err[m], med[m], err[ODE_DOPRI5][k]);
                if (t < 0)
                    printf("   %-31s", "not reached");
                else
                    printf("   %7.1f us x%-19.2f", 1e6 * t, t / med[ODE_DOPRI5][k]);
            }
            printf("\n");
        }
    }
    free(ref);
    free(out);
    free(times);
    return rc ? 1 : 0;
}
