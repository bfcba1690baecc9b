/*
** test_ode.c: the Runge-Kutta solver (core/ode.h) against problems with
** known answers: orders of convergence on the Kepler problem, adaptive
** accuracy on the harmonic oscillator, the linearised pendulum's normal
** modes, the Arenstorf orbit, energy conservation and dissipation, dense
** output, statistics and failure statuses.
**
** Every bound below was set from a measurement (quoted next to it) with a
** safety margin of a few times, never loose enough that a wrong
** coefficient or a broken controller would still pass.
*/
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ode.h"
#include "pendulum.h"
#include "sim.h"
#include "unit.h"

static const ode_method all_methods[] = {ODE_DOPRI5, ODE_RKF45, ODE_DOP853};
#define N_METHODS 3

static ode_options opts(ode_method m, double rtol, const double *atol)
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

static double max_abs_diff(const double *a, const double *b, size_t n)
{
    double d = 0.0;
    for (size_t i = 0; i < n; i++) d = fmax(d, fabs(a[i] - b[i]));
    return d;
}

/* ---- problems ---------------------------------------------------------- */

/* Kepler two-body problem, state (q1, q2, p1, p2), q'' = -q / |q|^3. */
static int kepler_rhs(double t, const double *y, double *dydt, void *ctx)
{
    (void)t;
    (void)ctx;
    double r2 = y[0] * y[0] + y[1] * y[1];
    double r3 = r2 * sqrt(r2);
    dydt[0] = y[2];
    dydt[1] = y[3];
    dydt[2] = -y[0] / r3;
    dydt[3] = -y[1] / r3;
    return 0;
}

/* Exact Kepler orbit of eccentricity e started at pericentre, via Kepler's
** equation E - e sin E = t solved by Newton. */
static void kepler_exact(double e, double t, double *y)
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

/* y'' = -w^2 y as (y, y'). */
static int harmonic_rhs(double t, const double *y, double *dydt, void *ctx)
{
    (void)t;
    double w = *(const double *)ctx;
    dydt[0] = y[1];
    dydt[1] = -w * w * y[0];
    return 0;
}

static int pendulum_cb(double t, const double *y, double *dydt, void *ctx)
{
    pendulum_rhs(ctx, t, y, dydt);
    return 0;
}

/* Restricted three-body problem (HNW I, eq. II.0.1), state (y1, y2, y1', y2'). */
#define ARENSTORF_MU 0.012277471
static int arenstorf_rhs(double t, const double *y, double *dydt, void *ctx)
{
    (void)t;
    (void)ctx;
    const double mu = ARENSTORF_MU, mup = 1.0 - mu;
    double a = (y[0] + mu) * (y[0] + mu) + y[1] * y[1];
    double b = (y[0] - mup) * (y[0] - mup) + y[1] * y[1];
    double D1 = a * sqrt(a), D2 = b * sqrt(b);
    dydt[0] = y[2];
    dydt[1] = y[3];
    dydt[2] = y[0] + 2.0 * y[3] - mup * (y[0] + mu) / D1 - mu * (y[0] - mup) / D2;
    dydt[3] = y[1] - 2.0 * y[2] - mup * y[1] / D1 - mu * y[1] / D2;
    return 0;
}
static const double arenstorf_y0[4] = {0.994, 0.0, 0.0, -2.00158510637908252240537862224};
static const double arenstorf_T = 17.0652165601579625588917206249;

/* ---- 1. order of convergence ------------------------------------------ */

/* Least-squares slope of log(err) against log(h) over the points with err in
** [1e-12, 1e-2]; returns NAN when fewer than 3 qualify. */
static double fitted_order(const double *h, const double *err, int n, int *used)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int k = 0;
    for (int i = 0; i < n; i++) {
        if (!(err[i] >= 1e-12 && err[i] <= 1e-2)) continue;
        double x = log(h[i]), y = log(err[i]);
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        k++;
    }
    *used = k;
    if (k < 3) return NAN;
    return (k * sxy - sx * sy) / (k * sxx - sx * sx);
}

/* Observed order of ode_solve_fixed on Kepler with eccentricity e over one
** period, with nsteps = n0 * 2^(i/4), i = 0..count-1. */
static double kepler_order(ode_method m, double e, double n0, int count, int *used)
{
    enum { NS_MAX = 24 };
    const double T = 2.0 * M_PI;
    double y0[4], exact[4], y[4], hs[NS_MAX], errs[NS_MAX];
    kepler_exact(e, 0.0, y0);
    for (int i = 0; i < count && i < NS_MAX; i++) {
        long nsteps = lround(n0 * pow(2.0, 0.25 * i));
        ode_stats st;
        hs[i] = T / (double)nsteps;
        if (ode_solve_fixed(m, kepler_rhs, NULL, 4, 0.0, y0, hs[i], nsteps, y, &st) !=
                ODE_SUCCESS ||
            st.naccept != nsteps || st.nreject != 0)
            return NAN;
        kepler_exact(e, hs[i] * (double)nsteps, exact);
        errs[i] = max_abs_diff(y, exact, 4);
    }
    double p = fitted_order(hs, errs, count, used);
    printf("    order %s e=%.1f: observed %.3f (nominal %d) from %d points\n", ode_method_name(m),
           e, p, ode_method_order(m), *used);
    return p;
}

