/*
** sim.h: one simulation of the pendulum, from a validated spec to sampled
** trajectory, energy and solver statistics.
**
** This is the computation behind `pendulumd simulate` and
** POST /v1/simulations; the spec comes from server/spec.c (which validates
** it) or from tests. Pure computation: the result is plain arrays.
*/
#ifndef SIM_H
#define SIM_H

#include <stddef.h>

#include "ode.h"
#include "pendulum.h"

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
} sim_spec;

typedef struct sim_result {
    size_t n;       /* samples */
    double *t;      /* n times */
    double *y;      /* 4 columns of n: y[c * n + k] */
    double *energy; /* n energies */
    double energy_initial, energy_final;
    double max_rel_drift; /* max_k |E_k - E_0| / max(|E_0|, DBL_MIN) */
    ode_stats stats;
    ode_status status;
    double seconds; /* not set here: the caller may time the run */
} sim_result;

/* Standard spec: standard params, y0 = 0, t in [0, 10], 1001 points,
** dopri5, rtol 1e-9, atol 1e-12. */
void sim_spec_default(sim_spec *s);
void sim_spec_free(sim_spec *s); /* frees t_eval; the struct itself is the caller's */

/* The output times of a spec (t_eval or the even grid) into t[n_points]. */
void sim_spec_times(const sim_spec *s, double *t);

/* Run the spec. Returns 0 with *r filled (r->status says whether the solver
** reached t1; samples after a failure are NaN), or -1 when memory ran out.
** The spec must be valid (spec_parse_simulation or equivalent checks). */
int sim_run(const sim_spec *s, sim_result *r);
void sim_result_free(sim_result *r);

/* Relative energy drift |e - e0| / max(|e0|, DBL_MIN). */
double sim_rel_drift(double e, double e0);

#endif
