/*
** test_ode_tableau.c: every Butcher tableau of core/rk_tableau.c against the
** theory, independently of any integration: the nodes are the row sums of
** the matrix, the propagated weights satisfy the order conditions of every
** rooted tree up to the method's order (and fail some at order + 1), the
** embedded weights b - e those up to the error estimator's order, and the
** continuous extensions reproduce b at theta = 1 and satisfy the order
** conditions of their own degree at interior theta.
**
** The conditions are built from the trees themselves: a tree is a root with
** a multiset of subtrees, enumerated by order (1, 1, 2, 4, 9, 20, 48, 115,
** 286 trees of orders 1..9), each carrying its stage vector
** v_i(t) = prod over subtrees u of (A v(u))_i and its density gamma(t); the
** condition for weights b is sum_i b_i v_i(t) = 1 / gamma(t) (Hairer,
** Norsett & Wanner, Solving ODEs I, II.2). The same recursion with |A| and
** |b| bounds the rounding in each sum, so a tolerance of a few ulp of that
** bound accepts the double-rounded published values and nothing coarser (a
** coefficient wrong in its 12th digit fails).
*/
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rk_tableau.h"
#include "unit.h"

#define S_MAX     RK_MAX_STAGES
#define TREES_MAX 486 /* rooted trees of orders 1..9 */

typedef struct tree {
    int order;
    double gamma;
    double v[S_MAX], va[S_MAX]; /* stage vector and its bound with |A| */
    double w[S_MAX], wa[S_MAX]; /* A v and |A| va: what a parent multiplies in */
} tree;

typedef struct forest {
    const double *A; /* S x S_MAX row-major, strictly lower triangular */
    int S;
    tree *t;
    int count;
} forest;

static void forest_add(forest *F, int order, double gamma, const double *v, const double *va)
{
    if (F->count >= TREES_MAX) return;
    tree *t = &F->t[F->count++];
    t->order = order;
    t->gamma = gamma;
    memcpy(t->v, v, sizeof t->v);
    memcpy(t->va, va, sizeof t->va);
    for (int i = 0; i < F->S; i++) {
        double acc = 0.0, acca = 0.0;
        for (int j = 0; j < i; j++) {
            acc += F->A[i * S_MAX + j] * v[j];
            acca += fabs(F->A[i * S_MAX + j]) * va[j];
        }
        t->w[i] = acc;
        t->wa[i] = acca;
    }
}

/* Trees of order n: a root over subtrees of total order `left`, chosen with
** non-increasing index (each multiset once) among the trees of lower order. */
static void forest_grow(forest *F, int n, int left, int max_idx, const double *v, const double *va,
                        double gprod)
{
    if (left == 0) {
        forest_add(F, n, n * gprod, v, va);
        return;
    }
    for (int j = max_idx; j >= 0; j--) {
        const tree *u = &F->t[j];
        if (u->order > left) continue;
        double v2[S_MAX], va2[S_MAX];
        for (int i = 0; i < S_MAX; i++) {
            v2[i] = v[i] * u->w[i];
            va2[i] = va[i] * u->wa[i];
        }
        forest_grow(F, n, left - u->order, j, v2, va2, gprod * u->gamma);
    }
}

static void forest_build(forest *F, int max_order)
{
    double one[S_MAX];
    for (int i = 0; i < S_MAX; i++) one[i] = 1.0;
    F->count = 0;
    for (int n = 1; n <= max_order; n++) forest_grow(F, n, n - 1, F->count - 1, one, one, 1.0);
}

/* The extended matrix: rows 0..s-1 from the tableau, row s = b (the stage
** f(t + h, y_new) every method evaluates), then the extra stages. */
static int tableau_matrix(const rk_tableau *tb, double *A)
{
    int s = tb->stages, S = s + 1 + tb->extra;
    memset(A, 0, sizeof(double) * S_MAX * S_MAX);
    for (int i = 0; i < S; i++)
        for (int j = 0; j < i; j++)
            A[i * S_MAX + j] = i == s ? (j < s ? tb->b[j] : 0.0) : tb->a[i * S_MAX + j];
    return S;
}

