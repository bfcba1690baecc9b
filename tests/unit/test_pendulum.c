/*
** test_pendulum.c: the model (core/pendulum.h): Jacobian against finite
** differences, the rest equilibrium, the energy balance dE/dt = F v -
** c_x v^2 - c_theta omega^2, and parameter validation.
*/
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "pendulum.h"
#include "unit.h"

/* Deterministic uniform numbers in [lo, hi) (xorshift64*). */
static double uniform(uint64_t *s, double lo, double hi)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    uint64_t r = *s * 2685821657736338717ULL;
    return lo + (hi - lo) * ((double)(r >> 11) / 9007199254740992.0);
}

static pendulum_params damped_forced(void)
{
    pendulum_params p;
    pendulum_params_default(&p);
    p.c_x = 0.3;
    p.c_theta = 0.05;
    p.F0 = 0.7;
    p.Omega = 1.3;
    return p;
}

static void random_state(uint64_t *seed, double *y)
{
    y[0] = uniform(seed, -1.0, 1.0);
    y[1] = uniform(seed, -3.0, 3.0);
    y[2] = uniform(seed, -2.0, 2.0);
    y[3] = uniform(seed, -4.0, 4.0);
}

TEST(pendulum_jacobian_matches_finite_differences)
{
    pendulum_params p = damped_forced();
    uint64_t seed = 0x9e3779b97f4a7c15ULL;
    double worst = 0.0;
    for (int trial = 0; trial < 50; trial++) {
        double y[4], J[16], t = uniform(&seed, 0.0, 10.0);
        random_state(&seed, y);
        pendulum_jacobian(&p, t, y, J);
        for (int j = 0; j < 4; j++) {
            /* central differences, step ~ eps^(1/3) scaled to the component */
            double h = 1e-5 * fmax(1.0, fabs(y[j]));
            double yp[4], ym[4], fp[4], fm[4];
            memcpy(yp, y, sizeof yp);
            memcpy(ym, y, sizeof ym);
            yp[j] += h;
            ym[j] -= h;
            pendulum_rhs(&p, t, yp, fp);
            pendulum_rhs(&p, t, ym, fm);
            double colmax = 0.0;
            for (int i = 0; i < 4; i++) colmax = fmax(colmax, fabs(J[i * 4 + j]));
            for (int i = 0; i < 4; i++) {
                double fd = (fp[i] - fm[i]) / (2.0 * h);
                /* relative to the entry, floored by the column's scale so
                ** that structural zeros compare absolutely */
                double rel =
                    fabs(J[i * 4 + j] - fd) / fmax(fabs(J[i * 4 + j]), 1e-3 * fmax(colmax, 1.0));
                worst = fmax(worst, rel);
                CHECK_MSG(rel < 1e-7, "J[%d][%d] = %.12g, finite difference %.12g at trial %d", i,
                          j, J[i * 4 + j], fd, trial);
            }
        }
    }
    printf("    jacobian: worst relative error vs central differences %.2e\n", worst);
}

TEST(pendulum_rest_is_equilibrium)
{
    pendulum_params p;
    pendulum_params_default(&p);
    p.c_x = 0.3;
    p.c_theta = 0.05;
    const double rest[4] = {0, 0, 0, 0};
    double f[4];
    pendulum_rhs(&p, 3.7, rest, f);
    for (int i = 0; i < 4; i++) CHECK(f[i] == 0.0);
    /* the hanging-down state is the energy minimum -m g l */
    CHECK_NEAR(pendulum_energy(&p, rest), -p.m * p.g * p.l, 1e-15);
    /* and the inverted one is an equilibrium too (sin(pi) ~ 1e-16) */
    const double top[4] = {0, M_PI, 0, 0};
    pendulum_rhs(&p, 0.0, top, f);
    for (int i = 0; i < 4; i++) CHECK(fabs(f[i]) < 1e-14);
    /* a displaced block is pulled back: x'' < 0 for x > 0 */
    const double pushed[4] = {0.1, 0, 0, 0};
    pendulum_rhs(&p, 0.0, pushed, f);
    CHECK(f[2] < 0.0);
}

