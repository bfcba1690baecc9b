/*
** sim.c: runs the solver on pendulum_rhs, with the spec's events, and
** derives the energy figures.
*/
#include "sim.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void sim_spec_default(sim_spec *s)
{
    memset(s, 0, sizeof *s);
    pendulum_params_default(&s->params);
    s->t0 = 0.0;
    s->t1 = 10.0;
    s->n_points = 1001;
    s->method = ODE_DOPRI5;
    s->rtol = 1e-9;
    for (int i = 0; i < PENDULUM_DIM; i++) s->atol[i] = 1e-12;
}

void sim_spec_free(sim_spec *s)
{
    free(s->t_eval);
    s->t_eval = NULL;
}

void sim_spec_times(const sim_spec *s, double *t)
{
    size_t n = s->n_points;
    if (s->t_eval) {
        memcpy(t, s->t_eval, n * sizeof *t);
        return;
    }
    for (size_t k = 0; k < n; k++)
        t[k] = n == 1 ? s->t1 : s->t0 + (s->t1 - s->t0) * (double)k / (double)(n - 1);
    if (n > 1) t[n - 1] = s->t1; /* exact end point, free of rounding */
}

double sim_rel_drift(double e, double e0) { return fabs(e - e0) / fmax(fabs(e0), DBL_MIN); }

static int sim_rhs(double t, const double *y, double *dydt, void *ctx)
{
    pendulum_rhs(ctx, t, y, dydt);
    return 0;
}

static void sim_energy(const sim_spec *s, sim_result *r)
{
    double yk[PENDULUM_DIM];
    r->energy_initial = pendulum_energy(&s->params, s->y0);
    r->max_rel_drift = 0.0;
    for (size_t k = 0; k < r->n; k++) {
        for (int c = 0; c < PENDULUM_DIM; c++) yk[c] = r->y[(size_t)c * r->n + k];
        r->energy[k] = pendulum_energy(&s->params, yk);
        double d = sim_rel_drift(r->energy[k], r->energy_initial);
        if (d > r->max_rel_drift || isnan(d)) r->max_rel_drift = d;
    }
    r->energy_final = r->n ? r->energy[r->n - 1] : r->energy_initial;
}

/* dE/dt = F(t) v - c_x v^2 - c_theta omega^2 (docs/MODEL.md). */
static double sim_power(const pendulum_params *p, double t, const double *y)
{
    double v = y[PENDULUM_V], w = y[PENDULUM_OMEGA];
    double force = p->F0 != 0.0 ? p->F0 * cos(p->Omega * t) : 0.0;
    return force * v - p->c_x * v * v - p->c_theta * w * w;
}

int sim_energy_conserved(const pendulum_params *p)
{
    return p->c_x == 0.0 && p->c_theta == 0.0 && p->F0 == 0.0;
}

/* The energy balance along a run: W(t) so far, the worst residual. */
typedef struct sim_balance {
    const pendulum_params *p;
    double e0, work, worst;
} sim_balance;

/* After each accepted step: W += the integral of the power over the step
** by 5-point Gauss-Legendre on the dense output (exact for degree 9: the
** rule's error stays below that of the interpolants, whose order is 3 to
** 9, so the residual measures the solution, not the quadrature; an extra
** quadrature state would have joined the error norm and changed the steps),
** then the residual at the step's end. */
static int sim_balance_step(ode_stepper *s, void *ctx)
{
    static const double x[5] = {-0.9061798459386639927976269, -0.5384693101056830910363144, 0.0,
                                0.5384693101056830910363144, 0.9061798459386639927976269};
    static const double w[5] = {0.2369268850561890875142640, 0.4786286704993664680412915,
                                0.5688888888888888888888889, 0.4786286704993664680412915,
                                0.2369268850561890875142640};
    sim_balance *b = ctx;
    double ta = ode_stepper_t_old(s), tb = ode_stepper_t(s), half = 0.5 * (tb - ta);
    double mid = 0.5 * (ta + tb), sum = 0.0, y[PENDULUM_DIM];
    for (int i = 0; i < 5; i++) {
        double t = mid + half * x[i];
        if (ode_stepper_dense(s, t, y) != ODE_SUCCESS) return -1;
        sum += w[i] * sim_power(b->p, t, y);
    }
    b->work += half * sum;
    double e = pendulum_energy(b->p, ode_stepper_y(s));
    double r = fabs(e - b->e0 - b->work) / fmax(fabs(b->e0), DBL_MIN);
    if (r > b->worst || isnan(r)) b->worst = r;
    return 0;
}

static double sim_energy_event(double t, const double *y, void *ctx)
{
    (void)t;
    return pendulum_energy(ctx, y);
}

/* The spec's events as the solver's: a component, or the energy through a
** callback on the run's parameters. */
static void sim_ode_events(const sim_spec *s, pendulum_params *p, ode_event *out)
{
    for (size_t i = 0; i < s->n_events; i++) {
        const sim_event *e = &s->events[i];
        int q = e->quantity;
        out[i] = (ode_event){.g = q == SIM_EVENT_ENERGY ? sim_energy_event : NULL,
                             .ctx = p,
                             .component = q >= 0 && q < PENDULUM_DIM ? (size_t)q : PENDULUM_DIM,
                             .value = e->value,
                             .direction = e->direction,
                             .terminal = e->terminal};
    }
}