/* max over trees of order <= p of |sum b_i v_i - target| / bound, where the
** bound is sum ba_i va_i + target (a few ulp of it is rounding; ba bounds
** |b_i| term by term). theta scales the target (theta^order / gamma, for
** interpolants). */
static double worst_condition(const forest *F, const double *b, const double *ba, int p,
                              double theta, double *worst_abs)
{
    double worst = 0.0;
    *worst_abs = 0.0;
    for (int k = 0; k < F->count; k++) {
        const tree *t = &F->t[k];
        if (t->order > p) continue;
        double sum = 0.0, bound = 0.0;
        for (int i = 0; i < F->S; i++) {
            sum += b[i] * t->v[i];
            bound += ba[i] * t->va[i];
        }
        double target = pow(theta, t->order) / t->gamma;
        double r = fabs(sum - target);
        worst = fmax(worst, r / (bound + target));
        *worst_abs = fmax(*worst_abs, r);
    }
    return worst;
}

static const rk_tableau *const all_tableaux[] = {&rk_dopri5, &rk_rkf45, &rk_dop853, &rk_tsit5,
                                                 &rk_vern7,  &rk_vern8, &rk_vern9};
#define N_TABLEAUX 7
#define ULP_SLACK  (64.0 * DBL_EPSILON) /* relative to the |A|, |b| bound */

TEST(ode_tableau_tree_count)
{
    static double A[S_MAX * S_MAX];
    static tree trees[TREES_MAX];
    static const int per_order[10] = {0, 1, 1, 2, 4, 9, 20, 48, 115, 286};
    forest F = {A, 1, trees, 0};
    forest_build(&F, 9);
    CHECK(F.count == TREES_MAX);
    int seen[10] = {0};
    for (int k = 0; k < F.count; k++) seen[trees[k].order]++;
    for (int n = 1; n <= 9; n++)
        CHECK_MSG(seen[n] == per_order[n], "order %d: %d trees", n, seen[n]);
}

TEST(ode_tableau_row_sums)
{
    for (int m = 0; m < N_TABLEAUX; m++) {
        const rk_tableau *tb = all_tableaux[m];
        static double A[S_MAX * S_MAX];
        int S = tableau_matrix(tb, A);
        double worst = 0.0;
        for (int i = 0; i < S; i++) {
            long double sum = 0.0L;
            double mag = 0.0;
            for (int j = 0; j < i; j++) {
                sum += A[i * S_MAX + j];
                mag += fabs(A[i * S_MAX + j]);
            }
            double d = fabs((double)(sum - (long double)tb->c[i]));
            /* 1e-15, or the rounding of the published values when the row
            ** holds large coefficients (vern7's row 9 sums |a| = 414). */
            CHECK_MSG(d <= fmax(1e-15, 2.0 * DBL_EPSILON * mag), "%s row %d: sum - c = %.3g",
                      tb->name, i, d);
            worst = fmax(worst, d);
        }
        CHECK(tb->c[0] == 0.0 && tb->c[tb->stages] == 1.0);
        printf("    %s: %d rows, max |sum_j a_ij - c_i| = %.2g\n", tb->name, S, worst);
    }
}

TEST(ode_tableau_order_conditions)
{
    static double A[S_MAX * S_MAX];
    static tree trees[TREES_MAX];
    for (int m = 0; m < N_TABLEAUX; m++) {
        const rk_tableau *tb = all_tableaux[m];
        int s = tb->stages, p = tb->order;
        forest F = {A, tableau_matrix(tb, A), trees, 0};
        forest_build(&F, p + 1 <= 9 ? p + 1 : 9);
        double b[S_MAX] = {0}, bh[S_MAX] = {0}, ba[S_MAX] = {0}, bha[S_MAX] = {0}, abs_err;
        for (int i = 0; i < s; i++) b[i] = tb->b[i];
        for (int i = 0; i <= s; i++) {
            bh[i] = b[i] - tb->e[i];
            ba[i] = fabs(b[i]);
            bha[i] = fabs(bh[i]);
        }
        double r = worst_condition(&F, b, ba, p, 1.0, &abs_err);
        printf("    %s: order %d conditions (%d trees) hold to %.2g ulp of their bound (%.2g)",
               tb->name, p, F.count, r / DBL_EPSILON, abs_err);
        CHECK_MSG(r <= ULP_SLACK, "%s: order %d conditions off by %.3g", tb->name, p, r);
        if (p + 1 <= 9) { /* and the order is not higher */
            worst_condition(&F, b, ba, p + 1, 1.0, &abs_err);
            printf("; order %d fails by %.2g", p + 1, abs_err);
            /* vern8's fail by 4.2e-7 (its small principal error: the
            ** "efficient" of its name), rounding stays below 1e-12 */
            CHECK_MSG(abs_err > 1e-7, "%s: order %d conditions hold too", tb->name, p + 1);
        }
        /* dop853's e is the 5th-order estimate's weights, whose embedded
        ** formula is of order 5, not error_order (7: the blended estimator). */
        int ph = tb->e3 ? 5 : tb->error_order;
        double rh = worst_condition(&F, bh, bha, ph, 1.0, &abs_err);
        printf("; embedded order %d to %.2g ulp\n", ph, rh / DBL_EPSILON);
        CHECK_MSG(rh <= ULP_SLACK, "%s: embedded order %d conditions off by %.3g", tb->name, ph,
                  rh);
    }
}

