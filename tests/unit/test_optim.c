/*
** test_optim.c: AdamW against hand-computed PyTorch steps, L-BFGS on
** Rosenbrock and a quadratic, L-BFGS state save/load, bytebuf round trips.
*/
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "adamw.h"
#include "bytebuf.h"
#include "lbfgs.h"
#include "unit.h"

TEST(adamw_matches_hand_computed_steps)
{
    /* Two steps by hand with lr 0.1, betas (0.9, 0.999), eps 1e-8, wd 0.01:
    ** step 1: p = 1 * (1 - 0.001) = 0.999; m = 0.1 g; v = 0.001 g^2;
    **   mhat/sqrt(vhat) = sign(g) => p = 0.999 - 0.1 * g/(|g| + 1e-8) */
    adamw a;
    adamw_params p;
    adamw_params_default(&p);
    CHECK(p.lr == 1e-3 && p.beta1 == 0.9 && p.beta2 == 0.999 && p.eps == 1e-8 &&
          p.weight_decay == 0.01);
    p.lr = 0.1;
    CHECK(adamw_init(&a, 2) == 0);
    double x[2] = {1.0, -2.0}, g[2] = {0.5, -4.0};
    adamw_step(&a, &p, x, g);
    CHECK_NEAR(x[0], 0.999 - 0.1 * 0.5 / (0.5 + 1e-8), 1e-15);
    CHECK_NEAR(x[1], -2.0 * 0.999 + 0.1 * 4.0 / (4.0 + 1e-8), 1e-15);
    /* step 2 with g = (0.25, 1.0):
    ** m = 0.9 m1 + 0.1 g, v = 0.999 v1 + 0.001 g^2, bc1 = 0.19, bc2 = 1 - 0.999^2 */
    double g2[2] = {0.25, 1.0}, x1[2] = {x[0], x[1]};
    adamw_step(&a, &p, x, g2);
    for (int i = 0; i < 2; i++) {
        double m = 0.9 * (0.1 * g[i]) + 0.1 * g2[i];
        double v = 0.999 * (0.001 * g[i] * g[i]) + 0.001 * g2[i] * g2[i];
        double want = x1[i] * (1 - 0.1 * 0.01) -
                      (0.1 / (1 - 0.9 * 0.9)) * m / (sqrt(v) / sqrt(1 - 0.999 * 0.999) + 1e-8);
        CHECK_NEAR(x[i], want, 1e-14);
    }
    CHECK(a.step == 2);
    adamw_reset(&a);
    CHECK(a.step == 0 && a.m[0] == 0.0 && a.v[1] == 0.0);
    adamw_free(&a);
}

static int rosenbrock(const double *x, double *f, double *g, void *ctx)
{
    int *calls = ctx;
    (*calls)++;
    double a = 1.0 - x[0], b = x[1] - x[0] * x[0];
    *f = a * a + 100.0 * b * b;
    g[0] = -2.0 * a - 400.0 * x[0] * b;
    g[1] = 200.0 * b;
    return 0;
}

TEST(lbfgs_minimises_rosenbrock)
{
    lbfgs_options o;
    lbfgs_options_default(&o);
    o.m = 10;
    lbfgs *s = lbfgs_new(2, &o);
    CHECK(s != NULL);
    double x[2] = {-1.2, 1.0};
    int calls = 0;
    CHECK(lbfgs_begin(s, x, rosenbrock, &calls) == LBFGS_OK);
    lbfgs_status st = LBFGS_OK;
    for (int it = 0; it < 200 && st == LBFGS_OK; it++) st = lbfgs_iterate(s, x, rosenbrock, &calls);
    CHECK_MSG(fabs(x[0] - 1.0) < 1e-8 && fabs(x[1] - 1.0) < 1e-8, "x = (%g, %g) f = %g, status %d",
              x[0], x[1], lbfgs_f(s), st);
    CHECK(lbfgs_f(s) < 1e-16);
    CHECK(lbfgs_iterations(s) < 100);
    CHECK(lbfgs_evaluations(s) == calls);
    lbfgs_free(s);
}

/* f = 0.5 sum c_i (x_i - 1)^2 with widely spread curvatures. */
static int quad(const double *x, double *f, double *g, void *ctx)
{
    (void)ctx;
    *f = 0.0;
    for (int i = 0; i < 20; i++) {
        double c = pow(10.0, i / 5.0), d = x[i] - 1.0;
        *f += 0.5 * c * d * d;
        g[i] = c * d;
    }
    return 0;
}

TEST(lbfgs_save_load_continues_identically)
{
    lbfgs_options o;
    lbfgs_options_default(&o);
    o.m = 20;
    lbfgs *a = lbfgs_new(20, &o), *b = lbfgs_new(20, &o);
    CHECK(a && b);
    double xa[20], xb[20];
    for (int i = 0; i < 20; i++) xa[i] = 0.1 * i - 1.0;
    CHECK(lbfgs_begin(a, xa, quad, NULL) == LBFGS_OK);
    for (int i = 0; i < 8; i++) CHECK(lbfgs_iterate(a, xa, quad, NULL) == LBFGS_OK);
    bytebuf buf;
    bytebuf_init(&buf);
    lbfgs_save(a, &buf);
    CHECK(!buf.oom);
    bytebuf_reader r;
    bytebuf_reader_init(&r, buf.p, buf.len);
    CHECK(lbfgs_load(b, &r) == 0 && bytebuf_remaining(&r) == 0);
    memcpy(xb, xa, sizeof xa);
    for (int i = 0; i < 60; i++) {
        lbfgs_status sa = lbfgs_iterate(a, xa, quad, NULL);
        lbfgs_status sb = lbfgs_iterate(b, xb, quad, NULL);
        CHECK(sa == sb);
        if (sa != LBFGS_OK) break;
    }
    CHECK(memcmp(xa, xb, sizeof xa) == 0);
    CHECK_MSG(lbfgs_f(a) < 1.0, "f = %g after %ld iterations", lbfgs_f(a), lbfgs_iterations(a));
    /* truncated state is refused */
    bytebuf_reader_init(&r, buf.p, buf.len - 1);
    CHECK(lbfgs_load(b, &r) == -1);
    bytebuf_free(&buf);
    lbfgs_free(a);
    lbfgs_free(b);
}

TEST(bytebuf_round_trip_and_overrun)
{
    bytebuf b;
    bytebuf_init(&b);
    bytebuf_u32(&b, 0xdeadbeefu);
    bytebuf_u64(&b, 0x0123456789abcdefull);
    bytebuf_i64(&b, -5);
    double v[3] = {1.5, -0.0, 1e300};
    bytebuf_f64s(&b, v, 3);
    CHECK(b.len == 4 + 8 + 8 + 24 && b.p[0] == 0xef && b.p[4] == 0xef);
    bytebuf_reader r;
    bytebuf_reader_init(&r, b.p, b.len);
    CHECK(bytebuf_get_u32(&r) == 0xdeadbeefu);
    CHECK(bytebuf_get_u64(&r) == 0x0123456789abcdefull);
    CHECK(bytebuf_get_i64(&r) == -5);
    double w[3];
    CHECK(bytebuf_get_f64s(&r, w, 3) == 0 && memcmp(v, w, sizeof v) == 0);
    CHECK(!r.overrun && bytebuf_get_u32(&r) == 0 && r.overrun);
    size_t len;
    unsigned char *p = bytebuf_take(&b, &len);
    CHECK(p && len == 44 && b.p == NULL);
    free(p);
}
