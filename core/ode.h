/*
** ode.h: adaptive explicit Runge-Kutta integration of y' = f(t, y).
**
** The solver knows nothing about pendulums: the system comes in as a
** callback with a context pointer, so tests drive it with problems that have
** exact solutions. Seven embedded pairs (rk_tableau.h): dopri5 (default),
** rkf45 (the paper's method), dop853, tsit5 (Tsitouras 5(4), dopri5's
** cost with a smaller error constant), vern7, vern8 and vern9 (Verner's
** 7(6), 8(7) and 9(8): tight tolerances). Error control
** follows SciPy's solve_ivp: the RMS norm of the local error estimate scaled
** by atol + rtol * max(|y|, |y_new|), safety factor 0.9, step changes bounded
** to [0.2, 10], no growth right after a rejection, Hairer's automatic first
** step. Output at requested times comes from each method's continuous
** extension, so t_eval never forces the step size.
**
** Two layers: ode_stepper is the step-by-step engine (one accepted step per
** call, dense output over the last step), ode_solve drives it over a span
** and samples it at t_eval; ode_solve_events also locates events (zeros of
** g(t, y) - value) on the dense output and may stop at one. Integration
** runs forward in time only.
** Memory: ode_stepper_new allocates; everything else uses caller buffers.
*/
#ifndef ODE_H
#define ODE_H

#include <stddef.h>

/* Right-hand side: write f(t, y) into dydt (n values; no aliasing with y).
** Return 0, or non-zero to abort the integration with ODE_RHS_FAILED. */
typedef int (*ode_rhs_fn)(double t, const double *y, double *dydt, void *ctx);

typedef enum {
    ODE_DOPRI5 = 0,
    ODE_RKF45 = 1,
    ODE_DOP853 = 2,
    ODE_TSIT5 = 3,
    ODE_VERN7 = 4,
    ODE_VERN8 = 5,
    ODE_VERN9 = 6
} ode_method;
#define ODE_N_METHODS 7 /* the methods are 0 .. ODE_N_METHODS - 1 */

typedef enum {
    ODE_SUCCESS = 0,    /* reached the end of the span */
    ODE_STEP_LIMIT,     /* max_steps step attempts used up */
    ODE_STEP_UNDERFLOW, /* the step size fell below 10 ulp of t */
    ODE_NONFINITE,      /* the state became NaN/Inf and shrinking did not help */
    ODE_RHS_FAILED,     /* the callback returned non-zero */
    ODE_BAD_INPUT,      /* invalid arguments (see ode_solve) */
    ODE_NO_MEMORY,
    ODE_EVENT /* a terminal event stopped the integration (ode_solve_events) */
} ode_status;

typedef struct ode_options {
    ode_method method;
    double rtol;        /* relative tolerance; values below 100 eps are raised to it */
    const double *atol; /* absolute tolerance: n_atol == 1 (scalar) or n values */
    size_t n_atol;
    double first_step; /* initial step; 0 selects it automatically */
    double max_step;   /* largest step; 0 means unbounded */
    long max_steps;    /* most step attempts (accepted + rejected); 0 means 1e7 */
} ode_options;

typedef struct ode_stats {
    long nfev;    /* right-hand side evaluations (a rejected step of rkf45, dop853,
                  ** vern7, vern8, vern9 costs one fewer than an accepted one: their
                  ** f(t + h, y_new) has no error weight and is evaluated only
                  ** for a step that is kept) */
    long naccept; /* accepted steps */
    long nreject; /* rejected steps */
} ode_stats;

/* solve_ivp's defaults: dopri5, rtol 1e-3, atol 1e-6 (the caller's
** *atol_storage must outlive the options). */
void ode_options_default(ode_options *o, double *atol_storage);

/* "dopri5", "rkf45", "dop853", "tsit5", "vern7", "vern8", "vern9";
** ode_method_parse returns 0 on a match, -1 otherwise. */
const char *ode_method_name(ode_method m);
int ode_method_parse(const char *name, ode_method *out);
/* Order of the propagated solution (5, 5, 8, 5, 7, 8, 9). */
int ode_method_order(ode_method m);
/* "success", "step_limit", "step_underflow", "nonfinite", "rhs_failed",
** "bad_input", "no_memory", "event". */
const char *ode_status_name(ode_status s);

typedef struct ode_stepper ode_stepper;

/* Start an integration from (t0, y0) towards t_bound > t0. Evaluates f once
** (once more when the first step is automatic). Returns NULL with *status
** set on bad input, allocation failure or a failing first evaluation. The
** stepper copies y0 and *opt (but not the atol array, which must outlive it). */
ode_stepper *ode_stepper_new(ode_rhs_fn f, void *ctx, size_t n, double t0, const double *y0,
                             double t_bound, const ode_options *opt, ode_status *status);
void ode_stepper_free(ode_stepper *s);

/* Take one accepted step (rejections happen inside). ODE_SUCCESS means a
** step was accepted or the end was already reached (see ode_stepper_done).
** A failure is final: later calls return the same status. */
ode_status ode_stepper_step(ode_stepper *s);
int ode_stepper_done(const ode_stepper *s);
double ode_stepper_t(const ode_stepper *s);     /* end of the last step */
double ode_stepper_t_old(const ode_stepper *s); /* start of the last step */
/* The state at ode_stepper_t: owned by the stepper, valid until its next step. */
const double *ode_stepper_y(const ode_stepper *s);
const ode_stats *ode_stepper_stats(const ode_stepper *s);

