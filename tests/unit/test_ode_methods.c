/*
** test_ode_methods.c: the methods added beside dopri5, rkf45 and dop853
** (tsit5, vern7, vern9) through the solver: observed orders of convergence
** on the Kepler problem, the accuracy of their continuous extensions on the
** pendulum, and the evaluation counts their tableaux imply. Bounds are set
** from the measurements quoted next to them with a margin of a few times.
*/
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ode.h"
#include "pendulum.h"
#include "rk_tableau.h"
#include "unit.h"

static const ode_method new_methods[] = {ODE_TSIT5, ODE_VERN7, ODE_VERN8, ODE_VERN9};
#define N_NEW 4

static ode_options m_opts(ode_method m, double rtol, const double *atol)
{
    ode_options o;
    double unused;
    ode_options_default(&o, &unused);
    o.method = m;
    o.rtol = rtol;
    o.atol = atol;
    o.n_atol = 1;
    return o;
}

static int kepler(double t, const double *y, double *dydt, void *ctx)
{
    (void)t;
    (void)ctx;
    double r2 = y[0] * y[0] + y[1] * y[1], r3 = r2 * sqrt(r2);
    dydt[0] = y[2];
    dydt[1] = y[3];
    dydt[2] = -y[0] / r3;
    dydt[3] = -y[1] / r3;
    return 0;
}

/* Kepler orbit of eccentricity e from pericentre (Kepler's equation by Newton). */
static void kepler_at(double e, double t, double *y)
{
    double E = t;
    for (int it = 0; it < 50; it++) {
        double dE = (E - e * sin(E) - t) / (1.0 - e * cos(E));
        E -= dE;
        if (fabs(dE) < 1e-16) break;
    }
    double s = sqrt(1.0 - e * e), den = 1.0 - e * cos(E);
    y[0] = cos(E) - e;
    y[1] = s * sin(E);
    y[2] = -sin(E) / den;
    y[3] = s * cos(E) / den;
}

static int pendulum_f(double t, const double *y, double *dydt, void *ctx)
{
    pendulum_rhs(ctx, t, y, dydt);
    return 0;
}

/* Least-squares slope of log err against log h over points with err in
** [lo, hi], from fixed-step runs over one period with n0 * 2^(i/4) steps. */
static double observed_order(ode_method m, double e, int periods, double n0, int count, double lo,
                             double hi, int *used)
{
    enum { NS_MAX = 24 };
    const double T = 2.0 * M_PI * periods;
    double y0[4], ex[4], y[4];
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int k = 0;
    kepler_at(e, 0.0, y0);
    for (int i = 0; i < count && i < NS_MAX; i++) {
        long nsteps = lround(n0 * pow(2.0, 0.25 * i));
        double h = T / (double)nsteps, err = 0.0;
        if (ode_solve_fixed(m, kepler, NULL, 4, 0.0, y0, h, nsteps, y, NULL) != ODE_SUCCESS)
            return NAN;
        kepler_at(e, h * (double)nsteps, ex);
        for (int c = 0; c < 4; c++) err = fmax(err, fabs(y[c] - ex[c]));
        if (!(err >= lo && err <= hi)) continue;
        sx += log(h);
        sy += log(err);
        sxx += log(h) * log(h);
        sxy += log(h) * log(err);
        k++;
    }
    *used = k;
    double p = k < 3 ? NAN : (k * sxy - sx * sy) / (k * sxx - sx * sx);
    printf("    order %s e=%.1f: observed %.3f (nominal %d) from %d points\n", ode_method_name(m),
           e, p, ode_method_order(m), k);
    return p;
}

static int harmonic(double t, const double *y, double *dydt, void *ctx)
{
    (void)t;
    (void)ctx;
    dydt[0] = y[1];
    dydt[1] = -y[0];
    return 0;
}

/* The same fit on y'' = -y over `periods` periods. */
static double harmonic_order(ode_method m, int periods, double n0, int count, double lo, double hi,
                             int *used)
{
    const double T = 2.0 * M_PI * periods, y0[2] = {1.0, 0.0};
    double sx = 0, sy = 0, sxx = 0, sxy = 0, y[2];
    int k = 0;
    for (int i = 0; i < count; i++) {
        long nsteps = lround(n0 * pow(2.0, 0.25 * i));
        double h = T / (double)nsteps;
        if (ode_solve_fixed(m, harmonic, NULL, 2, 0.0, y0, h, nsteps, y, NULL) != ODE_SUCCESS)
            return NAN;
        double te = h * (double)nsteps, err = fmax(fabs(y[0] - cos(te)), fabs(y[1] + sin(te)));
        if (!(err >= lo && err <= hi)) continue;
        sx += log(h);
        sy += log(err);
        sxx += log(h) * log(h);
        sxy += log(h) * log(err);
        k++;
    }
    *used = k;
    double p = k < 3 ? NAN : (k * sxy - sx * sy) / (k * sxx - sx * sx);
    printf("    order %s on y'' = -y, %d periods: observed %.3f (nominal %d) from %d points\n",
           ode_method_name(m), periods, p, ode_method_order(m), k);
    return p;
}

