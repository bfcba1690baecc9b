/*
** lbfgs.h: full-batch L-BFGS with a strong-Wolfe line search.
**
** The objective comes in as a callback (loss and gradient at a point), so
** the optimiser knows nothing about networks; tests drive it with
** Rosenbrock. Two-loop recursion over the last m (s, y) pairs with the
** scaling gamma = s'y / y'y; the line search is the bracketing + zoom
** algorithm of Nocedal & Wright (3.5/3.6) with safeguarded cubic
** interpolation, in the form of PyTorch's torch.optim.LBFGS
** (line_search_fn="strong_wolfe"). Iteration is step by step so that the
** caller can report progress, check a cancel flag and checkpoint between
** iterations; the history serialises for checkpoints.
**
** lbfgs_new allocates (2 m n + 5 n doubles); the rest uses that memory.
*/
#ifndef LBFGS_H
#define LBFGS_H

#include <stddef.h>

#include "bytebuf.h"

/* Loss and gradient at x (n values): write *f and g[0..n). Return 0, or
** non-zero to abort the iteration (LBFGS_ABORTED). */
typedef int (*lbfgs_fn)(const double *x, double *f, double *g, void *ctx);

typedef struct lbfgs_options {
    int m;             /* history pairs, >= 1 (default 100) */
    double c1, c2;     /* Wolfe constants, 0 < c1 < c2 < 1 (1e-4, 0.9) */
    int max_ls;        /* evaluations per line search (25) */
    double tol_grad;   /* converged when max |g| <= tol_grad (0: never) */
    double tol_change; /* converged when max |step| or |f change| <= tol_change (0: never);
                          also the zoom's bracket-width floor (1e-14 when 0) */
} lbfgs_options;

typedef enum {
    LBFGS_OK = 0,    /* an iteration was taken, f decreased */
    LBFGS_CONVERGED, /* a tolerance was met (x is the last iterate) */
    LBFGS_STALLED,   /* no decrease even along steepest descent: x unchanged */
    LBFGS_NONFINITE, /* the loss or gradient became NaN/Inf at the start point */
    LBFGS_ABORTED    /* the callback returned non-zero */
} lbfgs_status;

typedef struct lbfgs lbfgs;

void lbfgs_options_default(lbfgs_options *o);

/* State for n variables; NULL on bad options or no memory. */
lbfgs *lbfgs_new(size_t n, const lbfgs_options *o);
void lbfgs_free(lbfgs *s);

/* Evaluate at x and clear the history. Returns LBFGS_OK, LBFGS_NONFINITE or
** LBFGS_ABORTED. */
lbfgs_status lbfgs_begin(lbfgs *s, const double *x, lbfgs_fn fn, void *ctx);

/* One iteration from x (the point of the last begin/iterate; updated in
** place). A failed line search clears the history and retries from
** steepest descent on the next call before reporting LBFGS_STALLED. */
lbfgs_status lbfgs_iterate(lbfgs *s, double *x, lbfgs_fn fn, void *ctx);

double lbfgs_f(const lbfgs *s);        /* loss at the current point */
const double *lbfgs_g(const lbfgs *s); /* its gradient (n values) */
long lbfgs_iterations(const lbfgs *s);
long lbfgs_evaluations(const lbfgs *s);
double lbfgs_last_step(const lbfgs *s); /* t of the last line search */

/* The complete state (history included) for checkpoints, and back. Load
** needs a state made by lbfgs_new with the same n and m; returns 0, or -1
** when the bytes do not fit it (state then unspecified: begin again). */
void lbfgs_save(const lbfgs *s, bytebuf *b);
int lbfgs_load(lbfgs *s, bytebuf_reader *r);

#endif
