/*
** pinn_config.c: the inputs of a training run: the hyper-parameters (the
** "paper" and "accurate" presets, validation), the reference data
** (validation), and the hashes that tie a checkpoint to both.
**
** Tuned for stability rather than speed (all of it runs once per run):
** a validation message names the spec field it is about, and the hashes
** list the fields they cover one by one in a fixed order, so that adding a
** config field never changes the hash of existing checkpoints by accident.
*/
#include "pinn_config.h"

#include <assert.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "bytebuf.h"
#include "mlp.h"
#include "msg.h"

#define D PENDULUM_DIM

/* Name of phase p; "?" for a value outside the enum. */
const char *pinn_phase_name(pinn_phase p)
{
    switch (p) {
    case PINN_PRETRAIN: return "pretrain";
    case PINN_PHYSICS: return "physics";
    case PINN_LBFGS: return "lbfgs";
    default: return "?";
    }
}

/* Name of status s; "?" for a value outside the enum. */
const char *pinn_status_name(pinn_status s)
{
    static const char *const names[] = {"ok",        "cancelled", "invalid",
                                        "no_memory", "diverged",  "bad_resume"};
    return (unsigned)s < sizeof names / sizeof *names ? names[s] : "?";
}

const char *const pinn_preset_names[] = {"paper", "accurate", NULL};

/* The "paper" preset (static storage: padding and unnamed fields are 0). */
static const pinn_config pinn_config_paper = {
    .hidden_layers = 4,
    .width = 256,
    .time_features = 0,
    .pretrain_epochs = 5000,
    .physics_epochs = 5000,
    .lbfgs_iterations = 0,
    .lr = 1e-3,
    .physics_lr = 1e-4,
    .lr_decay = 1.0,
    .weight_decay = 0.01,
    .beta1 = 0.9,
    .beta2 = 0.999,
    .adam_eps = 1e-8,
    .lambda_data = 1.0,
    .lambda_physics = 1.0,
    .lambda_ic = 1.0,
    .n_collocation = 2000,
    .hard_ic = 0,
    .windows = 1,
    .residual_scaling = 0,
    .grad_balance = 0,
    .lbfgs_history = 100,
    .seed = 0,
    .threads = 2,
    .progress_every = 100,
    .checkpoint_every = 0,
};

/* The "paper" preset: every field of *c set (no field left from before). */
void pinn_config_default(pinn_config *c) { memcpy(c, &pinn_config_paper, sizeof *c); }

/* "accurate": ten time windows (one second each on the standard span),
** each a 4 x 64 network with sin/cos features at the normal-mode
** frequencies and their first harmonics, a hard IC at the window's RK
** state, residuals scaled per component, data weighted 10x; short AdamW
** phases (500 + 500 epochs, lr 1e-3 decaying to 1e-4), then L-BFGS (3000
** iterations, history 100) on data + physics in double precision. The
** history size matters: m = 30 or 50 converges to ~100x larger losses in
** the same iterations (README, ablation). */
static void pinn_config_accurate(pinn_config *c)
{
    pinn_config_default(c);
    c->hidden_layers = 4;
    c->width = 64;
    c->time_features = 2;
    c->pretrain_epochs = 500;
    c->physics_epochs = 500;
    c->lbfgs_iterations = 3000;
    c->lr = 1e-3;
    c->physics_lr = 1e-3;
    c->lr_decay = 0.1;
    c->weight_decay = 0.0;
    c->lambda_data = 10.0;
    c->n_collocation = 200;
    c->hard_ic = 1;
    c->windows = 10;
    c->residual_scaling = 1;
    c->lbfgs_history = 100;
    c->threads = 0; /* windows side by side, as many as the caller has cores for (4 x 64
                       GEMMs gain nothing from a second BLAS thread) */
}

/* The preset called name into *cfg: 0, or -1 (cfg untouched) for another name. */
int pinn_config_preset(const char *name, pinn_config *cfg)
{
    if (!name) return -1;
    if (strcmp(name, "paper") == 0) {
        pinn_config_default(cfg);
        return 0;
    }
    if (strcmp(name, "accurate") == 0) {
        pinn_config_accurate(cfg);
        return 0;
    }
    return -1;
}

/* ---- the field table ---- */