TEST(ode_order_of_convergence_kepler)
{
    const double e = 0.5;
    double y0[4], exact[4];
    kepler_exact(e, 0.0, y0);
    CHECK_NEAR(y0[0], 1.0 - e, 1e-15);
    CHECK_NEAR(y0[3], sqrt((1.0 + e) / (1.0 - e)), 1e-15);
    kepler_exact(e, 2.0 * M_PI, exact);
    CHECK(max_abs_diff(exact, y0, 4) < 1e-14); /* the exact solution is periodic */
    CHECK(ode_method_order(ODE_DOPRI5) == 5 && ode_method_order(ODE_RKF45) == 5 &&
          ode_method_order(ODE_DOP853) == 8);
    /* e = 0.5, 100..3200 steps. Below ~100 steps the pericentre passage
    ** (time scale r^1.5 = 0.35) is under-resolved and the error curve has a
    ** bump (rkf45 fitted 4.64 when 20..905 steps were used). Measured:
    ** dopri5 5.14, rkf45 4.95 (e = 0.5); dopri5 5.03, rkf45 5.10 (e = 0.1);
    ** dop853 7.52 (e = 0.5, 6 points), 7.85 (e = 0.1, 5 points). */
    int used = 0;
    for (int mi = 0; mi < 2; mi++) {
        double p = kepler_order(all_methods[mi], e, 100.0, 21, &used);
        CHECK_MSG(used >= 3, "only %d points in the window", used);
        CHECK_NEAR(p, (double)ode_method_order(all_methods[mi]), 0.3);
    }
    /* dop853 leaves the window (error < 1e-12) before its asymptotic regime
    ** on e = 0.5: local slopes rise 7.2, 7.4, 7.6, 7.7 between 113 and 226
    ** steps, then round-off (~1e-13) takes over. So on e = 0.5 we only ask
    ** for >= 7.3, and check the full order 8 +- 0.3 on e = 0.1, whose
    ** asymptotic regime lies inside the window (local slopes 7.86-7.95). */
    double p8 = kepler_order(ODE_DOP853, e, 100.0, 9, &used);
    CHECK_MSG(used >= 3, "only %d points in the window", used);
    CHECK_MSG(p8 >= 7.3 && p8 <= 8.3, "dop853 on e=0.5: order %.3f", p8);
    p8 = kepler_order(ODE_DOP853, 0.1, 30.0, 10, &used);
    CHECK_MSG(used >= 3, "only %d points in the window", used);
    CHECK_NEAR(p8, 8.0, 0.3);
    for (int mi = 0; mi < 2; mi++) {
        double p = kepler_order(all_methods[mi], 0.1, 20.0, 21, &used);
        CHECK_MSG(used >= 3, "only %d points in the window", used);
        CHECK_NEAR(p, (double)ode_method_order(all_methods[mi]), 0.3);
    }
}

/* ---- 2. harmonic oscillator, adaptive --------------------------------- */

TEST(ode_harmonic_oscillator_adaptive)
{
    enum { NE = 201 };
    double w = 3.0, atol = 1e-12, rtol = 1e-10;
    double t1 = 5.0 * 2.0 * M_PI / w; /* five periods */
    double y0[2] = {1.0, 0.0}, t_eval[NE], y[2 * NE];
    for (int k = 0; k < NE; k++) t_eval[k] = t1 * k / (NE - 1);
    for (int mi = 0; mi < N_METHODS; mi++) {
        ode_method m = all_methods[mi];
        ode_options o = opts(m, rtol, &atol);
        ode_status st;
        /* Error at the step ends (the propagated solution itself). */
        ode_stepper *s = ode_stepper_new(harmonic_rhs, &w, 2, 0.0, y0, t1, &o, &st);
        CHECK(s && st == ODE_SUCCESS);
        double step_err = 0.0;
        while (!ode_stepper_done(s) && st == ODE_SUCCESS) {
            st = ode_stepper_step(s);
            double t = ode_stepper_t(s);
            const double *ys = ode_stepper_y(s);
            step_err = fmax(step_err, fabs(ys[0] - cos(w * t)));
            step_err = fmax(step_err, fabs(ys[1] + w * sin(w * t)) / w);
        }
        long steps = ode_stepper_stats(s)->naccept;
        ode_stepper_free(s);
        CHECK(st == ODE_SUCCESS);
        /* And at t_eval, where ode_solve samples the dense output. */
        CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, t1, t_eval, NE, y, &o, NULL) == ODE_SUCCESS);
        double sample_err = 0.0;
        for (int k = 0; k < NE; k++) {
            sample_err = fmax(sample_err, fabs(y[k] - cos(w * t_eval[k])));
            sample_err = fmax(sample_err, fabs(y[NE + k] + w * sin(w * t_eval[k])) / w);
        }
        /* Per step the controller holds the local error near rtol |y| (|y|
        ** <= 1 after scaling the velocity by w). Over five periods the
        ** phase error accumulates, but a tolerance-proportional method keeps
        ** the global error a modest multiple of rtol. Measured at the step
        ** ends: dopri5 3.8 rtol (997 steps), rkf45 7.7 rtol (1094), dop853
        ** 2.3 rtol (100). Bound 20 rtol. At the samples the dense output
        ** adds its own error: rkf45's cubic Hermite 26 rtol, the others as
        ** at the step ends. Bound 100 rtol. */
        printf("    harmonic %s: step ends %.2e, samples %.2e (%ld steps)\n", ode_method_name(m),
               step_err, sample_err, steps);
        CHECK_MSG(step_err < 20.0 * rtol, "%s: error %.3g", ode_method_name(m), step_err);
        CHECK_MSG(sample_err < 100.0 * rtol, "%s: error %.3g", ode_method_name(m), sample_err);
        CHECK(steps > 10);
    }
}

/* ---- 3. linearised pendulum ------------------------------------------- */

TEST(ode_pendulum_normal_modes)
{
    pendulum_params p;
    double w[2];
    pendulum_params_default(&p);
    pendulum_normal_modes(&p, w);
    CHECK_NEAR(w[0], 2.2289, 1e-4);
    CHECK_NEAR(w[1], 4.4438, 1e-4);
}

