/*
** sim.h: one simulation of the pendulum, from a validated spec to sampled
** trajectory, energy and solver statistics.
**
** This is the computation behind `pendulumd simulate` and
** POST /v1/simulations; the spec comes from server/spec.c (which validates
** it) or from tests. Pure computation: the result is plain arrays.
**
** Events: a spec may name up to SIM_MAX_EVENTS events, each a quantity (a
** state component or the total energy) reaching a value, in a direction,
** optionally terminal; the result holds each event's times and states
** (ode_solve_events locates them on the solver's dense output), and a
** terminal stop cuts the sampled trajectory at the stop.
**
** Sensitivities: a spec may name any of sens.h's quantities; the result
** then holds dy/dq on the (possibly cut) output grid, integrated by
** sens_solve after the trajectory's own run, as one augmented system with
** the spec's method, rtol, smallest atol and max_steps and error control
** over every component. The trajectory is the one a spec without
** sensitivities gives, bit for bit; the sensitivities carry the augmented
** run's own integration error.
*/
#ifndef SIM_H
#define SIM_H

#include <stddef.h>

#include "ode.h"
#include "pendulum.h"
#include "sens.h"

#define SIM_MAX_EVENTS     16
#define SIM_EVENT_NAME_MAX 32             /* characters of sim_event.name */
enum { SIM_EVENT_ENERGY = PENDULUM_DIM }; /* sim_event.quantity beside 0..3 */

typedef struct sim_event {
    int quantity;                      /* PENDULUM_X .. PENDULUM_OMEGA, or SIM_EVENT_ENERGY */
    double value;                      /* the event is quantity = value */
    int direction;                     /* 1: rising through value only, -1: falling only, 0: both */
    long terminal;                     /* 0: never stops; N > 0: stop at the N-th occurrence */
    char name[SIM_EVENT_NAME_MAX + 1]; /* the client's label ("" when unnamed): not used here */
} sim_event;

typedef struct sim_spec {
    pendulum_params params;
    double y0[PENDULUM_DIM];
    double t0, t1;
    size_t n_points; /* number of output times */
    double *t_eval;  /* owned; NULL means n_points evenly spaced over [t0, t1] */
    ode_method method;
    double rtol;
    double atol[PENDULUM_DIM]; /* per component (a scalar is copied to all four) */
    double first_step;         /* 0: automatic */
    double max_step;           /* 0: unbounded */
    long max_steps;            /* 0: the solver's default */
    size_t n_events;           /* 0..SIM_MAX_EVENTS */
    sim_event events[SIM_MAX_EVENTS];
    /* Sensitivities asked for: distinct sens.h quantities (parameters and
    ** start-state components), in the client's order. */
    size_t n_sens; /* 0..SENS_N_QUANTITIES */
    int sens[SENS_N_QUANTITIES];
} sim_spec;

typedef struct sim_result {
    size_t n;       /* samples (after a terminal event: those at t <= t_end) */
    double *t;      /* n times */
    double *y;      /* 4 columns of n: y[c * n + k] */
    double *energy; /* n energies */
    double energy_initial, energy_final;
    double max_rel_drift; /* max_k |E_k - E_0| / max(|E_0|, DBL_MIN) */
    /* Where damping or forcing is on (c_x, c_theta or F0 nonzero) E is not
    ** conserved and the drift is physics: then energy_balance is 1 and
    ** balance_max_rel = max over the accepted steps' ends t of
    ** |E(t) - E_0 - W(t)| / max(|E_0|, DBL_MIN), with W(t) the integral of
    ** the power dE/dt = F(t) v - c_x v^2 - c_theta omega^2 along the
    ** solution (5-point Gauss-Legendre per step on the dense output): the
    ** solver's error, not the physics. 0 and NaN for a conservative run. */
    int energy_balance;
    double balance_max_rel;
    ode_stats stats;
    ode_status status; /* ODE_EVENT: a terminal event stopped the run at t_end */
    double seconds;    /* not set here: the caller may time the run */
    double t_end;      /* where the integration ended (t1 on success) */
    long stop_event;   /* index into spec->events of the terminal stop, else -1 */
    size_t n_events;   /* = spec->n_events */
    ode_event_hits events[SIM_MAX_EVENTS]; /* per event: count, t[count], y[count x 4] */
    /* dy/dq on the output grid for the spec's n_sens quantities sens[],
    ** from sens_solve (a run of its own: see sim_run):
    ** sens_y[(4 j + c) * n + k] = d y_c(t_k) / d q_j; NULL when n_sens is 0. */
    size_t n_sens;
    int sens[SENS_N_QUANTITIES];
    double *sens_y;
    ode_status sens_status; /* whether that run reached t[n-1]; NaN samples after */
    ode_stats sens_stats;
} sim_result;

/* Standard spec: standard params, y0 = 0, t in [0, 10], 1001 points,
** dopri5, rtol 1e-9, atol 1e-12. */
void sim_spec_default(sim_spec *s);
/* Whether E is conserved with these parameters: no damping, no forcing. */
int sim_energy_conserved(const pendulum_params *p);
void sim_spec_free(sim_spec *s); /* frees t_eval; the struct itself is the caller's */

/* The output times of a spec (t_eval or the even grid) into t[n_points]. */
void sim_spec_times(const sim_spec *s, double *t);

/* Run the spec. Returns 0 with *r filled (r->status says whether the solver
** reached t1; samples after a failure are NaN; after a terminal event r->n
** is cut to the samples at or before the stop; r->sens_status likewise for
** the sensitivities), or -1 when memory ran out.
** The spec must be valid (spec_parse_simulation or equivalent checks; an
** event with a quantity outside 0..SIM_EVENT_ENERGY, a direction outside
** -1..1 or terminal < 0 gives r->status ODE_BAD_INPUT). */
int sim_run(const sim_spec *s, sim_result *r);
void sim_result_free(sim_result *r); /* the arrays, the event hits included */

/* Relative energy drift |e - e0| / max(|e0|, DBL_MIN). */
double sim_rel_drift(double e, double e0);

#endif