/* After a terminal stop: keep the first m samples, the four columns packed
** to stride m. */
static void sim_cut(sim_result *r, size_t m)
{
    for (int c = 1; c < PENDULUM_DIM; c++)
        memmove(r->y + (size_t)c * m, r->y + (size_t)c * r->n, m * sizeof *r->y);
    r->n = m;
}

static void sim_options(const sim_spec *s, ode_options *opt, double *unused)
{
    ode_options_default(opt, unused);
    opt->method = s->method;
    opt->rtol = s->rtol;
    opt->atol = s->atol;
    opt->n_atol = PENDULUM_DIM;
    opt->first_step = s->first_step;
    opt->max_step = s->max_step;
    opt->max_steps = s->max_steps;
}

/* S(t0): zero for a parameter, the unit vector for a start-state component. */
static void sim_sens_start(const sim_spec *s, size_t k, sim_result *r)
{
    size_t n = r->n;
    for (size_t j = 0; j < s->n_sens; j++)
        for (int c = 0; c < PENDULUM_DIM; c++)
            r->sens_y[(4 * j + (size_t)c) * n + k] = s->sens[j] == SENS_Y0 + c ? 1.0 : 0.0;
}

/* The sensitivities on r's grid (r->t[0..r->n), cut or not) by sens_solve:
** the augmented state, then its sensitivity rows moved to the front. A grid
** that never leaves t0 needs no integration. 0, or -1 when memory ran out. */
static int sim_sensitivities(const sim_spec *s, sim_result *r)
{
    size_t n = r->n, m = s->n_sens, w = sens_width((int)m);
    r->n_sens = m;
    memcpy(r->sens, s->sens, m * sizeof *s->sens);
    if (!m) return 0;
    double *z = malloc((n ? n : 1) * w * sizeof *z);
    if (!z) return -1;
    for (size_t i = 0; i < n * w; i++) z[i] = NAN; /* what a failed solve leaves unreached */
    r->sens_y = z;
    r->sens_status = ODE_SUCCESS;
    if (!n) return 0;
    if (r->t[n - 1] > s->t0) {
        sens_options o = {s->method, s->rtol, s->atol[0], s->max_steps};
        for (int c = 1; c < PENDULUM_DIM; c++) o.atol = fmin(o.atol, s->atol[c]);
        r->sens_status =
            sens_solve(&s->params, s->t0, s->y0, s->sens, (int)m, r->t, n, z, &o, &r->sens_stats);
        memmove(z, z + PENDULUM_DIM * n, PENDULUM_DIM * m * n * sizeof *z);
    } else {
        for (size_t k = 0; k < n; k++) sim_sens_start(s, k, r);
    }
    return r->sens_status == ODE_NO_MEMORY ? -1 : 0;
}

int sim_run(const sim_spec *s, sim_result *r)
{
    size_t n = s->n_points;
    ode_options opt;
    ode_event evs[SIM_MAX_EVENTS];
    double unused;
    memset(r, 0, sizeof *r);
    r->n = n;
    r->t = malloc((n ? n : 1) * sizeof *r->t);
    r->y = malloc((n ? n : 1) * PENDULUM_DIM * sizeof *r->y);
    r->energy = malloc((n ? n : 1) * sizeof *r->energy);
    if (!r->t || !r->y || !r->energy) {
        sim_result_free(r);
        return -1;
    }
    sim_spec_times(s, r->t);
    sim_options(s, &opt, &unused);
    pendulum_params p = s->params;
    r->n_events = s->n_events <= SIM_MAX_EVENTS ? s->n_events : SIM_MAX_EVENTS;
    sim_ode_events(s, &p, evs);
    ode_events ev = {evs, r->n_events, r->events, 0, s->t0, -1};
    sim_balance bal = {&p, pendulum_energy(&p, s->y0), 0.0, 0.0};
    r->energy_balance = !sim_energy_conserved(&p);
    r->status =
        ode_solve_observed(sim_rhs, &p, PENDULUM_DIM, s->t0, s->y0, s->t1, r->t, n, r->y, &opt, &ev,
                           r->energy_balance ? sim_balance_step : NULL, &bal, &r->stats);
    if (s->n_events > SIM_MAX_EVENTS) r->status = ODE_BAD_INPUT;
    r->t_end = ev.t_end;
    r->stop_event = ev.stop_event;
    if (r->status == ODE_EVENT) sim_cut(r, ev.n_done);
    sim_energy(s, r);
    r->balance_max_rel = r->energy_balance ? bal.worst : NAN;
    if (sim_sensitivities(s, r)) {
        sim_result_free(r);
        return -1;
    }
    return 0;
}

void sim_result_free(sim_result *r)
{
    free(r->t);
    free(r->y);
    free(r->energy);
    free(r->sens_y);
    r->sens_y = NULL;
    r->n_sens = 0;
    for (size_t i = 0; i < r->n_events && i < SIM_MAX_EVENTS; i++)
        ode_event_hits_free(&r->events[i]);
    r->t = r->y = r->energy = NULL;
    r->n = 0;
    r->n_events = 0;
}