TEST(ode_pendulum_small_amplitude_vs_normal_modes)
{
    enum { NP = 401 };
    sim_spec s;
    sim_result r;
    pendulum_params p;
    sim_spec_default(&s);
    p = s.params;
    s.y0[PENDULUM_X] = 1e-4;
    s.y0[PENDULUM_THETA] = 1e-4;
    s.t1 = 20.0;
    s.n_points = NP;
    s.rtol = 1e-11;
    for (int i = 0; i < PENDULUM_DIM; i++) s.atol[i] = 1e-17;
    CHECK(sim_run(&s, &r) == 0);
    CHECK(r.status == ODE_SUCCESS);

    /* Modes of [[M+m, m l], [1, l]] y'' + diag(K, g) y = 0: lambda = w^2
    ** solves (M l) lam^2 - (K l + (M+m) g) lam + K g = 0, and the second row
    ** (g - lam l) phi2 = lam phi1 gives the shape phi = (g - lam l, lam). */
    double K = p.k1 + p.k2, a = p.M * p.l, b = -(K * p.l + (p.M + p.m) * p.g), c = K * p.g;
    double disc = sqrt(b * b - 4.0 * a * c),
           lam[2] = {(-b - disc) / (2 * a), (-b + disc) / (2 * a)};
    double phi[2][2], wm[2];
    for (int j = 0; j < 2; j++) {
        wm[j] = sqrt(lam[j]);
        phi[j][0] = p.g - lam[j] * p.l;
        phi[j][1] = lam[j];
        /* the shape really is a null vector of K - lam M (first row) */
        CHECK(fabs((K - lam[j] * (p.M + p.m)) * phi[j][0] - lam[j] * p.m * p.l * phi[j][1]) <
              1e-9 * (K * fabs(phi[j][0]) + 1));
    }
    double wref[2];
    pendulum_normal_modes(&p, wref);
    CHECK_NEAR(wm[0], wref[0], 1e-12);
    CHECK_NEAR(wm[1], wref[1], 1e-12);
    /* Coefficients: y(0) = sum_j a_j phi_j, velocities zero. */
    double det = phi[0][0] * phi[1][1] - phi[1][0] * phi[0][1];
    double x0 = s.y0[0], th0 = s.y0[1];
    double c0 = (x0 * phi[1][1] - phi[1][0] * th0) / det;
    double c1 = (phi[0][0] * th0 - x0 * phi[0][1]) / det;
    double err = 0.0;
    for (size_t k = 0; k < r.n; k++) {
        double t = r.t[k], ex[4];
        for (int i = 0; i < 2; i++) {
            ex[i] = c0 * phi[0][i] * cos(wm[0] * t) + c1 * phi[1][i] * cos(wm[1] * t);
            ex[2 + i] =
                -c0 * phi[0][i] * wm[0] * sin(wm[0] * t) - c1 * phi[1][i] * wm[1] * sin(wm[1] * t);
        }
        for (int i = 0; i < 4; i++) err = fmax(err, fabs(r.y[(size_t)i * r.n + k] - ex[i]));
    }
    /* The nonlinearity is O(theta^2) = 1e-8 relative: a frequency shift of
    ** that order, i.e. a phase error ~ 1e-8 * w t ~ 1e-6 relative over 20 s.
    ** Measured: 3.1e-12 absolute (3e-8 of the 1e-4 amplitude). Bound 1e-6
    ** of the amplitude; a sign or factor error in the model is O(1). */
    printf("    small-amplitude pendulum vs normal modes: max error %.2e (amplitude 1e-4)\n", err);
    CHECK(err < 1e-10);
    sim_result_free(&r);
}

/* ---- 4. Arenstorf orbit ----------------------------------------------- */

TEST(ode_arenstorf_orbit)
{
    static const ode_method ms[] = {ODE_DOPRI5, ODE_DOP853};
    static const double tols[] = {1e-8, 1e-10, 1e-12};
    /* atol = rtol = tol. Measured max|y(T) - y0| / tol:
    **   dopri5: 1.5e4 (1e-8), 3.3e4 (1e-10), 3.9e4 (1e-12)
    **   dop853: 8.4e3 (1e-8), 1.3e4 (1e-10), 1.5e3 (1e-12)
    ** C is large because the orbit is very sensitive: the two close
    ** approaches to the Earth amplify a perturbation of y0 by up to 2e6 over
    ** one period (measured with dop853 at 1e-13, perturbing each component
    ** by 1e-9), so local errors of size tol grow to ~1e4 tol. Bounds are
    ** ~2.5x the worst measurement; the error must also shrink by at least
    ** 10x per 100x in tol (measured 45x, 84x for dopri5, 66x, 870x for
    ** dop853). */
    static const double C[] = {1e5, 4e4};
    for (int mi = 0; mi < 2; mi++) {
        double prev = INFINITY;
        for (int ti = 0; ti < 3; ti++) {
            double tol = tols[ti], y[4], t_end = arenstorf_T;
            ode_options o = opts(ms[mi], tol, &tol);
            ode_stats st;
            CHECK(ode_solve(arenstorf_rhs, NULL, 4, 0.0, arenstorf_y0, arenstorf_T, &t_end, 1, y,
                            &o, &st) == ODE_SUCCESS);
            double err = max_abs_diff(y, arenstorf_y0, 4);
            printf("    arenstorf %s tol %.0e: error %.3e (%.1f tol), %ld steps\n",
                   ode_method_name(ms[mi]), tol, err, err / tol, st.naccept);
            CHECK_MSG(err <= C[mi] * tol, "%s tol %g: error %.3g", ode_method_name(ms[mi]), tol,
                      err);
            CHECK_MSG(err < 0.1 * prev, "%s: error did not shrink with the tolerance",
                      ode_method_name(ms[mi]));
            prev = err;
        }
    }
}

/* ---- 5. energy --------------------------------------------------------- */

static const double standard_cases[5][4] = {
    {0.05, 0.05, 0, 0}, {0.10, -0.20, 0, 0}, {0, 0.5, 0.5, 0},
    {0.30, 1.00, 0, 0}, {0.50, 2.00, 0, 0},
};

TEST(ode_energy_conserved_undamped)
{
    for (int c = 0; c < 5; c++) {
        sim_spec s;
        sim_result r;
        sim_spec_default(&s);
        memcpy(s.y0, standard_cases[c], sizeof s.y0);
        s.t1 = 100.0;
        s.n_points = 2001;
        s.rtol = 1e-10;
        for (int i = 0; i < PENDULUM_DIM; i++) s.atol[i] = 1e-12;
        CHECK(s.method == ODE_DOPRI5);
        CHECK(sim_run(&s, &r) == 0);
        CHECK(r.status == ODE_SUCCESS);
        printf("    energy case %d: max rel drift %.2e (%ld steps)\n", c + 1, r.max_rel_drift,
               r.stats.naccept);
        CHECK_MSG(r.max_rel_drift < 1e-8, "case %d: drift %.3g", c + 1, r.max_rel_drift);
        /* the figure is really the max over the samples */
        double d = 0.0;
        for (size_t k = 0; k < r.n; k++) d = fmax(d, sim_rel_drift(r.energy[k], r.energy_initial));
        CHECK(d == r.max_rel_drift);
        CHECK(r.energy_initial == pendulum_energy(&s.params, s.y0));
        sim_result_free(&r);
    }
}