/* Continuous extension over the last accepted step: y(t) for t in
** [t_old, t]. dop853, vern7, vern8 and vern9 spend 3, 5, 7 and 9 extra
** evaluations per step, once, on the first call in that step (the order
** of the interpolant: dopri5 4, rkf45 3, dop853 7, tsit5 4, vern7 7,
** vern8 8, vern9 9).
** Returns ODE_BAD_INPUT before any step or outside the step. */
ode_status ode_stepper_dense(ode_stepper *s, double t, double *y);

/* Integrate from (t0, y0) to t1 > t0 and sample at the n_eval increasing
** times t_eval (all in [t0, t1]). y_out receives n * n_eval values, column
** by component: y_out[i * n_eval + k] is component i at t_eval[k]. On
** failure the samples not reached are NaN and the status says why. stats
** may be NULL. */
ode_status ode_solve(ode_rhs_fn f, void *ctx, size_t n, double t0, const double *y0, double t1,
                     const double *t_eval, size_t n_eval, double *y_out, const ode_options *opt,
                     ode_stats *stats);

/* ---- events -------------------------------------------------------------
** An event is a time where g(t, y) = value, g a scalar function of the
** state: a callback, or (g NULL) the component y[component]. It is found
** where g - value changes sign over an accepted step (at most one
** occurrence per event and step, as in solve_ivp: a step that holds two
** zeros of g - value with equal signs at its ends shows none), located by
** Brent's method on the method's continuous extension to a few ulp of t,
** never by shrinking steps. Convention: g - value exactly zero at t0 is no
** event, nor is a zero at a step end counted again in the next step. */
typedef double (*ode_event_fn)(double t, const double *y, void *ctx);

typedef struct ode_event {
    ode_event_fn g;   /* g(t, y); NULL: g = y[component] */
    void *ctx;        /* passed to g */
    size_t component; /* when g is NULL: 0..n-1 */
    double value;     /* the event is g(t, y) = value */
    int direction;    /* 1: rising (g - value from < 0 to >= 0) only, -1: falling only, 0: both */
    long terminal;    /* 0: never stops; N > 0: the N-th occurrence stops the integration */
} ode_event;

/* The occurrences of one event, in time order. Arrays are allocated by
** ode_solve_events; free them with ode_event_hits_free. */
typedef struct ode_event_hits {
    size_t count; /* occurrences found */
    double *t;    /* count times */
    double *y;    /* count states of n values: occurrence k at y + k n */
    size_t cap;   /* allocated occurrences */
} ode_event_hits;

/* Events in, occurrences and the end of the integration out. */
typedef struct ode_events {
    const ode_event *spec; /* count events (the caller's) */
    size_t count;
    ode_event_hits *hits; /* count results (the caller's array, zeroed by the call) */
    size_t n_done;        /* out: samples of t_eval written (t_eval[k] <= t_end) */
    double t_end;         /* out: where the integration ended (t1, a terminal event, a failure) */
    long stop_event;      /* out: index of the terminal event that stopped it, else -1 */
} ode_events;

/* ode_solve with events (ev may be NULL: then exactly ode_solve). Returns
** ODE_EVENT when a terminal event stopped the integration at ev->t_end:
** samples of t_eval after it are not written (NaN) and ev->n_done counts
** those that are; the stop's state is the terminal event's last hit.
** Multiple events in one step are handled in time order, and those after
** a terminal stop are dropped. Bad events (direction outside -1..1,
** terminal < 0, component >= n without g) give ODE_BAD_INPUT. The hit
** arrays are the caller's to free (ode_event_hits_free), also on failure. */
ode_status ode_solve_events(ode_rhs_fn f, void *ctx, size_t n, double t0, const double *y0,
                            double t1, const double *t_eval, size_t n_eval, double *y_out,
                            const ode_options *opt, ode_events *ev, ode_stats *stats);
void ode_event_hits_free(ode_event_hits *h);

/* Called after every accepted step, before its events and samples, with
** the stepper (its dense output is that step's): for quadratures along the
** solution. Return 0, or non-zero to stop with ODE_RHS_FAILED. It must not
** step the stepper; dense output there may cost the extra stages (stats). */
typedef int (*ode_step_fn)(ode_stepper *s, void *ctx);

/* ode_solve_events with on_step (NULL: exactly ode_solve_events) called
** after every accepted step; the steps are the same either way. */
ode_status ode_solve_observed(ode_rhs_fn f, void *ctx, size_t n, double t0, const double *y0,
                              double t1, const double *t_eval, size_t n_eval, double *y_out,
                              const ode_options *opt, ode_events *ev, ode_step_fn on_step,
                              void *step_ctx, ode_stats *stats);

/* nsteps fixed steps of size h with the method's propagating formula (no
** error control): for order-of-convergence studies. y_end gets the state at
** t0 + nsteps h. */
ode_status ode_solve_fixed(ode_method m, ode_rhs_fn f, void *ctx, size_t n, double t0,
                           const double *y0, double h, long nsteps, double *y_end,
                           ode_stats *stats);

#endif