#define PINN_INF HUGE_VAL
#define PINN_F(sec, field, kind, lo, hi, lo_open, hi_open, what)                                   \
    {                                                                                              \
        sec, #field, kind, offsetof(pinn_config, field), lo, hi, lo_open, hi_open, what            \
    }
#define PINN_COUNT(sec, field, kind, lo, hi, what) PINN_F(sec, field, kind, lo, hi, 0, 0, what)
#define PINN_FLAG(field, what)                     PINN_F("training", field, PINN_FIELD_BOOL, 0, 1, 0, 0, what)
#define PINN_REAL(field, lo, hi, lo_open, hi_open, what)                                           \
    PINN_F("training", field, PINN_FIELD_REAL, lo, hi, lo_open, hi_open, what)

/* The service-safe limits: what a client of the daemon may ask for. The
** memory a whole config needs is bounded separately (server/spec.c). */
static const pinn_config_field pinn_config_table[] = {
    PINN_COUNT("network", hidden_layers, PINN_FIELD_INT, 1, MLP_MAX_LAYERS - 1, "hidden layers"),
    PINN_COUNT("network", width, PINN_FIELD_INT, 1, 4096, "units per hidden layer"),
    PINN_COUNT("network", time_features, PINN_FIELD_INT, 0, PINN_MAX_FREQ / 2.0,
               "sin/cos harmonics of each normal mode as inputs (0: time only)"),
    PINN_COUNT("training", pretrain_epochs, PINN_FIELD_LONG, 0, PINN_MAX_EPOCHS,
               "AdamW epochs on the data loss"),
    PINN_COUNT("training", physics_epochs, PINN_FIELD_LONG, 0, PINN_MAX_EPOCHS,
               "AdamW epochs on the total loss"),
    PINN_COUNT("training", lbfgs_iterations, PINN_FIELD_LONG, 0, PINN_MAX_EPOCHS,
               "L-BFGS iterations on the total loss"),
    PINN_REAL(lr, 0, PINN_INF, 1, 0, "AdamW learning rate of the pretrain phase"),
    PINN_REAL(physics_lr, 0, PINN_INF, 1, 0, "AdamW learning rate of the physics phase"),
    PINN_REAL(lr_decay, 0, 1, 1, 0, "final / initial learning rate of each AdamW phase"),
    PINN_REAL(weight_decay, 0, PINN_INF, 0, 0, "AdamW decoupled weight decay"),
    PINN_REAL(beta1, 0, 1, 0, 1, "AdamW first-moment decay"),
    PINN_REAL(beta2, 0, 1, 0, 1, "AdamW second-moment decay"),
    PINN_REAL(adam_eps, 0, PINN_INF, 1, 0, "AdamW epsilon"),
    PINN_REAL(lambda_data, 0, PINN_INF, 0, 0, "weight of the data loss"),
    PINN_REAL(lambda_physics, 0, PINN_INF, 0, 0, "weight of the physics loss"),
    PINN_REAL(lambda_ic, 0, PINN_INF, 0, 0, "weight of the initial-condition loss"),
    PINN_COUNT("training", n_collocation, PINN_FIELD_INT, 1, 1000000,
               "collocation points per window"),
    PINN_FLAG(hard_ic, "output transform that satisfies the initial condition exactly"),
    PINN_COUNT("training", windows, PINN_FIELD_INT, 1, PINN_MAX_WINDOWS,
               "time windows, one network each"),
    PINN_FLAG(residual_scaling, "scale the physics residual by the RMS of f per component"),
    PINN_FLAG(grad_balance, "balance the physics gradient against the data gradient"),
    PINN_COUNT("training", lbfgs_history, PINN_FIELD_INT, 1, 1000, "L-BFGS memory"),
    PINN_COUNT("training", seed, PINN_FIELD_U64, 0, 9007199254740991.0,
               "initialisation and collocation sampling"),
    PINN_COUNT("training", threads, PINN_FIELD_INT, 0, PINN_MAX_THREADS,
               "windows trained side by side (0: as many as there are cores)"),
    PINN_COUNT("training", progress_every, PINN_FIELD_LONG, 0, PINN_MAX_EPOCHS,
               "progress every N epochs (0: at phase ends only)"),
    PINN_COUNT("training", checkpoint_every, PINN_FIELD_LONG, 0, PINN_MAX_EPOCHS,
               "checkpoint every N epochs (0: never)"),
};
#undef PINN_REAL
#undef PINN_FLAG
#undef PINN_COUNT
#undef PINN_F