TEST(ode_energy_decreases_with_damping)
{
    for (int c = 0; c < 5; c++) {
        sim_spec s;
        sim_result r;
        sim_spec_default(&s);
        memcpy(s.y0, standard_cases[c], sizeof s.y0);
        s.params.c_x = 0.3;
        s.params.c_theta = 0.05;
        s.t1 = 100.0;
        s.n_points = 2001;
        s.rtol = 1e-10;
        for (int i = 0; i < PENDULUM_DIM; i++) s.atol[i] = 1e-12;
        CHECK(sim_run(&s, &r) == 0);
        CHECK(r.status == ODE_SUCCESS);
        double scale = fabs(r.energy_initial), worst_rise = -INFINITY;
        for (size_t k = 1; k < r.n; k++)
            worst_rise = fmax(worst_rise, (r.energy[k] - r.energy[k - 1]) / scale);
        /* the minimum of E (at rest) is -m g l = -4.905 J */
        double e_min = -s.params.m * s.params.g * s.params.l;
        printf("    damped case %d: E %.6f -> %.6f (min %.3f), worst rise %.2e\n", c + 1,
               r.energy_initial, r.energy_final, e_min, worst_rise);
        CHECK_MSG(worst_rise <= 1e-9, "case %d: energy rose by %.3g relative", c + 1, worst_rise);
        /* decreases overall: most of the energy above the minimum is gone */
        CHECK(r.energy_final - e_min < 0.1 * (r.energy_initial - e_min));
        sim_result_free(&r);
    }
}

/* ---- 6. dense output --------------------------------------------------- */

TEST(ode_dense_output)
{
    enum { MAXP = 20000, PER = 3 };
    pendulum_params p;
    pendulum_params_default(&p);
    const double *y0 = standard_cases[3], t1 = 10.0, rtol = 1e-6, atol = 1e-9;
    /* Errors are max |y - ref| / max(|ref|, 1) over the 4 components, where
    ** ref is dop853 at rtol 1e-13. "ends" is the global error of the steps
    ** themselves, "interior" the dense output at 3 points inside each step.
    ** Measured (rtol 1e-6):
    **   dopri5: ends 2.45e-5, interior 2.45e-5 (24.5 rtol), 191 steps
    **   rkf45:  ends 3.63e-5, interior 7.77e-5 (77.7 rtol), 209 steps
    **   dop853: ends 1.09e-6, interior 4.48e-6 (4.5 rtol), 69 steps
    ** dopri5's 4th-order interpolant adds nothing visible to the global
    ** error; rkf45's 3rd-order cubic Hermite doubles it; dop853's 7th-order
    ** interpolant is one order below its 8th-order steps, so with its long
    ** steps (h ~ 0.15) it dominates (a separate fixed-step study gave local
    ** interpolation errors ~ h^5, h^4, h^8 for the three, as expected).
    ** Bounds: interior < C rtol with C about 3x the measurement, and
    ** interior < F x (error at the step ends) with F about 1.2-2x the
    ** measured ratio (1.0, 2.1, 4.1). */
    static const double C[N_METHODS] = {75.0, 250.0, 15.0};
    static const double F[N_METHODS] = {1.2, 3.0, 8.0};
    double *times = malloc(MAXP * sizeof *times), *vals = malloc(4 * MAXP * sizeof *vals);
    double *ref = malloc(4 * MAXP * sizeof *ref);
    char *is_end = malloc(MAXP);
    CHECK(times && vals && ref && is_end);
    for (int mi = 0; mi < N_METHODS; mi++) {
        ode_method m = all_methods[mi];
        ode_options o = opts(m, rtol, &atol);
        ode_status st;
        ode_stepper *s = ode_stepper_new(pendulum_cb, &p, 4, 0.0, y0, t1, &o, &st);
        CHECK(s && st == ODE_SUCCESS);
        double yprev[4], yd[4], end_err = 0.0;
        size_t np = 0;
        CHECK(ode_stepper_dense(s, 0.0, yd) == ODE_BAD_INPUT); /* no step yet */
        while (!ode_stepper_done(s) && np + PER + 1 < MAXP) {
            memcpy(yprev, ode_stepper_y(s), sizeof yprev);
            CHECK(ode_stepper_step(s) == ODE_SUCCESS);
            double ta = ode_stepper_t_old(s), tb = ode_stepper_t(s);
            const double *y = ode_stepper_y(s);
            /* the interpolant passes through both ends of the step */
            CHECK(ode_stepper_dense(s, ta, yd) == ODE_SUCCESS);
            for (int i = 0; i < 4; i++)
                end_err = fmax(end_err, fabs(yd[i] - yprev[i]) / fmax(fabs(yprev[i]), 1.0));
            CHECK(ode_stepper_dense(s, tb, yd) == ODE_SUCCESS);
            for (int i = 0; i < 4; i++)
                end_err = fmax(end_err, fabs(yd[i] - y[i]) / fmax(fabs(y[i]), 1.0));
            CHECK(ode_stepper_dense(s, tb + 0.5 * (tb - ta), yd) == ODE_BAD_INPUT);
            CHECK(ode_stepper_dense(s, ta - 0.5 * (tb - ta), yd) == ODE_BAD_INPUT);
            for (int q = 1; q <= PER + 1; q++) {
                double t = q <= PER ? ta + (tb - ta) * q / (PER + 1) : tb;
                CHECK(t > ta && (np == 0 || t > times[np - 1]));
                if (q <= PER)
                    CHECK(ode_stepper_dense(s, t, yd) == ODE_SUCCESS);
                else
                    memcpy(yd, y, sizeof yd);
                times[np] = t;
                is_end[np] = q > PER;
                for (int i = 0; i < 4; i++) vals[i * MAXP + np] = yd[i];
                np++;
            }
        }
        CHECK(ode_stepper_done(s));
        ode_stepper_free(s);
        CHECK(np > 100);
        double ratol = 1e-15;
        ode_options ro = opts(ODE_DOP853, 1e-13, &ratol);
        CHECK(ode_solve(pendulum_cb, &p, 4, 0.0, y0, t1, times, np, ref, &ro, NULL) == ODE_SUCCESS);
        double in_err = 0.0, glob_err = 0.0;
        for (size_t k = 0; k < np; k++) {
            for (int i = 0; i < 4; i++) {
                double r = ref[i * np + k]; /* columns of np, see ode_solve */
                double d = fabs(vals[i * MAXP + k] - r) / fmax(fabs(r), 1.0);
                if (is_end[k])
                    glob_err = fmax(glob_err, d);
                else
                    in_err = fmax(in_err, d);
            }
        }
        printf("    dense %s: endpoints reproduced to %.1e; error at step ends %.2e, interior "
               "%.2e (%.1f rtol), %zu steps\n",
               ode_method_name(m), end_err, glob_err, in_err, in_err / rtol, np / (PER + 1));
        CHECK_MSG(end_err < 1e-13, "%s: endpoint mismatch %.3g", ode_method_name(m), end_err);
        CHECK_MSG(in_err < C[mi] * rtol, "%s: interior error %.3g", ode_method_name(m), in_err);
        CHECK_MSG(in_err < F[mi] * glob_err, "%s: interior %.3g vs step ends %.3g",
                  ode_method_name(m), in_err, glob_err);
    }
    free(times);
    free(vals);
    free(ref);
    free(is_end);
}

