/*
** rk_tableau.h: Butcher tableaux of the explicit embedded Runge-Kutta pairs
** the solver (ode.c) offers, with the data their dense output needs.
**
** A tableau is immutable static data; ode.c owns the algorithm. Stage
** layout follows Hairer, Norsett & Wanner (Solving ODEs I, II.4-II.6): stage
** i is evaluated at t + c[i] h from y + h sum_j a[i][j] k_j, the solution
** advances with b (local extrapolation: the higher-order formula), and the
** error estimate is h sum_i e[i] k_i where k_s is f(t + h, y_new), which
** every method here evaluates anyway (it is the next step's first stage).
**
** Each tableau also carries `step`, its stages compiled with the
** coefficients as constants (one template in rk_tableau.c, instantiated per
** method), which is what the solver runs; the arrays stay the reference
** and serve the dense output.
*/
#ifndef RK_TABLEAU_H
#define RK_TABLEAU_H

#include <stddef.h>

#define RK_MAX_STAGES 26 /* stages including FSAL and dense-output extras (vern9) */
#define RK_DENSE_ROWS 9  /* rows of n the dense output keeps per step (vern9's degree) */

/* How a method's continuous extension is evaluated:
**   RK_DENSE_HERMITE3: cubic Hermite on the step's ends and slopes (rkf45);
**   RK_DENSE_POLY: y_old + h sum_i k_i b_i(theta), each b_i by Horner at
**     every point (dopri5: measured on the standard cases, 1001 points over
**     t = 0..10, POWERS' per-step sums with runtime weights came out 5%
**     slower at rtol 1e-9, where steps hold about one point each, and 26%
**     faster at 1e-6; kept for the default tolerance);
**   RK_DENSE_POWERS: the same form, after `extra` stages, with the sums
**     h sum_i p[i][q] k_i formed once per step so that a point costs one
**     polynomial per component (tsit5, vern7, vern9: the root finder of the
**     events evaluates the interpolant many times per step);
**   RK_DENSE_DOP853: Hairer's CONTD8 form after 3 extra stages. */
typedef enum { RK_DENSE_HERMITE3, RK_DENSE_POLY, RK_DENSE_DOP853, RK_DENSE_POWERS } rk_dense_kind;

/* What one trial step reads and writes (see rk_step_fn). */
typedef struct rk_step_io {
    int (*f)(double t, const double *y, double *dydt, void *ctx); /* the system */
    void *ctx;                                                    /* passed to f */
    size_t n;                                                     /* components */
    long nfev;                /* incremented once per evaluation of f */
    double *k[RK_MAX_STAGES]; /* stage rows of n; k[0] = f(t, y) on entry */
    double *y_tmp;            /* n scratch values */
} rk_step_io;

/* One trial step of size h from (t, y): computes k_1..k_{s-1}, y_new =
** y + h sum b_j k_j, k_s = f(t + h, y_new), and the unscaled error sums
** err[i] = sum_j e_j k_j[i] (err3 likewise with e3; untouched when the
** method has none). Returns 0, or -1 as soon as f fails.
** Exception: when k_s has no weight in the error sums (RK_DEFERS_LAST),
** the routine does not evaluate it and leaves row s alone; the caller
** evaluates f(t + h, y_new) itself once it keeps the step, so a rejected
** step costs one evaluation less (rkf45, dop853, vern7, vern9). */
typedef int (*rk_step_fn)(rk_step_io *io, double t, const double *y, double h, double *y_new,
                          double *err, double *err3);

/* Whether a method's k_s = f(t + h, y_new) stays out of its error
** estimate (e[s] and e3[s] zero): then rk_step_fn leaves that evaluation
** to the caller. One rule for the step routines and the driver. */
#define RK_DEFERS_LAST(e, e3, s) ((e)[s] == 0.0 && (!(e3) || (e3)[s] == 0.0))

typedef struct rk_tableau {
    rk_step_fn step; /* the stages with these coefficients compiled in */
    const char *name;
    int stages;       /* s: stages per step, k_0..k_{s-1}; k_s = f(t+h, y_new) */
    int order;        /* order of the propagated solution */
    int error_order;  /* order of the embedded error estimator */
    const double *c;  /* s+1+extra nodes (c[s] = 1) */
    const double *a;  /* rows of RK_MAX_STAGES coefficients, one per stage */
    const double *b;  /* s weights */
    const double *e;  /* s+1 error weights (5th-order estimate for dop853) */
    const double *e3; /* dop853 only: s+1 3rd-order error weights, else NULL */
    rk_dense_kind dense;
    int dense_degree; /* POLY, POWERS: degree of the interpolant in theta */
    const double *p;  /* POLY, POWERS: (s+1+extra) x dense_degree coefficients,
                      ** p[i][q] multiplying theta^(q+1) k_i */
    int extra;        /* DOP853, POWERS: extra stages for dense output, rows
                      ** s+1.. of a (each may use every earlier row) */
    const double *d;  /* RK_DENSE_DOP853: 4 rows of RK_MAX_STAGES */
} rk_tableau;

extern const rk_tableau rk_dopri5; /* Dormand-Prince 5(4), FSAL, 4th-order dense output */
extern const rk_tableau rk_rkf45;  /* Runge-Kutta-Fehlberg 4(5), cubic Hermite dense output */
extern const rk_tableau rk_dop853; /* Dormand-Prince 8(5,3), 7th-order dense output */
extern const rk_tableau rk_tsit5;  /* Tsitouras 5(4), FSAL, 4th-order dense output */
extern const rk_tableau rk_vern7;  /* Verner 7(6) "most efficient", 7th-order dense (+5 stages) */
extern const rk_tableau rk_vern8;  /* Verner 8(7) "most efficient", 8th-order dense (+7 stages) */
extern const rk_tableau rk_vern9;  /* Verner 9(8) "most efficient", 9th-order dense (+9 stages) */

#endif