#define PINN_N_FIELDS (sizeof pinn_config_table / sizeof pinn_config_table[0])

const pinn_config_field *pinn_config_fields(size_t *n)
{
    *n = PINN_N_FIELDS;
    return pinn_config_table;
}

const pinn_config_field *pinn_config_field_find(const char *section, const char *name)
{
    for (size_t i = 0; i < PINN_N_FIELDS; i++) {
        const pinn_config_field *f = &pinn_config_table[i];
        if ((!section || !strcmp(f->section, section)) && !strcmp(f->name, name)) return f;
    }
    return NULL;
}

double pinn_config_field_get(const pinn_config *c, const pinn_config_field *f)
{
    return pinn_field_get_at(c, f);
}

void pinn_config_field_set(pinn_config *c, const pinn_config_field *f, double v)
{
    pinn_field_set_at(c, f, v);
}

double pinn_field_get_at(const void *base, const pinn_config_field *f)
{
    const char *p = (const char *)base + f->offset;
    switch (f->kind) {
    case PINN_FIELD_INT:
    case PINN_FIELD_BOOL: return *(const int *)(const void *)p;
    case PINN_FIELD_LONG: return (double)*(const long *)(const void *)p;
    case PINN_FIELD_REAL: return *(const double *)(const void *)p;
    case PINN_FIELD_U64: return (double)*(const uint64_t *)(const void *)p;
    }
    return NAN;
}

void pinn_field_set_at(void *base, const pinn_config_field *f, double v)
{
    char *p = (char *)base + f->offset;
    switch (f->kind) {
    case PINN_FIELD_INT:
    case PINN_FIELD_BOOL: *(int *)(void *)p = (int)v; break;
    case PINN_FIELD_LONG: *(long *)(void *)p = (long)v; break;
    case PINN_FIELD_REAL: *(double *)(void *)p = v; break;
    case PINN_FIELD_U64: *(uint64_t *)(void *)p = (uint64_t)v; break;
    }
}

int pinn_config_field_ok(const pinn_config_field *f, double v)
{
    if (!isfinite(v)) return 0;
    if (f->kind != PINN_FIELD_REAL && v != floor(v)) return 0;
    if (f->min_open ? !(v > f->min) : !(v >= f->min)) return 0;
    return f->max_open ? v < f->max : v <= f->max;
}

void pinn_config_field_rule(const pinn_config_field *f, char *buf, size_t size)
{
    if (f->kind == PINN_FIELD_BOOL) {
        msg_format(buf, size, "must be 0 or 1");
    } else if (f->kind != PINN_FIELD_REAL) {
        msg_format(buf, size, "must be an integer from %lld to %lld", (long long)f->min,
                   (long long)f->max);
    } else if (isfinite(f->min) && isfinite(f->max)) {
        msg_format(buf, size, "must be in %s%g, %g%s", f->min_open ? "(" : "[", f->min, f->max,
                   f->max_open ? ")" : "]");
    } else if (isfinite(f->min) || isfinite(f->max)) {
        int lo = isfinite(f->min), open = lo ? f->min_open : f->max_open;
        msg_format(buf, size, "must be a finite number %s than %s%g", lo ? "greater" : "less",
                   open ? "" : "or equal to ", lo ? f->min : f->max);
    } else {
        msg_format(buf, size, "must be a finite number");
    }
}

/* NULL, or the first bad field of *c with its constraint in why. */
const char *pinn_config_validate(const pinn_config *c, char *why, size_t size)
{
    for (size_t i = 0; i < PINN_N_FIELDS; i++) {
        const pinn_config_field *f = &pinn_config_table[i];
        if (pinn_config_field_ok(f, pinn_config_field_get(c, f))) continue;
        if (why) pinn_config_field_rule(f, why, size);
        return f->name;
    }
    if (c->lambda_data == 0 && c->lambda_physics == 0 && (c->hard_ic || c->lambda_ic == 0)) {
        if (why) msg_format(why, size, "and the other loss weights must not all be 0");
        return "lambda_data";
    }
    return NULL;
}