/* ---- 7. statistics and statuses --------------------------------------- */

/* Evaluations per accepted step: the stages after the first, plus
** f(t + h, y_new), which becomes the next step's first stage (FSAL). A
** rejected step costs one less where that stage has no error weight
** (rkf45, dop853: it is evaluated only for a step that is kept). */
static long evals_per_accept(ode_method m) { return m == ODE_DOP853 ? 12 : 6; }
static long evals_per_reject(ode_method m) { return evals_per_accept(m) - (m != ODE_DOPRI5); }
static long evals_of(ode_method m, const ode_stats *st)
{
    return evals_per_accept(m) * st->naccept + evals_per_reject(m) * st->nreject;
}

TEST(ode_stats_nfev_relation)
{
    double tol = 1e-6, y[4], t_end = arenstorf_T;
    for (int mi = 0; mi < N_METHODS; mi++) {
        ode_method m = all_methods[mi];
        ode_options o = opts(m, tol, &tol);
        ode_stats st;
        /* Automatic first step: f(t0) plus one trial evaluation (Hairer's
        ** starting-step estimate). Only t_eval = {t1}: no dense output. */
        CHECK(ode_solve(arenstorf_rhs, NULL, 4, 0.0, arenstorf_y0, arenstorf_T, &t_end, 1, y, &o,
                        &st) == ODE_SUCCESS);
        printf("    stats %s: nfev %ld, naccept %ld, nreject %ld\n", ode_method_name(m), st.nfev,
               st.naccept, st.nreject);
        CHECK(st.nreject > 0); /* the relation is exercised with rejections too */
        CHECK(st.nfev == evals_of(m, &st) + 2);
        /* Given first step: f(t0) only. */
        o.first_step = 1e-3;
        CHECK(ode_solve(arenstorf_rhs, NULL, 4, 0.0, arenstorf_y0, arenstorf_T, &t_end, 1, y, &o,
                        &st) == ODE_SUCCESS);
        CHECK(st.nfev == evals_of(m, &st) + 1);
    }
    /* dop853's dense output costs 3 evaluations once per step it is used in. */
    double atol = 1e-9, w = 1.0, y0[2] = {1.0, 0.0}, yd[2];
    ode_options o = opts(ODE_DOP853, 1e-9, &atol);
    ode_status st;
    ode_stepper *s = ode_stepper_new(harmonic_rhs, &w, 2, 0.0, y0, 10.0, &o, &st);
    CHECK(s);
    long dense_steps = 0;
    while (!ode_stepper_done(s)) {
        CHECK(ode_stepper_step(s) == ODE_SUCCESS);
        double ta = ode_stepper_t_old(s), tb = ode_stepper_t(s);
        if (ode_stepper_stats(s)->naccept % 2 == 0) continue; /* dense on every other step */
        dense_steps++;
        CHECK(ode_stepper_dense(s, 0.5 * (ta + tb), yd) == ODE_SUCCESS);
        CHECK(ode_stepper_dense(s, 0.25 * ta + 0.75 * tb, yd) == ODE_SUCCESS); /* no extra cost */
    }
    const ode_stats *ss = ode_stepper_stats(s);
    CHECK(dense_steps > 2);
    CHECK(ss->nfev == 12 * ss->naccept + 11 * ss->nreject + 2 + 3 * dense_steps);
    ode_stepper_free(s);
}

TEST(ode_status_step_limit)
{
    double tol = 1e-8, y[4], t_end = arenstorf_T;
    ode_options o = opts(ODE_DOPRI5, tol, &tol);
    ode_stats st;
    o.max_steps = 50;
    CHECK(ode_solve(arenstorf_rhs, NULL, 4, 0.0, arenstorf_y0, arenstorf_T, &t_end, 1, y, &o,
                    &st) == ODE_STEP_LIMIT);
    CHECK(st.naccept + st.nreject == 50);
    for (int i = 0; i < 4; i++) CHECK(isnan(y[i]));
    CHECK(strcmp(ode_status_name(ODE_STEP_LIMIT), "step_limit") == 0);
}

static int blowup_rhs(double t, const double *y, double *dydt, void *ctx)
{
    (void)t;
    (void)ctx;
    dydt[0] = y[0] * y[0];
    return 0;
}

