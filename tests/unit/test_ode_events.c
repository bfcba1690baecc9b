/*
** test_ode_events.c: events (ode_solve_events, and through sim_run) on
** problems whose zeros are known: the harmonic oscillator y = cos t, whose
** y = value crossings are arccos values, a time event g = t, the pendulum's
** energy under damping. Checks times, states, directions, counts, terminal
** stops with the cut output grid, the t0 convention, and that events never
** change the steps taken.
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

static const ode_method ev_methods[] = {ODE_DOPRI5, ODE_RKF45, ODE_DOP853, ODE_TSIT5,
                                        ODE_VERN7,  ODE_VERN8, ODE_VERN9};
#define N_EV_METHODS 7

static int osc(double t, const double *y, double *dydt, void *ctx)
{
    (void)t;
    (void)ctx;
    dydt[0] = y[1];
    dydt[1] = -y[0];
    return 0;
}

static double time_g(double t, const double *y, void *ctx)
{
    (void)y;
    (void)ctx;
    return t;
}

static ode_options ev_opts(ode_method m, double rtol, const double *atol)
{
    ode_options o;
    double unused;
    ode_options_default(&o, &unused);
    o.method = m;
    o.rtol = rtol;
    o.atol = atol;
    return o;
}

static void free_hits(ode_event_hits *h, size_t n)
{
    for (size_t i = 0; i < n; i++) ode_event_hits_free(&h[i]);
}

TEST(ode_events_oscillator_crossings)
{
    /* y = cos t on [0, 10]: y = 0 at pi/2 (falling), 3pi/2 (rising), 5pi/2
    ** (falling); y = 0.5 at pi/3 (falling), 5pi/3 (rising), 7pi/3 (falling);
    ** t = 2.5 once. */
    const double y0[2] = {1.0, 0.0}, atol = 1e-12;
    const ode_event spec[4] = {{NULL, NULL, 0, 0.0, 0, 0},
                               {NULL, NULL, 0, 0.0, 1, 0},
                               {NULL, NULL, 0, 0.5, -1, 0},
                               {time_g, NULL, 0, 2.5, 0, 0}};
    const double want0[3] = {M_PI / 2, 3 * M_PI / 2, 5 * M_PI / 2};
    const double want2[2] = {M_PI / 3, 7 * M_PI / 3};
    for (int mi = 0; mi < N_EV_METHODS; mi++) {
        ode_event_hits hits[4];
        ode_events ev = {spec, 4, hits, 0, 0.0, 0};
        ode_options o = ev_opts(ev_methods[mi], 1e-10, &atol);
        double t_end = 10.0, y[2], worst = 0.0, on = 0.0;
        ode_status st = ode_solve_events(osc, NULL, 2, 0.0, y0, 10.0, &t_end, 1, y, &o, &ev, NULL);
        CHECK(st == ODE_SUCCESS && ev.stop_event == -1 && ev.n_done == 1 && ev.t_end == 10.0);
        CHECK(hits[0].count == 3 && hits[1].count == 1 && hits[2].count == 2 && hits[3].count == 1);
        for (int k = 0; k < 3; k++) {
            worst = fmax(worst, fabs(hits[0].t[k] - want0[k]));
            on = fmax(on, fabs(hits[0].y[2 * k]));
            CHECK_NEAR(hits[0].y[2 * k + 1], -sin(want0[k]), 1e-8);
        }
        worst = fmax(worst, fabs(hits[1].t[0] - want0[1]));
        for (int k = 0; k < 2; k++) {
            worst = fmax(worst, fabs(hits[2].t[k] - want2[k]));
            on = fmax(on, fabs(hits[2].y[2 * k] - 0.5));
        }
        /* the time event is exact to the root finder's ulp */
        CHECK_MSG(fabs(hits[3].t[0] - 2.5) <= 4 * DBL_EPSILON * 2.5, "%s: t = %.17g",
                  ode_method_name(ev_methods[mi]), hits[3].t[0]);
        printf("    events %s: times within %.1e of the exact ones, g(root) on the interpolant "
               "%.1e\n",
               ode_method_name(ev_methods[mi]), worst, on);
        /* the solution's own error (rtol 1e-10 over 10 time units) bounds the
        ** times; the root finder puts g to ~ulp on the interpolant */
        CHECK(worst < 1e-8);
        CHECK(on < 1e-14);
        free_hits(hits, 4);
    }
}

TEST(ode_events_terminal_stop_cuts_the_grid)
{
    enum { NE = 101 };
    const double y0[2] = {1.0, 0.0}, atol = 1e-12;
    double t_eval[NE], y[2 * NE];
    for (int k = 0; k < NE; k++) t_eval[k] = 10.0 * k / (NE - 1);
    /* the 2nd crossing of y = 0 (3pi/2 = 4.712) stops; the y = -0.9
    ** crossings after it (falling at 2.69 is before; rising at 3.59 is
    ** before; falling at 8.97 is after) are not recorded past the stop. */
    const ode_event spec[2] = {{NULL, NULL, 0, 0.0, 0, 2}, {NULL, NULL, 0, -0.9, 0, 0}};
    for (int mi = 0; mi < N_EV_METHODS; mi++) {
        ode_event_hits hits[2];
        ode_events ev = {spec, 2, hits, 0, 0.0, 0};
        ode_options o = ev_opts(ev_methods[mi], 1e-10, &atol);
        ode_stats with, without;
        ode_status st =
            ode_solve_events(osc, NULL, 2, 0.0, y0, 10.0, t_eval, NE, y, &o, &ev, &with);
        CHECK(st == ODE_EVENT && strcmp(ode_status_name(st), "event") == 0);
        CHECK(ev.stop_event == 0 && hits[0].count == 2 && hits[1].count == 2);
        CHECK_NEAR(ev.t_end, 3 * M_PI / 2, 1e-8);
        CHECK(ev.t_end == hits[0].t[1]);
        CHECK(ev.n_done == 48); /* t_eval[47] = 4.7 <= 4.712 < t_eval[48] = 4.8 */
        CHECK(!isnan(y[47]) && isnan(y[48]) && isnan(y[NE + 48]));
        CHECK_NEAR(y[47], cos(4.7), 1e-8);
        free_hits(hits, 2);
        /* events never shrink a step: the same steps without them, up to the stop */
        CHECK(ode_solve(osc, NULL, 2, 0.0, y0, 10.0, t_eval, NE, y, &o, &without) == ODE_SUCCESS);
        CHECK(with.naccept <= without.naccept && with.nreject <= without.nreject);
    }
}