TEST(ode_methods_names_and_orders)
{
    static const char *const names[N_NEW] = {"tsit5", "vern7", "vern8", "vern9"};
    static const int orders[N_NEW] = {5, 7, 8, 9};
    for (int i = 0; i < N_NEW; i++) {
        ode_method m;
        CHECK(strcmp(ode_method_name(new_methods[i]), names[i]) == 0);
        CHECK(ode_method_parse(names[i], &m) == 0 && m == new_methods[i]);
        CHECK(ode_method_order(new_methods[i]) == orders[i]);
    }
    ode_method m;
    CHECK(ode_method_parse("vern6", &m) == -1);
}

TEST(ode_methods_order_of_convergence)
{
    int used = 0;
    /* tsit5 as dopri5 (e = 0.5 and 0.1, 100 and 20 .. 3200 steps). vern7 and
    ** vern9 reach round-off (1e-13) within a few doublings, so their window
    ** starts lower (1e-13) on the gentle orbit e = 0.1 with few steps. */
    for (int k = 0; k < 2; k++) {
        double p =
            observed_order(ODE_TSIT5, k ? 0.1 : 0.5, 1, k ? 20.0 : 100.0, 21, 1e-12, 1e-2, &used);
        CHECK_MSG(used >= 3, "only %d points", used);
        CHECK_NEAR(p, 5.0, 0.3);
    }
    double p7 = observed_order(ODE_VERN7, 0.1, 1, 16.0, 14, 1e-13, 1e-2, &used);
    CHECK_MSG(used >= 3, "only %d points", used);
    CHECK_NEAR(p7, 7.0, 0.3);
    /* vern8's 9th-order error terms are so small (its order-9 conditions
    ** fail by 4e-7) that on Kepler and the pendulum the h^10 terms rule
    ** down to its rounding floor (2e-13): slopes 9-12 there. On y'' = -y
    ** its error per step is (gamma_9 - 1/9!) z^9 + O(z^10) with z = i h,
    ** the z^9 term ahead for h < 1: 10 periods in 60 .. 240 steps. */
    double p8 = harmonic_order(ODE_VERN8, 10, 60.0, 9, 5e-12, 1e-6, &used);
    CHECK_MSG(used >= 3, "only %d points", used);
    CHECK_NEAR(p8, 8.0, 0.3);
    double p9 = harmonic_order(ODE_VERN9, 10, 80.0, 16, 1e-14, 1e-9, &used);
    CHECK_MSG(used >= 3, "only %d points", used);
    CHECK_NEAR(p9, 9.0, 0.3);
}

/* One adaptive run with dense output at PER interior points of every step:
** the largest error at the step ends and in the interior against a tight
** dop853 reference, and how well the interpolant meets the ends. */
typedef struct dense_errors {
    double ends, interior, meet;
    long steps;
} dense_errors;

