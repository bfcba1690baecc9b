/*
** lbfgs.c: L-BFGS two-loop recursion and the strong-Wolfe line search (see
** lbfgs.h). The line search follows PyTorch's _strong_wolfe step for step
** (including its bracket bookkeeping and the insufficient-progress
** safeguard), so behaviour on a given problem matches what the lab would
** see in torch.optim.LBFGS. Vectors are n doubles; the gradient buffers of
** the line search rotate through a small pool instead of being copied.
*/
#include "lbfgs.h"

#include <cblas.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LBFGS_POOL 3

struct lbfgs {
    size_t n;
    lbfgs_options o;
    double f;   /* loss at the current point */
    double *g;  /* its gradient */
    double *d;  /* search direction */
    double *xt; /* trial point */
    double *pool[LBFGS_POOL];
    double *S, *Y;   /* m x n ring buffers of s = x_{k+1} - x_k, y = g_{k+1} - g_k */
    double *rho;     /* 1 / y's per pair */
    double *alpha;   /* two-loop scratch, m */
    int count, head; /* stored pairs, index of the next slot */
    long iter, evals;
    double last_t;
};

void lbfgs_options_default(lbfgs_options *o)
{
    o->m = 100;
    o->c1 = 1e-4;
    o->c2 = 0.9;
    o->max_ls = 25;
    o->tol_grad = 0.0;
    o->tol_change = 0.0;
}

lbfgs *lbfgs_new(size_t n, const lbfgs_options *o)
{
    if (n == 0 || o->m < 1 || !(o->c1 > 0 && o->c1 < o->c2 && o->c2 < 1) || o->max_ls < 1)
        return NULL;
    lbfgs *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->n = n;
    s->o = *o;
    size_t m = (size_t)o->m;
    s->g = malloc(n * sizeof(double));
    s->d = malloc(n * sizeof(double));
    s->xt = malloc(n * sizeof(double));
    int ok = s->g && s->d && s->xt;
    for (int i = 0; i < LBFGS_POOL; i++) ok = ok && (s->pool[i] = malloc(n * sizeof(double)));
    ok = ok && m <= (size_t)-1 / sizeof(double) / n;
    if (ok) {
        s->S = malloc(m * n * sizeof(double));
        s->Y = malloc(m * n * sizeof(double));
        s->rho = malloc(m * sizeof(double));
        s->alpha = malloc(m * sizeof(double));
        ok = s->S && s->Y && s->rho && s->alpha;
    }
    if (!ok) {
        lbfgs_free(s);
        return NULL;
    }
    return s;
}

void lbfgs_free(lbfgs *s)
{
    if (!s) return;
    free(s->g);
    free(s->d);
    free(s->xt);
    for (int i = 0; i < LBFGS_POOL; i++) free(s->pool[i]);
    free(s->S);
    free(s->Y);
    free(s->rho);
    free(s->alpha);
    free(s);
}

double lbfgs_f(const lbfgs *s) { return s->f; }
const double *lbfgs_g(const lbfgs *s) { return s->g; }
long lbfgs_iterations(const lbfgs *s) { return s->iter; }
long lbfgs_evaluations(const lbfgs *s) { return s->evals; }
double lbfgs_last_step(const lbfgs *s) { return s->last_t; }

static int lbfgs_finite(const double *v, size_t n)
{
    double acc = 0.0;
    for (size_t i = 0; i < n; i++) acc += v[i] * 0.0;
    return acc == 0.0;
}

lbfgs_status lbfgs_begin(lbfgs *s, const double *x, lbfgs_fn fn, void *ctx)
{
    s->count = s->head = 0;
    s->iter = 0;
    s->last_t = 0.0;
    s->evals++;
    if (fn(x, &s->f, s->g, ctx) != 0) return LBFGS_ABORTED;
    if (!isfinite(s->f) || !lbfgs_finite(s->g, s->n)) return LBFGS_NONFINITE;
    return LBFGS_OK;
}