/* Epochs of phase p (PINN_PRETRAIN, PINN_PHYSICS, else the L-BFGS iterations). */
long pinn_config_phase_epochs(const pinn_config *c, int p)
{
    return p == PINN_PRETRAIN  ? c->pretrain_epochs
           : p == PINN_PHYSICS ? c->physics_epochs
                               : c->lbfgs_iterations;
}

/* k w_m for k = 1..time_features and both modes, zero modes skipped. */
int pinn_config_features(const pinn_config *c, const pendulum_params *p, double *freq)
{
    double w[2];
    int n = 0;
    pendulum_normal_modes(p, w);
    for (int k = 1; k <= c->time_features; k++)
        for (int m = 0; m < 2; m++)
            if (w[m] > 0) freq[n++] = k * w[m];
    assert(n <= PINN_MAX_FREQ);
    return n;
}

/* What is wrong with *d for a run of *c, or NULL. */
const char *pinn_data_validate(const pinn_data *d, const pinn_config *c)
{
    const char *why = NULL;
    if (pendulum_params_validate(&d->params, &why)) return "params are invalid";
    if (!(isfinite(d->t0) && isfinite(d->t1) && d->t1 > d->t0)) return "t1 must be greater than t0";
    for (int i = 0; i < D; i++)
        if (!isfinite(d->y0[i])) return "y0 must be finite";
    if (d->n < 2 || !d->t || !d->y) return "at least 2 reference samples are needed";
    if ((d->n - 1) / (size_t)c->windows < 2) return "too few reference samples for the windows";
    for (size_t k = 0; k < d->n; k++) {
        if (!(d->t[k] >= d->t0 && d->t[k] <= d->t1)) return "reference times must lie in [t0, t1]";
        if (k && !(d->t[k] > d->t[k - 1])) return "reference times must increase";
        for (int i = 0; i < D; i++)
            if (!isfinite(d->y[(size_t)i * d->n + k])) return "reference states must be finite";
    }
    return NULL;
}

/* FNV-1a over n bytes, continuing from h. */
static uint64_t pinn_fnv(uint64_t h, const void *p, size_t n)
{
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++) {
        h ^= b[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

#define PINN_FNV_BASIS 0xcbf29ce484222325ull

/* The hash of what a bytebuf holds; frees it. */
static uint64_t pinn_hash_take(bytebuf *b)
{
    uint64_t h = pinn_fnv(PINN_FNV_BASIS, b->p, b->len);
    bytebuf_free(b);
    return h;
}

/* The physics, span, y0 and sample count (little-endian), then the raw
** sample bytes. */
uint64_t pinn_data_hash(const pinn_data *d)
{
    bytebuf b;
    bytebuf_init(&b);
    pendulum_params p = d->params;
    for (int i = 0; i < 10; i++) bytebuf_f64(&b, *pendulum_param_ref(&p, i));
    bytebuf_f64(&b, d->t0);
    bytebuf_f64(&b, d->t1);
    bytebuf_f64s(&b, d->y0, D);
    bytebuf_u64(&b, d->n);
    uint64_t h = pinn_hash_take(&b);
    h = pinn_fnv(h, d->t, d->n * sizeof(double));
    return pinn_fnv(h, d->y, D * d->n * sizeof(double));
}

/* The integer fields, the real fields and the seed, in this order. */
uint64_t pinn_config_hash(const pinn_config *c)
{
    bytebuf b;
    bytebuf_init(&b);
    int64_t ints[] = {c->hidden_layers,    c->width,          c->time_features,
                      c->pretrain_epochs,  c->physics_epochs, c->lbfgs_iterations,
                      c->n_collocation,    c->hard_ic,        c->windows,
                      c->residual_scaling, c->grad_balance,   c->lbfgs_history};
    double reals[] = {c->lr,    c->physics_lr, c->lr_decay,    c->weight_decay,   c->beta1,
                      c->beta2, c->adam_eps,   c->lambda_data, c->lambda_physics, c->lambda_ic};
    for (size_t i = 0; i < sizeof ints / sizeof *ints; i++) bytebuf_i64(&b, ints[i]);
    bytebuf_f64s(&b, reals, sizeof reals / sizeof *reals);
    bytebuf_u64(&b, c->seed);
    return pinn_hash_take(&b);
}
