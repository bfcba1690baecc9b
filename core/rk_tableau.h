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
*/
#ifndef RK_TABLEAU_H
#define RK_TABLEAU_H

#define RK_MAX_STAGES 16 /* stages including FSAL and dense-output extras */

typedef enum { RK_DENSE_HERMITE3, RK_DENSE_POLY, RK_DENSE_DOP853 } rk_dense_kind;

typedef struct rk_tableau {
    const char *name;
    int stages;            /* s: stages per step, k_0..k_{s-1}; k_s = f(t+h, y_new) */
    int order;             /* order of the propagated solution */
    int error_order;       /* order of the embedded error estimator */
    const double *c;       /* s+1+extra nodes (c[s] = 1) */
    const double *a;       /* rows of RK_MAX_STAGES coefficients, one per stage */
    const double *b;       /* s weights */
    const double *e;       /* s+1 error weights (5th-order estimate for dop853) */
    const double *e3;      /* dop853 only: s+1 3rd-order error weights, else NULL */
    rk_dense_kind dense;
    int dense_degree;      /* RK_DENSE_POLY: degree of the interpolant in theta */
    const double *p;       /* RK_DENSE_POLY: (s+1) x dense_degree coefficients */
    int extra;             /* RK_DENSE_DOP853: extra stages for dense output (3) */
    const double *d;       /* RK_DENSE_DOP853: 4 rows of RK_MAX_STAGES */
} rk_tableau;

extern const rk_tableau rk_dopri5; /* Dormand-Prince 5(4), FSAL, 4th-order dense output */
extern const rk_tableau rk_rkf45;  /* Runge-Kutta-Fehlberg 4(5), cubic Hermite dense output */
extern const rk_tableau rk_dop853; /* Dormand-Prince 8(5,3), 7th-order dense output */

#endif