/* dE/dt along the flow by the chain rule: grad E . f, with grad E from
** central differences of pendulum_energy. */
static double energy_rate(const pendulum_params *p, double t, const double *y)
{
    double f[4], rate = 0.0;
    pendulum_rhs(p, t, y, f);
    for (int j = 0; j < 4; j++) {
        double h = 1e-5 * fmax(1.0, fabs(y[j])), yp[4], ym[4];
        memcpy(yp, y, sizeof yp);
        memcpy(ym, y, sizeof ym);
        yp[j] += h;
        ym[j] -= h;
        rate += (pendulum_energy(p, yp) - pendulum_energy(p, ym)) / (2.0 * h) * f[j];
    }
    return rate;
}

TEST(pendulum_energy_balance)
{
    pendulum_params p = damped_forced();
    uint64_t seed = 12345;
    for (int trial = 0; trial < 50; trial++) {
        double y[4], t = uniform(&seed, 0.0, 10.0);
        random_state(&seed, y);
        double v = y[PENDULUM_V], w = y[PENDULUM_OMEGA];
        double expect = p.F0 * cos(p.Omega * t) * v - p.c_x * v * v - p.c_theta * w * w;
        double got = energy_rate(&p, t, y);
        /* finite-difference error ~ h^2 |E'''| ~ 1e-10 times the terms */
        CHECK_MSG(fabs(got - expect) < 1e-7 * (1.0 + fabs(expect)),
                  "trial %d: dE/dt %.12g, expected %.12g", trial, got, expect);
    }
    /* Undamped and unforced: energy is a first integral. */
    pendulum_params q;
    pendulum_params_default(&q);
    for (int trial = 0; trial < 20; trial++) {
        double y[4];
        random_state(&seed, y);
        CHECK(fabs(energy_rate(&q, 0.0, y)) < 1e-7);
    }
}

static void check_bad(pendulum_params p, const char *field, int *failed)
{
    const char *why = NULL;
    const char *name = pendulum_params_validate(&p, &why);
    if (!name || strcmp(name, field) != 0 || !why || !strstr(why, "finite")) {
        unit_fail(__FILE__, __LINE__, "expected %s to be refused, got %s (%s)", field,
                  name ? name : "(accepted)", why ? why : "");
        (*failed)++;
    }
}

TEST(pendulum_params_validation)
{
    pendulum_params p, q;
    const char *why = "untouched";
    int failed = 0;
    pendulum_params_default(&p);
    CHECK(pendulum_params_validate(&p, &why) == NULL);
    CHECK(strcmp(why, "untouched") == 0);
    CHECK(pendulum_params_validate(&p, NULL) == NULL);
    q = p, q.M = 0.0, check_bad(q, "M", &failed);
    q = p, q.m = -0.5, check_bad(q, "m", &failed);
    q = p, q.l = NAN, check_bad(q, "l", &failed);
    q = p, q.k1 = -1.0, check_bad(q, "k1", &failed);
    q = p, q.k2 = -1.0, check_bad(q, "k2", &failed);
    q = p, q.g = INFINITY, check_bad(q, "g", &failed);
    q = p, q.c_x = -0.1, check_bad(q, "c_x", &failed);
    q = p, q.c_theta = -0.1, check_bad(q, "c_theta", &failed);
    q = p, q.Omega = -1.0, check_bad(q, "Omega", &failed);
    q = p, q.F0 = NAN, check_bad(q, "F0", &failed);
    CHECK(failed == 0);
    /* the constraint text matches the rule */
    q = p, q.M = 0.0;
    CHECK(pendulum_params_validate(&q, &why) && strstr(why, "greater than 0") &&
          !strstr(why, "or equal"));
    q = p, q.k1 = -1.0;
    CHECK(pendulum_params_validate(&q, &why) && strstr(why, "greater than or equal to 0"));
    /* accepted edge values */
    q = p, q.F0 = -2.0;
    CHECK(pendulum_params_validate(&q, NULL) == NULL);
    q = p, q.k1 = q.k2 = q.g = q.c_x = q.c_theta = q.Omega = 0.0;
    CHECK(pendulum_params_validate(&q, NULL) == NULL);
    /* the first bad field is named when several are bad */
    q = p, q.l = -1.0, q.g = -1.0;
    CHECK(strcmp(pendulum_params_validate(&q, NULL), "l") == 0);
    /* names and references walk the struct in the same order */
    for (int i = 0; i < 10; i++) {
        q = p;
        *pendulum_param_ref(&q, i) = NAN;
        CHECK(strcmp(pendulum_params_validate(&q, NULL), pendulum_param_names[i]) == 0);
    }
    CHECK(pendulum_param_ref(&q, 10) == NULL && pendulum_param_ref(&q, -1) == NULL);
}
