/*
** test_sens.c: the parameter Jacobian (pendulum_param_jacobian) against
** central differences of pendulum_rhs, and the forward sensitivities
** (core/sens.h) against central differences of whole solutions, for all 10
** parameters and the 4 start-state components of a damped, forced case.
*/
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sens.h"
#include "unit.h"

/* splitmix64 mapped to [lo, hi). */
static double sens_rand(uint64_t *s, double lo, double hi)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return lo + (hi - lo) * ((double)(z >> 11) / 9007199254740992.0);
}

static pendulum_params sens_case(void)
{
    pendulum_params p;
    pendulum_params_default(&p);
    p.k2 = 3.0, p.c_x = 0.2, p.c_theta = 0.04, p.F0 = 0.6, p.Omega = 1.7;
    return p;
}

/* f(p with parameter j moved by h) */
static void rhs_moved(pendulum_params p, int j, double h, double t, const double *y, double *f)
{
    *pendulum_param_ref(&p, j) += h;
    pendulum_rhs(&p, t, y, f);
}

TEST(pendulum_param_jacobian_matches_finite_differences)
{
    pendulum_params p = sens_case();
    uint64_t seed = 42;
    double worst = 0.0;
    for (int trial = 0; trial < 50; trial++) {
        double y[4] = {sens_rand(&seed, -1, 1), sens_rand(&seed, -3, 3), sens_rand(&seed, -2, 2),
                       sens_rand(&seed, -4, 4)};
        double t = sens_rand(&seed, 0.0, 10.0), Jp[40];
        pendulum_param_jacobian(&p, t, y, Jp);
        for (int j = 0; j < 10; j++) {
            double h = 1e-5 * fmax(1.0, fabs(*pendulum_param_ref(&p, j))), fp[4], fm[4];
            rhs_moved(p, j, h, t, y, fp);
            rhs_moved(p, j, -h, t, y, fm);
            for (int i = 0; i < 4; i++) {
                double fd = (fp[i] - fm[i]) / (2.0 * h), a = Jp[10 * i + j];
                double rel = fabs(a - fd) / fmax(fabs(fd), 1e-3);
                worst = fmax(worst, rel);
                CHECK_MSG(rel < 1e-7, "dF%d/d%s = %.12g, finite difference %.12g (trial %d)", i,
                          pendulum_param_names[j], a, fd, trial);
            }
        }
    }
    printf("    param jacobian: worst relative error vs central differences %.2e\n", worst);
}

#define SENS_NT 40

/* Irregular, strictly increasing times in (0.3, 8]. */
static void sens_times(double *t)
{
    uint64_t seed = 7;
    double acc = 0.3;
    for (int k = 0; k < SENS_NT; k++) acc += sens_rand(&seed, 0.02, 0.37), t[k] = acc;
}

/* The solution at tight tolerance with quantity q moved by h. */
static int solve_moved(pendulum_params p, const double *y0, int q, double h, const double *t,
                       double *y)
{
    double z0[4];
    memcpy(z0, y0, sizeof z0);
    if (q < SENS_N_PARAMS)
        *pendulum_param_ref(&p, q) += h;
    else
        z0[q - SENS_Y0] += h;
    sens_options o;
    sens_options_default(&o);
    o.rtol = 1e-13;
    o.atol = 1e-15;
    return sens_solve(&p, 0.0, z0, NULL, 0, t, SENS_NT, y, &o, NULL) == ODE_SUCCESS ? 0 : -1;
}

/* Largest |S - FD| over a column, relative to the column's largest |FD|. */
static double column_error(const double *S, const double *fp, const double *fm, double h)
{
    double err = 0.0, scale = 0.0;
    for (int i = 0; i < 4 * SENS_NT; i++) {
        double fd = (fp[i] - fm[i]) / (2.0 * h);
        err = fmax(err, fabs(S[i] - fd));
        scale = fmax(scale, fabs(fd));
    }
    return err / fmax(scale, 1e-12);
}

TEST(sens_matches_finite_differences_of_the_solution)
{
    pendulum_params p = sens_case();
    const double y0[4] = {0.12, 0.7, -0.1, 0.3};
    double t[SENS_NT], fp[4 * SENS_NT], fm[4 * SENS_NT];
    int qs[SENS_N_QUANTITIES];
    for (int q = 0; q < SENS_N_QUANTITIES; q++) qs[q] = q;
    sens_times(t);
    double *out = malloc(sens_width(SENS_N_QUANTITIES) * SENS_NT * sizeof *out);
    CHECK(out);
    ode_status st = sens_solve(&p, 0.0, y0, qs, SENS_N_QUANTITIES, t, SENS_NT, out, NULL, NULL);
    double worst = 0.0;
    for (int q = 0; q < SENS_N_QUANTITIES && st == ODE_SUCCESS; q++) {
        double v = q < SENS_N_PARAMS ? *pendulum_param_ref(&p, q) : y0[q - SENS_Y0];
        double h = 2e-5 * fmax(1.0, fabs(v));
        if (solve_moved(p, y0, q, h, t, fp) || solve_moved(p, y0, q, -h, t, fm)) st = ODE_NONFINITE;
        double rel = column_error(out + (4 + 4 * q) * SENS_NT, fp, fm, h);
        worst = fmax(worst, rel);
        if (!(rel < 1e-6))
            unit_fail(__FILE__, __LINE__, "d y / d %s: relative error %.3g", sens_quantity_name(q),
                      rel);
    }
    free(out);
    CHECK(st == ODE_SUCCESS);
    printf("    sensitivities: worst relative error vs central differences %.2e\n", worst);
}

TEST(sens_start_values_and_bad_input)
{
    pendulum_params p = sens_case();
    const double y0[4] = {0.1, 0.2, 0.3, 0.4};
    double t[2] = {0.0, 1.0}, out[2 * 12];
    int free[2] = {3, SENS_Y0 + 2}; /* k1, y0.v */
    CHECK(sens_solve(&p, 0.0, y0, free, 2, t, 2, out, NULL, NULL) == ODE_SUCCESS);
    for (int c = 0; c < 4; c++) {
        CHECK(out[c * 2] == y0[c]);
        CHECK(out[(4 + c) * 2] == 0.0);                  /* d y / d k1 at t0 */
        CHECK(out[(8 + c) * 2] == (c == 2 ? 1.0 : 0.0)); /* d y / d y0.v at t0 */
    }
    int dup[2] = {3, 3}, bad[1] = {SENS_N_QUANTITIES};
    CHECK(sens_solve(&p, 0.0, y0, dup, 2, t, 2, out, NULL, NULL) == ODE_BAD_INPUT);
    CHECK(sens_solve(&p, 0.0, y0, bad, 1, t, 2, out, NULL, NULL) == ODE_BAD_INPUT);
    CHECK(sens_solve(&p, 1.0, y0, free, 2, t, 2, out, NULL, NULL) == ODE_BAD_INPUT);
    CHECK(strcmp(sens_quantity_name(SENS_Y0 + 1), "y0.theta") == 0);
    CHECK(sens_quantity_parse("c_theta") == 7 && sens_quantity_parse("y0.omega") == 13);
    CHECK(sens_quantity_parse("k3") == -1 && sens_quantity_name(-1) == NULL);
}