/* d = -H g by the two-loop recursion over the stored pairs. */
static void lbfgs_direction(lbfgs *s)
{
    int n = (int)s->n, m = s->o.m;
    memcpy(s->d, s->g, s->n * sizeof(double));
    cblas_dscal(n, -1.0, s->d, 1);
    if (s->count == 0) return;
    for (int j = 0; j < s->count; j++) {
        int i = (s->head - 1 - j + m) % m;
        double *si = s->S + (size_t)i * s->n, *yi = s->Y + (size_t)i * s->n;
        s->alpha[i] = s->rho[i] * cblas_ddot(n, si, 1, s->d, 1);
        cblas_daxpy(n, -s->alpha[i], yi, 1, s->d, 1);
    }
    int newest = (s->head - 1 + m) % m;
    const double *yn = s->Y + (size_t)newest * s->n;
    double gamma = 1.0 / (s->rho[newest] * cblas_ddot(n, yn, 1, yn, 1));
    cblas_dscal(n, gamma, s->d, 1);
    for (int j = s->count - 1; j >= 0; j--) {
        int i = (s->head - 1 - j + m) % m;
        double *si = s->S + (size_t)i * s->n, *yi = s->Y + (size_t)i * s->n;
        double beta = s->rho[i] * cblas_ddot(n, yi, 1, s->d, 1);
        cblas_daxpy(n, s->alpha[i] - beta, si, 1, s->d, 1);
    }
}

/* Cubic minimiser of the interpolant through (x1, f1, g1), (x2, f2, g2),
** clamped to [lo, hi]; the midpoint when the cubic has no minimum. */
static double lbfgs_cubic(double x1, double f1, double g1, double x2, double f2, double g2,
                          double lo, double hi)
{
    double d1 = g1 + g2 - 3.0 * (f1 - f2) / (x1 - x2);
    double d2sq = d1 * d1 - g1 * g2;
    if (d2sq >= 0.0) {
        double d2 = sqrt(d2sq), mp;
        if (x1 <= x2)
            mp = x2 - (x2 - x1) * ((g2 + d2 - d1) / (g2 - g1 + 2.0 * d2));
        else
            mp = x1 - (x1 - x2) * ((g1 + d2 - d1) / (g1 - g2 + 2.0 * d2));
        if (!(mp == mp)) return 0.5 * (lo + hi);
        return fmin(fmax(mp, lo), hi);
    }
    return 0.5 * (lo + hi);
}

/* One trial point of the line search. */
typedef struct {
    double t, f, gtd;
    double *g;
} lbfgs_pt;

/* Evaluate at x + t d into a pool buffer not used by a or b. */
static int lbfgs_eval(lbfgs *s, const double *x, double t, const double *a, const double *b,
                      lbfgs_fn fn, void *ctx, lbfgs_pt *out)
{
    double *buf = NULL;
    for (int i = 0; i < LBFGS_POOL && !buf; i++)
        if (s->pool[i] != a && s->pool[i] != b) buf = s->pool[i];
    for (size_t i = 0; i < s->n; i++) s->xt[i] = x[i] + t * s->d[i];
    s->evals++;
    out->t = t;
    out->g = buf;
    if (fn(s->xt, &out->f, buf, ctx) != 0) return -1;
    out->gtd = cblas_ddot((int)s->n, buf, 1, s->d, 1);
    /* NaN/Inf: treat as an infinitely bad point so the search backs off. */
    if (!isfinite(out->f) || !isfinite(out->gtd)) {
        out->f = INFINITY;
        out->gtd = INFINITY;
    }
    return 0;
}

