/*
** sens.h: forward sensitivities of the pendulum's trajectory with respect
** to its parameters and its start state.
**
** For a chosen list of free quantities q (any of the 10 parameters and the
** 4 start-state components) the state y is integrated together with the
** variational equations dS/dt = J_y S + J_p, S = dy/dq, S(t0) = 0 for a
** parameter and the unit vector for a start-state component, as one system
** of 4 + 4 nfree equations through ode_solve, and sampled at arbitrary
** increasing output times. This is what the least-squares fit (fit.h) uses
** for its Jacobian: exact up to the integration error, never a finite
** difference.
**
** Error control covers every component, state and sensitivities alike (what
** solve_ivp does with the same augmented system, and CVODES' default with
** errconS): the LM step and the covariance are only as good as the
** Jacobian, and a step size chosen for the state alone lets the
** sensitivities, which grow faster, drift. Tuned for fits: dop853 at rtol
** 1e-10 by default. Pure computation; sens_solve allocates one buffer.
*/
#ifndef SENS_H
#define SENS_H

#include <stddef.h>

#include "ode.h"
#include "pendulum.h"

/* Free quantities: 0..9 are the parameters in pendulum_param_names order,
** SENS_Y0 + c the start-state component c (PENDULUM_X ... PENDULUM_OMEGA). */
enum { SENS_N_PARAMS = 10, SENS_Y0 = 10, SENS_N_QUANTITIES = 14 };

/* "M", ..., "Omega", "y0.x", "y0.theta", "y0.v", "y0.omega"; NULL out of range. */
const char *sens_quantity_name(int q);
/* The index of a quantity name, or -1. name is borrowed. */
int sens_quantity_parse(const char *name);

typedef struct sens_options {
    ode_method method; /* dop853 by default */
    double rtol;       /* 1e-10 by default */
    double atol;       /* 1e-12 by default, for the state and the sensitivities */
    long max_steps;    /* 0: the solver's default */
} sens_options;

void sens_options_default(sens_options *o);

/* Rows of the augmented state: 4 + 4 nfree. */
size_t sens_width(int nfree);

/* Integrate from (t0, y0) with parameters *p and sample at the n_eval
** strictly increasing times t_eval (t0 <= t_eval[0], t_eval[n_eval-1] > t0).
** qfree lists nfree distinct quantity indices (may be NULL when nfree is 0).
** out (caller's, sens_width(nfree) * n_eval values) receives, as ode_solve
** lays it out:
**     out[c * n_eval + k]             = y_c(t_eval[k])           (c < 4)
**     out[(4 + 4 j + c) * n_eval + k] = d y_c(t_eval[k]) / d q_j
** Samples not reached after a failure are NaN and the status says why;
** on ODE_BAD_INPUT (an invalid list or times) or ODE_NO_MEMORY out may be
** left untouched. opt may be
** NULL for the defaults, stats may be NULL. All pointers are borrowed. */
ode_status sens_solve(const pendulum_params *p, double t0, const double *y0, const int *qfree,
                      int nfree, const double *t_eval, size_t n_eval, double *out,
                      const sens_options *opt, ode_stats *stats);

#endif