TEST(ode_events_not_at_t0_and_bad_input)
{
    /* y = sin t starts on the event y = 0: not reported at t0; next at pi */
    const double y0[2] = {0.0, 1.0}, atol = 1e-12;
    ode_event spec = {NULL, NULL, 0, 0.0, 0, 0};
    ode_event_hits hits;
    ode_events ev = {&spec, 1, &hits, 0, 0.0, 0};
    ode_options o = ev_opts(ODE_DOP853, 1e-10, &atol);
    double t_end = 4.0, y[2];
    CHECK(ode_solve_events(osc, NULL, 2, 0.0, y0, 4.0, &t_end, 1, y, &o, &ev, NULL) == ODE_SUCCESS);
    CHECK(hits.count == 1);
    CHECK_NEAR(hits.t[0], M_PI, 1e-9);
    ode_event_hits_free(&hits);
    /* steps are the same with events as without, every method, no stop */
    for (int mi = 0; mi < N_EV_METHODS; mi++) {
        ode_options om = ev_opts(ev_methods[mi], 1e-8, &atol);
        ode_stats a, b;
        CHECK(ode_solve_events(osc, NULL, 2, 0.0, y0, 4.0, &t_end, 1, y, &om, &ev, &a) ==
              ODE_SUCCESS);
        ode_event_hits_free(&hits);
        CHECK(ode_solve(osc, NULL, 2, 0.0, y0, 4.0, &t_end, 1, y, &om, &b) == ODE_SUCCESS);
        CHECK(a.naccept == b.naccept && a.nreject == b.nreject);
    }
    spec.direction = 2;
    CHECK(ode_solve_events(osc, NULL, 2, 0.0, y0, 4.0, &t_end, 1, y, &o, &ev, NULL) ==
          ODE_BAD_INPUT);
    spec.direction = 0;
    spec.component = 2; /* n = 2 */
    CHECK(ode_solve_events(osc, NULL, 2, 0.0, y0, 4.0, &t_end, 1, y, &o, &ev, NULL) ==
          ODE_BAD_INPUT);
    spec.component = 0;
    spec.terminal = -1;
    CHECK(ode_solve_events(osc, NULL, 2, 0.0, y0, 4.0, &t_end, 1, y, &o, &ev, NULL) ==
          ODE_BAD_INPUT);
    CHECK(hits.count == 0 && hits.t == NULL);
}

TEST(ode_events_through_sim_run)
{
    /* damped pendulum case 4: the energy falls through -3 J once (terminal,
    ** at t = 2.05), theta crosses 0 before */
    sim_spec s;
    sim_result r;
    sim_spec_default(&s);
    s.y0[PENDULUM_X] = 0.3;
    s.y0[PENDULUM_THETA] = 1.0;
    s.params.c_x = 0.3;
    s.params.c_theta = 0.05;
    s.t1 = 100.0;
    s.n_points = 1001;
    s.method = ODE_VERN9;
    s.n_events = 2;
    s.events[0] = (sim_event){PENDULUM_THETA, 0.0, 0, 0, "theta"};
    s.events[1] = (sim_event){SIM_EVENT_ENERGY, -3.0, -1, 1, "energy"};
    CHECK(sim_run(&s, &r) == 0);
    CHECK(r.status == ODE_EVENT && r.stop_event == 1 && r.n_events == 2);
    CHECK(r.events[1].count == 1 && r.events[0].count >= 1);
    double e_stop = pendulum_energy(&s.params, r.events[1].y);
    printf("    sim events: energy -3 J at t = %.6f (E there %.3e off), %zu theta zeros, %zu "
           "samples kept\n",
           r.t_end, e_stop + 3.0, r.events[0].count, r.n);
    CHECK_NEAR(e_stop, -3.0, 1e-12);
    CHECK(r.t_end > 0.0 && r.t_end < 100.0 && r.n < 1001 && r.t[r.n - 1] <= r.t_end);
    CHECK(r.n == (size_t)floor(r.t_end / 0.1) + 1);
    for (size_t k = 0; k < r.n; k++) CHECK(!isnan(r.y[3 * r.n + k]) && !isnan(r.energy[k]));
    for (size_t k = 0; k < r.events[0].count; k++) {
        CHECK(fabs(r.events[0].y[4 * k + PENDULUM_THETA]) < 1e-13);
        CHECK(r.events[0].t[k] < r.t_end);
    }
    sim_result_free(&r);
    s.events[1].direction = 3;
    CHECK(sim_run(&s, &r) == 0 && r.status == ODE_BAD_INPUT);
    sim_result_free(&r);
}