TEST(ode_status_blow_up)
{
    /* y' = y^2, y(0) = 1: y = 1 / (1 - t), singular at t = 1. */
    double t_eval[5] = {0.0, 0.5, 0.9, 1.5, 2.0}, y[5], y0 = 1.0, atol = 1e-10;
    for (int mi = 0; mi < N_METHODS; mi++) {
        ode_options o = opts(all_methods[mi], 1e-8, &atol);
        ode_stats st;
        ode_status s = ode_solve(blowup_rhs, NULL, 1, 0.0, &y0, 2.0, t_eval, 5, y, &o, &st);
        printf("    blow-up %s: %s after %ld steps\n", ode_method_name(all_methods[mi]),
               ode_status_name(s), st.naccept);
        CHECK(s == ODE_STEP_UNDERFLOW || s == ODE_NONFINITE);
        /* Reached samples are right (relative 1e-5: rkf45's cubic Hermite
        ** measured 8e-7 at t = 0.5, the others 7e-10 to 1.2e-8). */
        CHECK(y[0] == 1.0);
        CHECK_NEAR(y[1], 2.0, 2.0 * 1e-5);
        CHECK_NEAR(y[2], 10.0, 10.0 * 1e-5);
        CHECK(isnan(y[3]) && isnan(y[4]));
        CHECK(st.naccept > 10 && st.naccept < 100000);
    }
}

/* Finite until t = 0.5, NaN after: no step can cross, so shrinking fails. */
static int nan_after_rhs(double t, const double *y, double *dydt, void *ctx)
{
    (void)y;
    (void)ctx;
    dydt[0] = t > 0.5 ? NAN : 1.0;
    return 0;
}

TEST(ode_status_nonfinite)
{
    double t_eval[3] = {0.25, 0.5, 1.0}, y[3], y0 = 0.0, atol = 1e-9;
    for (int mi = 0; mi < N_METHODS; mi++) {
        ode_options o = opts(all_methods[mi], 1e-9, &atol);
        ode_stats st;
        ode_status s = ode_solve(nan_after_rhs, NULL, 1, 0.0, &y0, 1.0, t_eval, 3, y, &o, &st);
        CHECK_MSG(s == ODE_NONFINITE, "%s: %s", ode_method_name(all_methods[mi]),
                  ode_status_name(s));
        CHECK_NEAR(y[0], 0.25, 1e-12);
        CHECK(isnan(y[2]));
        CHECK(st.nreject > 10);
    }
}

typedef struct {
    int calls, fail_at;
} failing_ctx;

static int failing_rhs(double t, const double *y, double *dydt, void *ctx)
{
    failing_ctx *c = ctx;
    if (++c->calls >= c->fail_at) return -1;
    return harmonic_rhs(t, y, dydt, &(double){1.0});
}

TEST(ode_status_rhs_failed)
{
    double y0[2] = {1.0, 0.0}, t_eval[3] = {0.0, 5.0, 10.0}, y[6], atol = 1e-9;
    ode_options o = opts(ODE_DOPRI5, 1e-9, &atol);
    /* Fails mid-way: the first sample is there, the others are NaN. */
    failing_ctx c = {0, 200};
    CHECK(ode_solve(failing_rhs, &c, 2, 0.0, y0, 10.0, t_eval, 3, y, &o, NULL) == ODE_RHS_FAILED);
    CHECK(c.calls == 200);
    CHECK(y[0] == 1.0 && y[3] == 0.0);
    CHECK(isnan(y[1]) && isnan(y[2]) && isnan(y[4]) && isnan(y[5]));
    /* Fails on the very first evaluation. */
    c = (failing_ctx){0, 1};
    CHECK(ode_solve(failing_rhs, &c, 2, 0.0, y0, 10.0, t_eval, 3, y, &o, NULL) == ODE_RHS_FAILED);
    for (int i = 0; i < 6; i++) CHECK(isnan(y[i]));
    ode_status st = ODE_SUCCESS;
    c = (failing_ctx){0, 1};
    CHECK(ode_stepper_new(failing_rhs, &c, 2, 0.0, y0, 10.0, &o, &st) == NULL);
    CHECK(st == ODE_RHS_FAILED);
    /* Through the stepper. */
    c = (failing_ctx){0, 40};
    ode_stepper *s = ode_stepper_new(failing_rhs, &c, 2, 0.0, y0, 10.0, &o, &st);
    CHECK(s && st == ODE_SUCCESS);
    ode_status last = ODE_SUCCESS;
    for (int i = 0; i < 100 && last == ODE_SUCCESS; i++) last = ode_stepper_step(s);
    ode_stepper_free(s);
    CHECK(last == ODE_RHS_FAILED);
}