/* Strong-Wolfe line search along d from (x, f, g) with initial step t.
** *best gets the accepted point (best->g may be s->g for t = 0). Returns 0
** or -1 when the callback aborted. */
static int lbfgs_line_search(lbfgs *s, const double *x, double t, double gtd, lbfgs_fn fn,
                             void *ctx, lbfgs_pt *best)
{
    double c1 = s->o.c1, c2 = s->o.c2, f = s->f;
    double tol = s->o.tol_change > 0 ? s->o.tol_change : 1e-14;
    double d_norm = fabs(s->d[cblas_idamax((int)s->n, s->d, 1)]);
    lbfgs_pt prev = {0.0, f, gtd, s->g}, cur, br[2];
    int ls = 0, done = 0, have_bracket = 0;
    if (lbfgs_eval(s, x, t, prev.g, NULL, fn, ctx, &cur) != 0) return -1;
    while (ls < s->o.max_ls) {
        if (cur.f > f + c1 * cur.t * gtd || (ls > 1 && cur.f >= prev.f)) {
            br[0] = prev;
            br[1] = cur;
            have_bracket = 1;
            break;
        }
        if (fabs(cur.gtd) <= -c2 * gtd) {
            br[0] = br[1] = cur;
            done = 1;
            break;
        }
        if (cur.gtd >= 0) {
            br[0] = prev;
            br[1] = cur;
            have_bracket = 1;
            break;
        }
        double lo = cur.t + 0.01 * (cur.t - prev.t), hi = cur.t * 10.0;
        double tn = lbfgs_cubic(prev.t, prev.f, prev.gtd, cur.t, cur.f, cur.gtd, lo, hi);
        prev = cur;
        if (lbfgs_eval(s, x, tn, prev.g, NULL, fn, ctx, &cur) != 0) return -1;
        ls++;
    }
    if (!done && !have_bracket) {
        /* Out of evaluations while still extrapolating: bracket [0, t]. */
        br[0] = (lbfgs_pt){0.0, f, gtd, s->g};
        br[1] = cur;
    }
    int low = br[0].f <= br[1].f ? 0 : 1, high = 1 - low, insuf = 0;
    while (!done && ls < s->o.max_ls) {
        if (fabs(br[1].t - br[0].t) * d_norm < tol) break;
        double bmax = fmax(br[0].t, br[1].t), bmin = fmin(br[0].t, br[1].t);
        double tn =
            lbfgs_cubic(br[0].t, br[0].f, br[0].gtd, br[1].t, br[1].f, br[1].gtd, bmin, bmax);
        double eps = 0.1 * (bmax - bmin);
        if (fmin(bmax - tn, tn - bmin) < eps) {
            if (insuf || tn >= bmax || tn <= bmin) {
                tn = fabs(tn - bmax) < fabs(tn - bmin) ? bmax - eps : bmin + eps;
                insuf = 0;
            } else {
                insuf = 1;
            }
        } else {
            insuf = 0;
        }
        if (lbfgs_eval(s, x, tn, br[0].g, br[1].g, fn, ctx, &cur) != 0) return -1;
        ls++;
        if (cur.f > f + c1 * cur.t * gtd || cur.f >= br[low].f) {
            br[high] = cur;
        } else {
            if (fabs(cur.gtd) <= -c2 * gtd)
                done = 1;
            else if (cur.gtd * (br[high].t - br[low].t) >= 0)
                br[high] = br[low];
            br[low] = cur;
        }
        low = br[0].f <= br[1].f ? 0 : 1;
        high = 1 - low;
    }
    *best = br[low];
    return 0;
}

