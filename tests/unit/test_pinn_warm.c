/*
** test_pinn_warm.c: warm starts (pinn_train_from): the run starts from the
** given model's weights, is the same model for any thread count, resumes
** bit for bit from any of its checkpoints, and refuses a model of another
** architecture naming the mismatch.
*/
#include <stdlib.h>
#include <string.h>

#include "model_io.h"
#include "pinn.h"
#include "sim.h"
#include "unit.h"

/* A 2 s reference from y0 = (0.1, theta0, 0, 0), 41 samples, in *r / *d. */
static int warm_ref(double theta0, sim_result *r, pinn_data *d)
{
    sim_spec s;
    sim_spec_default(&s);
    s.t1 = 2.0;
    s.n_points = 41;
    s.y0[0] = 0.1;
    s.y0[1] = theta0;
    if (sim_run(&s, r) != 0 || r->status != ODE_SUCCESS) return -1;
    *d = (pinn_data){.params = s.params, .t0 = s.t0, .t1 = s.t1, .n = r->n, .t = r->t, .y = r->y};
    memcpy(d->y0, s.y0, sizeof s.y0);
    sim_spec_free(&s);
    return 0;
}

static void warm_config(pinn_config *c)
{
    CHECK(pinn_config_preset("accurate", c) == 0);
    c->hidden_layers = 2;
    c->width = 6;
    c->time_features = 1;
    c->pretrain_epochs = 5;
    c->physics_epochs = 5;
    c->lbfgs_iterations = 4;
    c->n_collocation = 12;
    c->windows = 3;
    c->lbfgs_history = 4;
    c->seed = 7;
}

/* Run every task in order: the thread-count path without threads. */
static void warm_serial(void *ctx, int n, pinn_task_fn task, void *arg)
{
    (void)ctx;
    for (int i = n - 1; i >= 0; i--) task(arg, i); /* any order must do */
}

typedef struct {
    unsigned char *buf[32];
    size_t len[32];
    int n;
} warm_ckpts;

static int warm_ckpt(const unsigned char *state, size_t len, const pinn_progress *p, void *ctx)
{
    warm_ckpts *k = ctx;
    (void)p;
    if (k->n >= 32 || !(k->buf[k->n] = malloc(len))) return 0;
    memcpy(k->buf[k->n], state, len);
    k->len[k->n++] = len;
    return 0;
}

/* The model file of a warm run (NULL on failure; free it). */
static unsigned char *warm_bytes(const pinn_data *d, const pinn_config *c, const pinn_hooks *hk,
                                 const pinn_model *init, const unsigned char *resume, size_t rlen,
                                 size_t *len)
{
    pinn_model *m = NULL;
    unsigned char *buf = NULL;
    char err[160];
    if (pinn_train_from(d, c, hk, init, resume, rlen, &m, NULL, err, sizeof err) != PINN_OK)
        return NULL;
    if (model_save(m, &buf, len) != MODEL_OK) buf = NULL;
    pinn_model_free(m);
    return buf;
}

TEST(pinn_warm_start_threads_resume_and_mismatch)
{
    sim_result ra, rb;
    pinn_data da, db;
    pinn_config c;
    pinn_model *base = NULL;
    char err[160];
    CHECK(warm_ref(0.3, &ra, &da) == 0 && warm_ref(0.33, &rb, &db) == 0);
    warm_config(&c);
    CHECK(pinn_train(&da, &c, NULL, NULL, 0, &base, NULL, err, sizeof err) == PINN_OK);
    /* zero epochs: the weights are the base's, window by window */
    pinn_config z = c;
    z.pretrain_epochs = z.physics_epochs = z.lbfgs_iterations = 0;
    pinn_model *copy = NULL;
    CHECK(pinn_train_from(&db, &z, NULL, base, NULL, 0, &copy, NULL, err, sizeof err) == PINN_OK);
    int same_weights = copy && copy->n_windows == base->n_windows;
    for (int w = 0; same_weights && w < base->n_windows; w++)
        same_weights = !memcmp(copy->windows[w].net.params, base->windows[w].net.params,
                               base->windows[w].net.n_params * sizeof(double));
    pinn_model_free(copy);
    CHECK(same_weights);
    /* one thread, three side by side, and resumes from every checkpoint */
    size_t l1, l3;
    warm_ckpts k = {0};
    pinn_config c1 = c, c3 = c;
    c1.checkpoint_every = 3;
    c3.threads = 3;
    pinn_hooks h1 = {.checkpoint = warm_ckpt, .checkpoint_ctx = &k};
    pinn_hooks h3 = {.parallel = warm_serial};
    unsigned char *a = warm_bytes(&db, &c1, &h1, base, NULL, 0, &l1);
    unsigned char *b = warm_bytes(&db, &c3, &h3, base, NULL, 0, &l3);
    CHECK(a && b && l1 == l3 && !memcmp(a, b, l1));
    int bad = -1;
    for (int i = 0; i < k.n; i++) {
        size_t lr;
        unsigned char *r = warm_bytes(&db, &c3, &h3, base, k.buf[i], k.len[i], &lr);
        if (!r || lr != l1 || memcmp(r, a, l1)) bad = i;
        free(r);
        free(k.buf[i]);
    }
    CHECK_MSG(bad < 0 && k.n >= 3, "resume from checkpoint %d of %d differs", bad, k.n);
    /* a cold start on the same case is another model */
    size_t lc;
    unsigned char *cold = warm_bytes(&db, &c1, NULL, NULL, NULL, 0, &lc);
    CHECK(cold && (lc != l1 || memcmp(cold, a, l1)));
    free(cold);
    free(a);
    free(b);
    /* another architecture is refused, naming the mismatch */
    pinn_config wide = c;
    wide.width = 8;
    pinn_model *m = NULL;
    CHECK(pinn_train_from(&db, &wide, NULL, base, NULL, 0, &m, NULL, err, sizeof err) ==
          PINN_EINVAL);
    CHECK_MSG(m == NULL && strstr(err, "width 6 is not 8") != NULL, "err: %s", err);
    pinn_model_free(base);
    sim_result_free(&ra);
    sim_result_free(&rb);
}