TEST(ode_status_bad_input)
{
    double y0[2] = {1.0, 0.0}, y[6], atol = 1e-9, w = 1.0;
    ode_options o = opts(ODE_DOPRI5, 1e-6, &atol);
    const double good[3] = {0.0, 0.5, 1.0}, decreasing[3] = {0.0, 0.7, 0.5};
    const double repeated[3] = {0.0, 0.5, 0.5}, below[3] = {-0.1, 0.5, 1.0};
    const double above[3] = {0.0, 0.5, 1.1};
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, 1.0, good, 3, y, &o, NULL) == ODE_SUCCESS);
    CHECK(ode_solve(harmonic_rhs, &w, 2, 1.0, y0, 1.0, NULL, 0, NULL, &o, NULL) == ODE_BAD_INPUT);
    CHECK(ode_solve(harmonic_rhs, &w, 2, 1.0, y0, 0.0, NULL, 0, NULL, &o, NULL) == ODE_BAD_INPUT);
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, 1.0, decreasing, 3, y, &o, NULL) ==
          ODE_BAD_INPUT);
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, 1.0, repeated, 3, y, &o, NULL) == ODE_BAD_INPUT);
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, 1.0, below, 3, y, &o, NULL) == ODE_BAD_INPUT);
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, 1.0, above, 3, y, &o, NULL) == ODE_BAD_INPUT);
    for (int i = 0; i < 6; i++) CHECK(isnan(y[i])); /* no sample reached: all NaN, never garbage */
    ode_options bad = o;
    bad.rtol = -1e-6;
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, 1.0, good, 3, y, &bad, NULL) == ODE_BAD_INPUT);
    bad.rtol = NAN;
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, 1.0, good, 3, y, &bad, NULL) == ODE_BAD_INPUT);
    double neg = -1e-9;
    bad = o;
    bad.atol = &neg;
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, 1.0, good, 3, y, &bad, NULL) == ODE_BAD_INPUT);
    double atol3[3] = {1e-9, 1e-9, 1e-9};
    bad = o;
    bad.atol = atol3;
    bad.n_atol = 3; /* neither 1 nor n */
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, 1.0, good, 3, y, &bad, NULL) == ODE_BAD_INPUT);
    bad = o;
    bad.max_step = -1.0;
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, 1.0, good, 3, y, &bad, NULL) == ODE_BAD_INPUT);
    bad = o;
    bad.method = (ode_method)7;
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y0, 1.0, good, 3, y, &bad, NULL) == ODE_BAD_INPUT);
    double y_nan[2] = {NAN, 0.0};
    CHECK(ode_solve(harmonic_rhs, &w, 2, 0.0, y_nan, 1.0, good, 3, y, &o, NULL) == ODE_BAD_INPUT);
    ode_status st = ODE_SUCCESS;
    CHECK(ode_stepper_new(harmonic_rhs, &w, 2, 1.0, y0, 1.0, &o, &st) == NULL);
    CHECK(st == ODE_BAD_INPUT);
    double yend[2];
    CHECK(ode_solve_fixed(ODE_DOPRI5, harmonic_rhs, &w, 2, 0.0, y0, -0.1, 10, yend, NULL) ==
          ODE_BAD_INPUT);
}

TEST(ode_max_step_respected)
{
    double atol = 1e-6, w = 1.0, y0[2] = {1.0, 0.0};
    for (int mi = 0; mi < N_METHODS; mi++) {
        ode_options o = opts(all_methods[mi], 1e-6, &atol);
        for (int pass = 0; pass < 2; pass++) {
            ode_status st;
            o.max_step = pass ? 0.05 : 0.0;
            ode_stepper *s = ode_stepper_new(harmonic_rhs, &w, 2, 0.0, y0, 10.0, &o, &st);
            CHECK(s);
            double hmax = 0.0;
            while (!ode_stepper_done(s) && st == ODE_SUCCESS) {
                st = ode_stepper_step(s);
                hmax = fmax(hmax, ode_stepper_t(s) - ode_stepper_t_old(s));
            }
            ode_stepper_free(s);
            CHECK(st == ODE_SUCCESS);
            if (pass)
                CHECK_MSG(hmax <= 0.05 * (1.0 + 1e-12), "largest step %.17g", hmax);
            else
                CHECK(hmax > 0.2); /* without the cap the steps are much longer */
        }
    }
}

/* Two decoupled oscillators (a, a', b, b') with a'' = -a, b'' = -100 b. */
static int two_osc_rhs(double t, const double *y, double *dydt, void *ctx)
{
    (void)t;
    (void)ctx;
    dydt[0] = y[1];
    dydt[1] = -y[0];
    dydt[2] = y[3];
    dydt[3] = -100.0 * y[2];
    return 0;
}

TEST(ode_per_component_atol)
{
    const double t1 = 10.0, y0[4] = {1.0, 0.0, 1.0, 0.0};
    double y[4], ex[4] = {cos(t1), -sin(t1), cos(10.0 * t1), -10.0 * sin(10.0 * t1)};
    double tight_a[4] = {1e-11, 1e-11, 1e-4, 1e-4}, tight_b[4] = {1e-4, 1e-4, 1e-11, 1e-11};
    double t_end = t1;
    /* rtol at its floor (100 eps): atol alone controls the step. */
    ode_options o = opts(ODE_DOPRI5, 0.0, tight_a);
    o.n_atol = 4;
    CHECK(ode_solve(two_osc_rhs, NULL, 4, 0.0, y0, t1, &t_end, 1, y, &o, NULL) == ODE_SUCCESS);
    double ea = fmax(fabs(y[0] - ex[0]), fabs(y[1] - ex[1]));
    double eb = fmax(fabs(y[2] - ex[2]), fabs(y[3] - ex[3]) / 10.0);
    o.atol = tight_b;
    CHECK(ode_solve(two_osc_rhs, NULL, 4, 0.0, y0, t1, &t_end, 1, y, &o, NULL) == ODE_SUCCESS);
    double ea2 = fmax(fabs(y[0] - ex[0]), fabs(y[1] - ex[1]));
    double eb2 = fmax(fabs(y[2] - ex[2]), fabs(y[3] - ex[3]) / 10.0);
    printf("    per-component atol: tight a: err a %.1e, b %.1e; tight b: err a %.1e, b %.1e\n", ea,
           eb, ea2, eb2);
    /* Measured: tight a: a 3.5e-11, b 3.5e-5; tight b: a 7.8e-16, b 8.2e-11
    ** (the fast oscillator's steps make the slow one accurate anyway). The
    ** tightly held oscillator is within 1e3 x its atol in both runs, which a
    ** solver applying atol[0] (or atol[3]) everywhere would break in one
    ** of them; and the loosely held fast one really is held loosely. */
    CHECK(ea < 1e-8 && eb2 < 1e-8);
    CHECK(eb > 1e3 * ea);
    /* A vector of equal values is the scalar, bit for bit. */
    double vec[4] = {1e-7, 1e-7, 1e-7, 1e-7}, sc = 1e-7, yv[4], ys[4];
    ode_stats sv, ss;
    ode_options ov = opts(ODE_RKF45, 1e-6, vec), os = opts(ODE_RKF45, 1e-6, &sc);
    ov.n_atol = 4;
    CHECK(ode_solve(two_osc_rhs, NULL, 4, 0.0, y0, t1, &t_end, 1, yv, &ov, &sv) == ODE_SUCCESS);
    CHECK(ode_solve(two_osc_rhs, NULL, 4, 0.0, y0, t1, &t_end, 1, ys, &os, &ss) == ODE_SUCCESS);
    CHECK(memcmp(yv, ys, sizeof yv) == 0);
    CHECK(sv.nfev == ss.nfev && sv.naccept == ss.naccept && sv.nreject == ss.nreject);
}