lbfgs_status lbfgs_iterate(lbfgs *s, double *x, lbfgs_fn fn, void *ctx)
{
    int n = (int)s->n, m = s->o.m;
    for (int attempt = 0; attempt < 2; attempt++) {
        lbfgs_direction(s);
        double gtd = cblas_ddot(n, s->g, 1, s->d, 1);
        if (!(gtd < 0.0)) { /* not a descent direction: drop the history */
            if (s->count == 0) return LBFGS_STALLED;
            s->count = s->head = 0;
            continue;
        }
        double t = 1.0;
        if (s->count == 0) { /* no curvature yet: PyTorch's cautious first step */
            /* |g|_1 in index order, not cblas_dasum: OpenBLAS's Haswell dasum
            ** peels up to 3 elements to reach 32-byte alignment, so its
            ** summation order (and last bit) depends on where malloc put g,
            ** and a daemon's heap is laid out differently from run to run. */
            double g1 = 0.0;
            for (size_t i = 0; i < s->n; i++) g1 += fabs(s->g[i]);
            t = fmin(1.0, 1.0 / g1);
        }
        lbfgs_pt best;
        if (lbfgs_line_search(s, x, t, gtd, fn, ctx, &best) != 0) return LBFGS_ABORTED;
        if (!(best.f < s->f)) { /* no decrease: retry once from steepest descent */
            if (s->count == 0) return LBFGS_STALLED;
            s->count = s->head = 0;
            continue;
        }
        /* Accept: s = t d, y = g_new - g, x += t d (the trial's exact arithmetic). */
        double *sk = s->S + (size_t)s->head * s->n, *yk = s->Y + (size_t)s->head * s->n;
        for (size_t i = 0; i < s->n; i++) {
            double xi = x[i] + best.t * s->d[i];
            sk[i] = best.t * s->d[i];
            yk[i] = best.g[i] - s->g[i];
            x[i] = xi;
        }
        double ys = cblas_ddot(n, yk, 1, sk, 1);
        if (ys > 1e-300) { /* curvature condition: keep the pair */
            s->rho[s->head] = 1.0 / ys;
            s->head = (s->head + 1) % m;
            if (s->count < m) s->count++;
        }
        double df = s->f - best.f;
        double step = fabs(best.t) * fabs(s->d[cblas_idamax(n, s->d, 1)]);
        memcpy(s->g, best.g, s->n * sizeof(double));
        s->f = best.f;
        s->iter++;
        s->last_t = best.t;
        double gmax = fabs(s->g[cblas_idamax(n, s->g, 1)]);
        if (gmax <= s->o.tol_grad ||
            (s->o.tol_change > 0 && (step <= s->o.tol_change || df < s->o.tol_change)))
            return LBFGS_CONVERGED;
        return LBFGS_OK;
    }
    return LBFGS_STALLED;
}

void lbfgs_save(const lbfgs *s, bytebuf *b)
{
    bytebuf_u64(b, (uint64_t)s->n);
    bytebuf_u32(b, (uint32_t)s->o.m);
    bytebuf_u32(b, (uint32_t)s->count);
    bytebuf_i64(b, s->iter);
    bytebuf_i64(b, s->evals);
    bytebuf_f64(b, s->last_t);
    bytebuf_f64(b, s->f);
    bytebuf_f64s(b, s->g, s->n);
    /* Pairs oldest first, so that load can store them from slot 0. */
    for (int j = s->count - 1; j >= 0; j--) {
        int i = (s->head - 1 - j + s->o.m) % s->o.m;
        bytebuf_f64(b, s->rho[i]);
        bytebuf_f64s(b, s->S + (size_t)i * s->n, s->n);
        bytebuf_f64s(b, s->Y + (size_t)i * s->n, s->n);
    }
}

int lbfgs_load(lbfgs *s, bytebuf_reader *r)
{
    uint64_t n = bytebuf_get_u64(r);
    uint32_t m = bytebuf_get_u32(r), count = bytebuf_get_u32(r);
    if (r->overrun || n != s->n || m != (uint32_t)s->o.m || count > m) return -1;
    s->iter = bytebuf_get_i64(r);
    s->evals = bytebuf_get_i64(r);
    s->last_t = bytebuf_get_f64(r);
    s->f = bytebuf_get_f64(r);
    if (bytebuf_get_f64s(r, s->g, s->n) != 0) return -1;
    for (uint32_t i = 0; i < count; i++) {
        s->rho[i] = bytebuf_get_f64(r);
        if (bytebuf_get_f64s(r, s->S + (size_t)i * s->n, s->n) != 0 ||
            bytebuf_get_f64s(r, s->Y + (size_t)i * s->n, s->n) != 0)
            return -1;
    }
    s->count = (int)count;
    s->head = (int)(count % m);
    return r->overrun ? -1 : 0;
}