static int dense_run(ode_method m, double rtol, dense_errors *out)
{
    enum { MAXP = 40000, PER = 3 };
    pendulum_params p;
    pendulum_params_default(&p);
    const double y0[4] = {0.30, 1.00, 0, 0}, t1 = 10.0, atol = 1e-3 * rtol;
    double *times = malloc(MAXP * sizeof *times), *vals = malloc(4 * MAXP * sizeof *vals);
    double *ref = malloc(4 * MAXP * sizeof *ref);
    char *is_end = malloc(MAXP);
    ode_options o = m_opts(m, rtol, &atol);
    ode_status st;
    ode_stepper *s = ode_stepper_new(pendulum_f, &p, 4, 0.0, y0, t1, &o, &st);
    int rc = -1;
    size_t np = 0;
    memset(out, 0, sizeof *out);
    if (!times || !vals || !ref || !is_end || !s) goto done;
    while (!ode_stepper_done(s) && np + PER + 1 < MAXP) {
        double yprev[4], yd[4];
        memcpy(yprev, ode_stepper_y(s), sizeof yprev);
        if (ode_stepper_step(s) != ODE_SUCCESS) goto done;
        double ta = ode_stepper_t_old(s), tb = ode_stepper_t(s);
        const double *y = ode_stepper_y(s);
        if (ode_stepper_dense(s, ta, yd) != ODE_SUCCESS) goto done;
        for (int i = 0; i < 4; i++) out->meet = fmax(out->meet, fabs(yd[i] - yprev[i]));
        if (ode_stepper_dense(s, tb, yd) != ODE_SUCCESS) goto done;
        for (int i = 0; i < 4; i++) out->meet = fmax(out->meet, fabs(yd[i] - y[i]));
        for (int q = 1; q <= PER + 1; q++) {
            double t = q <= PER ? ta + (tb - ta) * q / (PER + 1) : tb;
            if (q <= PER && ode_stepper_dense(s, t, yd) != ODE_SUCCESS) goto done;
            if (q > PER) memcpy(yd, y, sizeof yd);
            times[np] = t;
            is_end[np] = q > PER;
            for (int i = 0; i < 4; i++) vals[i * MAXP + np] = yd[i];
            np++;
        }
    }
    out->steps = ode_stepper_stats(s)->naccept;
    double ratol = 1e-15;
    ode_options ro = m_opts(ODE_DOP853, 1e-13, &ratol);
    if (!ode_stepper_done(s) ||
        ode_solve(pendulum_f, &p, 4, 0.0, y0, t1, times, np, ref, &ro, NULL) != ODE_SUCCESS)
        goto done;
    for (size_t k = 0; k < np; k++)
        for (int i = 0; i < 4; i++) {
            double r = ref[i * np + k], d = fabs(vals[i * MAXP + k] - r) / fmax(fabs(r), 1.0);
            if (is_end[k])
                out->ends = fmax(out->ends, d);
            else
                out->interior = fmax(out->interior, d);
        }
    rc = 0;
done:
    ode_stepper_free(s);
    free(times);
    free(vals);
    free(ref);
    free(is_end);
    return rc;
}

TEST(ode_methods_dense_output)
{
    /* Measured (pendulum case 4, t = 0..10, atol = 1e-3 rtol; rtol 1e-6,
    ** 1e-9): interior error / rtol, and / (error at the step ends):
    **   tsit5 4.9, 5.3 and x1.02, x1.06 (182, 734 steps)
    **   vern7 0.7, 0.5 and x1.05, x0.99 (95, 250 steps)
    **   vern9 2.9, 0.4 and x0.99, x1.08 (55, 114 steps)
    ** so the interpolants add nothing visible to the global error. At the
    ** step ends they meet the steps to 1.2e-14, 1.0e-12, 2.3e-11: rounding
    ** in coefficients of up to 1.2e3 (vern7) and 1.1e4 (vern9). */
    static const double rtols[2] = {1e-6, 1e-9};
    static const double C[N_NEW] = {20.0, 3.0, 10.0, 10.0}, F[N_NEW] = {1.5, 1.5, 1.5, 1.5};
    static const double meet[N_NEW] = {1e-13, 1e-11, 1e-8, 1e-10};
    for (int mi = 0; mi < N_NEW; mi++) {
        for (int r = 0; r < 2; r++) {
            dense_errors d;
            CHECK(dense_run(new_methods[mi], rtols[r], &d) == 0);
            printf("    dense %s rtol %.0e: ends meet to %.1e; error at step ends %.2e, interior "
                   "%.2e (%.1f rtol, x%.2f the ends), %ld steps\n",
                   ode_method_name(new_methods[mi]), rtols[r], d.meet, d.ends, d.interior,
                   d.interior / rtols[r], d.interior / d.ends, d.steps);
            CHECK_MSG(d.meet < meet[mi], "%s: interpolant misses the step ends by %.3g",
                      ode_method_name(new_methods[mi]), d.meet);
            CHECK(d.interior < C[mi] * rtols[r]);
            CHECK(d.interior < F[mi] * d.ends);
        }
    }
}