/* y'' = -y whose right-hand side returns NaN once, on evaluation ctx->bad:
** the step that met it must be rejected and the solve must recover. */
typedef struct {
    long calls, bad;
} nan_once;

static int harmonic_nan_once(double t, const double *y, double *dydt, void *ctx)
{
    nan_once *c = ctx;
    (void)t;
    dydt[0] = y[1];
    dydt[1] = -y[0];
    if (++c->calls == c->bad) dydt[0] = dydt[1] = NAN;
    return 0;
}

TEST(ode_recovers_from_one_nan_evaluation)
{
    static const ode_method methods[] = {ODE_DOPRI5, ODE_RKF45, ODE_DOP853};
    const double y0[2] = {1.0, 0.0};
    double atol = 1e-9, t_end = 5.0;
    for (size_t m = 0; m < 3; m++) {
        /* every stage position of the first steps (evaluations 1 and 2 are
        ** f(t0, y0) and the first-step heuristic's probe) */
        for (long bad = 3; bad <= 30; bad++) {
            nan_once c = {0, bad};
            double y[2];
            ode_stats st;
            ode_options o = opts(methods[m], 1e-6, &atol);
            ode_status s =
                ode_solve(harmonic_nan_once, &c, 2, 0.0, y0, t_end, &t_end, 1, y, &o, &st);
            CHECK_MSG(s == ODE_SUCCESS && fabs(y[0] - cos(t_end)) < 1e-4 && st.nreject >= 1,
                      "%s, NaN at evaluation %ld: %s, y %g (want %g), %ld rejected",
                      ode_method_name(methods[m]), bad, ode_status_name(s), y[0], cos(t_end),
                      st.nreject);
        }
    }
}

/* Pure relative tolerance (atol = 0) with components that are exactly zero:
** their zero scale must not turn into NaN errors (0 / 0) or a zero first
** step. The rest state stays exactly at rest; a start with x = v = omega = 0
** integrates and agrees with an atol > 0 run. */
TEST(ode_atol_zero_with_zero_components)
{
    static const ode_method methods[] = {ODE_DOPRI5, ODE_RKF45, ODE_DOP853};
    pendulum_params p;
    pendulum_params_default(&p);
    double zero = 0.0, tiny = 1e-14, t_end = 10.0;
    for (size_t k = 0; k < 3; k++) {
        const double rest[4] = {0.0, 0.0, 0.0, 0.0}, y0[4] = {0.0, 0.5, 0.0, 0.0};
        double y[4], yr[4];
        ode_options o = opts(methods[k], 1e-9, &zero);
        CHECK(ode_solve(pendulum_cb, &p, 4, 0.0, rest, t_end, &t_end, 1, y, &o, NULL) ==
              ODE_SUCCESS);
        CHECK(y[0] == 0.0 && y[1] == 0.0 && y[2] == 0.0 && y[3] == 0.0);
        CHECK_MSG(ode_solve(pendulum_cb, &p, 4, 0.0, y0, t_end, &t_end, 1, y, &o, NULL) ==
                      ODE_SUCCESS,
                  "%s", ode_method_name(methods[k]));
        ode_options r = opts(ODE_DOP853, 1e-12, &tiny);
        CHECK(ode_solve(pendulum_cb, &p, 4, 0.0, y0, t_end, &t_end, 1, yr, &r, NULL) ==
              ODE_SUCCESS);
        for (int i = 0; i < 4; i++)
            CHECK_MSG(fabs(y[i] - yr[i]) < 1e-5, "%s component %d: %g vs %g",
                      ode_method_name(methods[k]), i, y[i], yr[i]);
    }
}

/* ---- 8. output grid does not steer the steps -------------------------- */

TEST(ode_output_grid_independent)
{
    enum { NS = 11, ND = 1001 };
    pendulum_params p;
    pendulum_params_default(&p);
    const double *y0 = standard_cases[3], t1 = 10.0;
    double ts[NS], td[ND], ys[4 * NS], *yd = malloc(4 * ND * sizeof *yd), atol = 1e-10;
    CHECK(yd);
    for (int k = 0; k < NS; k++) ts[k] = t1 * ((double)k / (NS - 1));
    for (int k = 0; k < ND; k++) td[k] = t1 * ((double)k / (ND - 1));
    for (int k = 0; k < NS; k++) CHECK(ts[k] == td[100 * k]); /* the same times exactly */
    for (int mi = 0; mi < N_METHODS; mi++) {
        ode_method m = all_methods[mi];
        ode_options o = opts(m, 1e-8, &atol);
        ode_stats ss, sd;
        CHECK(ode_solve(pendulum_cb, &p, 4, 0.0, y0, t1, ts, NS, ys, &o, &ss) == ODE_SUCCESS);
        CHECK(ode_solve(pendulum_cb, &p, 4, 0.0, y0, t1, td, ND, yd, &o, &sd) == ODE_SUCCESS);
        CHECK(ss.naccept == sd.naccept && ss.nreject == sd.nreject);
        if (m == ODE_DOP853) /* dense output: 3 evaluations per step that uses it */
            CHECK(sd.nfev >= ss.nfev && (sd.nfev - ss.nfev) % 3 == 0);
        else
            CHECK(ss.nfev == sd.nfev);
        CHECK(ss.naccept > 5 * NS); /* many steps lie between the sparse samples */
        for (int i = 0; i < 4; i++)
            for (int k = 0; k < NS; k++)
                CHECK_MSG(ys[i * NS + k] == yd[i * ND + 100 * k], "%s: y%d(%g) %.17g vs %.17g",
                          ode_method_name(m), i, ts[k], ys[i * NS + k], yd[i * ND + 100 * k]);
    }
    free(yd);
}