/* b_i(theta) = sum_q p[i][q] theta^(q+1) for the tableaux whose dense output
** is a polynomial in theta (dopri5, tsit5, vern7, vern8, vern9), and in bta the
** same sum of |p[i][q]| theta^(q+1). */
static void dense_weights(const rk_tableau *tb, int S, double theta, double *bt, double *bta)
{
    int deg = tb->dense_degree;
    for (int i = 0; i < S; i++) {
        double acc = 0.0, acca = 0.0;
        for (int q = deg - 1; q >= 0; q--) {
            acc = (acc + tb->p[i * deg + q]) * theta;
            acca = (acca + fabs(tb->p[i * deg + q])) * theta;
        }
        bt[i] = acc;
        bta[i] = acca;
    }
}

TEST(ode_tableau_dense_output)
{
    /* order: conditions that hold to rounding. Verner's 7(6) interpolant as
    ** published (40 digits; DifferentialEquations.jl and QuTiP carry the same
    ** values) holds those of order 6 to rounding and those of order 7 to
    ** 2.8e-7 (measured, theta = 0.1..0.9; zero at theta = 1): its local
    ** error is h^7 * 3e-7 * f-derivatives beside the h^8 term, order 7 in
    ** practice (test_ode.c measures it on the pendulum). near: that bound. */
    static const struct {
        const rk_tableau *tb;
        int order;
        double near;
    } cases[] = {{&rk_dopri5, 4, 0.0},
                 {&rk_tsit5, 4, 0.0},
                 {&rk_vern7, 6, 5e-7},
                 {&rk_vern8, 8, 0.0},
                 {&rk_vern9, 9, 0.0}};
    static double A[S_MAX * S_MAX];
    static tree trees[TREES_MAX];
    for (size_t m = 0; m < sizeof cases / sizeof cases[0]; m++) {
        const rk_tableau *tb = cases[m].tb;
        int S = tableau_matrix(tb, A), q = cases[m].order;
        forest F = {A, S, trees, 0};
        forest_build(&F, q < 9 ? q + 1 : 9); /* vern9's order 10 would need 719 more trees */
        double bt[S_MAX], bta[S_MAX], end = 0.0, abs_err;
        /* theta = 1 gives the step's own weights (0 for FSAL and extras) */
        dense_weights(tb, S, 1.0, bt, bta);
        for (int i = 0; i < S; i++) {
            double want = i < tb->stages ? tb->b[i] : 0.0, mag = 0.0;
            for (int k = 0; k < tb->dense_degree; k++) mag += fabs(tb->p[i * tb->dense_degree + k]);
            end = fmax(end, fabs(bt[i] - want));
            CHECK_MSG(fabs(bt[i] - want) <= fmax(1e-15, 4.0 * DBL_EPSILON * mag),
                      "%s: b_%d(1) = %.17g, b_%d = %.17g", tb->name, i, bt[i], i, want);
        }
        double worst = 0.0, near = 0.0;
        for (int k = 1; k <= 9; k++) {
            double theta = k / 10.0;
            dense_weights(tb, S, theta, bt, bta);
            worst = fmax(worst, worst_condition(&F, bt, bta, q, theta, &abs_err));
            if (q < 9) { /* one order more: not to rounding (near: within that) */
                worst_condition(&F, bt, bta, q + 1, theta, &abs_err);
                if (cases[m].near > 0.0)
                    CHECK_MSG(abs_err <= cases[m].near, "%s: dense order %d off by %.3g", tb->name,
                              q + 1, abs_err);
                else
                    CHECK_MSG(abs_err > 1e-8, "%s: dense order %d holds too", tb->name, q + 1);
                near = fmax(near, abs_err);
            }
        }
        printf("    %s dense: b(1) = b to %.2g; order %d conditions at theta = 0.1..0.9 to "
               "%.2g ulp; order %d: %.2g\n",
               tb->name, end, q, worst / DBL_EPSILON, q + 1, q < 9 ? near : NAN);
        CHECK_MSG(worst <= ULP_SLACK, "%s: dense order %d off by %.3g", tb->name, q, worst);
    }
}