TEST(ode_methods_evaluation_counts)
{
    /* per step attempt: tsit5 6 (FSAL), vern7 10, vern8 13, vern9 16; and
    ** per step that uses the dense output: 0, 5, 7, 9 extra stages, once. */
    /* Per accepted step, per rejected one (the Verner pairs evaluate
    ** f(t + h, y_new), which has no error weight, only for a kept step),
    ** per step with dense output. */
    static const long per_accept[N_NEW] = {6, 10, 13, 16}, per_reject[N_NEW] = {6, 9, 12, 15},
                      per_dense[N_NEW] = {0, 5, 7, 9};
    pendulum_params p;
    pendulum_params_default(&p);
    const double y0[4] = {0.5, 2.0, 0, 0};
    double atol = 1e-8, yd[4];
    for (int mi = 0; mi < N_NEW; mi++) {
        ode_options o = m_opts(new_methods[mi], 1e-8, &atol);
        ode_status st;
        ode_stepper *s = ode_stepper_new(pendulum_f, &p, 4, 0.0, y0, 20.0, &o, &st);
        CHECK(s);
        long dense_steps = 0;
        while (!ode_stepper_done(s)) {
            CHECK(ode_stepper_step(s) == ODE_SUCCESS);
            if (ode_stepper_stats(s)->naccept % 3) continue;
            double ta = ode_stepper_t_old(s), tb = ode_stepper_t(s);
            CHECK(ode_stepper_dense(s, 0.5 * (ta + tb), yd) == ODE_SUCCESS);
            CHECK(ode_stepper_dense(s, 0.2 * ta + 0.8 * tb, yd) == ODE_SUCCESS);
            dense_steps++;
        }
        const ode_stats *ss = ode_stepper_stats(s);
        printf("    counts %s: nfev %ld, naccept %ld, nreject %ld, dense steps %ld\n",
               ode_method_name(new_methods[mi]), ss->nfev, ss->naccept, ss->nreject, dense_steps);
        CHECK(ss->nreject > 0 && dense_steps > 2);
        CHECK(ss->nfev == per_accept[mi] * ss->naccept + per_reject[mi] * ss->nreject + 2 +
                              per_dense[mi] * dense_steps);
        ode_stepper_free(s);
    }
}

/* Two copies of the pendulum side by side: 8 components, through the step
** routines' general-n code, where the pendulum alone (n = 4) takes their
** 4-component instantiation. */
static int pendulum_twice(double t, const double *y, double *dydt, void *ctx)
{
    pendulum_rhs(ctx, t, y, dydt);
    pendulum_rhs(ctx, t, y + 4, dydt + 4);
    return 0;
}

/* One trial step with a tableau's compiled routine over n components (the
** state y0 repeated n / 4 times); rows k (n values each) and the outputs. */
static int trial_step(const rk_tableau *tb, size_t n, double h, double *kmem, double *y_new,
                      double *err, double *err3, long *nfev)
{
    static const double y0[4] = {0.5, 2.0, 0.1, -0.3};
    pendulum_params p;
    pendulum_params_default(&p);
    double y[8], y_tmp[8];
    for (size_t i = 0; i < n; i++) y[i] = y0[i % 4];
    rk_step_io io = {n == 4 ? pendulum_f : pendulum_twice, &p, n, 0, {0}, y_tmp};
    for (int r = 0; r < RK_MAX_STAGES; r++) io.k[r] = kmem + (size_t)r * n;
    io.f(0.3, y, io.k[0], io.ctx);
    int rc = tb->step(&io, 0.3, y, h, y_new, err, err3);
    *nfev = io.nfev;
    return rc;
}

/* The 4-component instantiation of every step routine computes the same
** bits as the general one: stages, solution, error sums, for a few step
** sizes. (A whole solve cannot show it: the RMS norm over two copies sums
** in another order.) */
TEST(ode_methods_four_components_same_bits_as_general_n)
{
    const rk_tableau *tabs[] = {&rk_dopri5, &rk_rkf45, &rk_dop853, &rk_tsit5,
                                &rk_vern7,  &rk_vern8, &rk_vern9};
    for (size_t ti = 0; ti < sizeof tabs / sizeof tabs[0]; ti++) {
        const rk_tableau *tb = tabs[ti];
        for (double h = 0.01; h < 1.0; h *= 4.0) {
            double k4[RK_MAX_STAGES * 4] = {0}, k8[RK_MAX_STAGES * 8] = {0};
            double yn4[4], yn8[8], e4[4], e8[8], e34[4] = {0}, e38[8] = {0};
            long nf4, nf8;
            CHECK(trial_step(tb, 4, h, k4, yn4, e4, e34, &nf4) == 0);
            CHECK(trial_step(tb, 8, h, k8, yn8, e8, e38, &nf8) == 0);
            int same = nf4 == nf8;
            for (int r = 0; r <= tb->stages; r++)
                for (int half = 0; half < 2; half++)
                    same &= memcmp(k4 + r * 4, k8 + r * 8 + half * 4, 4 * sizeof(double)) == 0;
            for (int half = 0; half < 2; half++) {
                same &= memcmp(yn4, yn8 + half * 4, sizeof yn4) == 0;
                same &= memcmp(e4, e8 + half * 4, sizeof e4) == 0;
                same &= memcmp(e34, e38 + half * 4, sizeof e34) == 0;
            }
            CHECK_MSG(same, "%s h %g: n = 4 and n = 8 differ", tb->name, h);
        }
    }
}
