/*
** sens.c: the variational equations of the pendulum, integrated alongside
** the state by ode_solve. The right-hand side evaluates the model, its
** state Jacobian and (when a parameter is free) its parameter Jacobian once
** per call and applies them to every sensitivity column.
*/
#include "sens.h"

#include <stdlib.h>
#include <string.h>

static const char *const sens_y0_names[PENDULUM_DIM] = {"y0.x", "y0.theta", "y0.v", "y0.omega"};

const char *sens_quantity_name(int q)
{
    if (q >= 0 && q < SENS_N_PARAMS) return pendulum_param_names[q];
    if (q >= SENS_Y0 && q < SENS_N_QUANTITIES) return sens_y0_names[q - SENS_Y0];
    return NULL;
}

int sens_quantity_parse(const char *name)
{
    for (int q = 0; q < SENS_N_QUANTITIES; q++)
        if (strcmp(name, sens_quantity_name(q)) == 0) return q;
    return -1;
}

void sens_options_default(sens_options *o)
{
    o->method = ODE_DOP853;
    o->rtol = 1e-10;
    o->atol = 1e-12;
    o->max_steps = 0;
}

size_t sens_width(int nfree) { return PENDULUM_DIM + PENDULUM_DIM * (size_t)nfree; }

typedef struct sens_ctx {
    const pendulum_params *p;
    const int *qfree;
    int nfree;
    int any_param; /* some free quantity is a parameter: J_p is needed */
} sens_ctx;

static int sens_rhs(double t, const double *y, double *dydt, void *ctx)
{
    const sens_ctx *c = ctx;
    double J[16], Jp[40] = {0}; /* zero when no parameter is free (never read then) */
    pendulum_rhs(c->p, t, y, dydt);
    pendulum_jacobian(c->p, t, y, J);
    if (c->any_param) pendulum_param_jacobian(c->p, t, y, Jp);
    for (int j = 0; j < c->nfree; j++) {
        const double *S = y + 4 + 4 * j;
        double *dS = dydt + 4 + 4 * j;
        int q = c->qfree[j];
        dS[0] = S[2]; /* rows 0 and 1 of J_y pick v and omega; J_p is zero there */
        dS[1] = S[3];
        for (int i = 2; i < 4; i++) {
            const double *Ji = J + 4 * i;
            double d = Ji[0] * S[0] + Ji[1] * S[1] + Ji[2] * S[2] + Ji[3] * S[3];
            dS[i] = q < SENS_N_PARAMS ? d + Jp[10 * i + q] : d;
        }
    }
    return 0;
}

/* Valid, distinct quantity indices; sets *any_param. */
static int sens_free_valid(const int *qfree, int nfree, int *any_param)
{
    int seen[SENS_N_QUANTITIES] = {0};
    *any_param = 0;
    if (nfree < 0 || nfree > SENS_N_QUANTITIES || (nfree > 0 && !qfree)) return 0;
    for (int j = 0; j < nfree; j++) {
        if (qfree[j] < 0 || qfree[j] >= SENS_N_QUANTITIES || seen[qfree[j]]++) return 0;
        if (qfree[j] < SENS_N_PARAMS) *any_param = 1;
    }
    return 1;
}

/* The augmented start state: y0, then S(t0) column by column. */
static void sens_start(const double *y0, const int *qfree, int nfree, double *z0)
{
    memset(z0, 0, sens_width(nfree) * sizeof *z0);
    memcpy(z0, y0, PENDULUM_DIM * sizeof *z0);
    for (int j = 0; j < nfree; j++)
        if (qfree[j] >= SENS_Y0) z0[4 + 4 * j + (qfree[j] - SENS_Y0)] = 1.0;
}

ode_status sens_solve(const pendulum_params *p, double t0, const double *y0, const int *qfree,
                      int nfree, const double *t_eval, size_t n_eval, double *out,
                      const sens_options *opt, ode_stats *stats)
{
    sens_options dflt;
    sens_ctx ctx = {p, qfree, nfree, 0};
    if (stats) memset(stats, 0, sizeof *stats);
    if (!p || !y0 || !t_eval || !out || n_eval == 0 || !(t_eval[n_eval - 1] > t0) ||
        !sens_free_valid(qfree, nfree, &ctx.any_param))
        return ODE_BAD_INPUT;
    if (!opt) sens_options_default(&dflt), opt = &dflt;
    size_t n = sens_width(nfree);
    double *z0 = malloc(n * sizeof *z0);
    if (!z0) return ODE_NO_MEMORY;
    sens_start(y0, qfree, nfree, z0);
    ode_options o = {opt->method, opt->rtol, &opt->atol, 1, 0.0, 0.0, opt->max_steps};
    ode_status st =
        ode_solve(sens_rhs, &ctx, n, t0, z0, t_eval[n_eval - 1], t_eval, n_eval, out, &o, stats);
    free(z0);
    return st;
}
