/*
** pinn_train.c: the training loop: windows side by side in rounds, each
** through its phases, with the hooks (progress, checkpoints, cancellation)
** between rounds, resumption from a checkpoint, and the model at the end
** (see pinn_train.h).
**
** Tuned for being the one serial place: each window in training (a
** pinn_wtrain slot) advances on its own, in a task of hooks->parallel, up
** to the next epoch at which one of its hooks may be due; only here, after
** the round, are hooks called, messages formatted, the report summed, the
** finished windows' weights kept and the next pending windows started.
** Nothing in a window's arithmetic depends on when the hooks run or on
** which windows train beside it, so intervals and thread counts may differ
** between a run and its resumption. A round's windows should have equal
** work (the same phases and intervals): the slowest sets the round's pace,
** which is the case for the presets, whose windows all have the same shape.
*/
#include "pinn_train.h"

#include <assert.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "msg.h"
#include "pinn_ckpt.h"
#include "pinn_wtrain.h"

typedef struct pinn_trainer {
    const pinn_data *data;
    pinn_config cfg;
    const pinn_hooks *hooks;
    int n_freq;
    double freq[PINN_MAX_FREQ];
    int n_layers, sizes[MLP_MAX_LAYERS + 1];
    size_t n_params;
    unsigned char state[PINN_MAX_WINDOWS]; /* PINN_WIN_* (pinn_ckpt.h) */
    double *done;                          /* finished windows' weights, W x n_params */
    pinn_wtrain *slots;                    /* n_slots; their cfg points to cfg above */
    int n_slots;
    int busy[PINN_MAX_WINDOWS];          /* slot i trains a window (its ->window) */
    int next;                            /* the lowest window not started yet */
    pinn_progress last;                  /* the state the hooks saw last */
    const pinn_model *init;              /* a warm start's weights, or NULL */
    pinn_status round[PINN_MAX_WINDOWS]; /* each busy slot's advance in this round */
    /* this call */
    pinn_report *rep;
    char *err;
    size_t err_size;
} pinn_trainer;

/* Seconds on CLOCK_MONOTONIC, for the phase timings of pinn_report only. */
static double pinn_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Epochs a window has done in its phases before phase (and in it). */
static long pinn_train_window_work(const pinn_config *c, const pinn_wtrain *w)
{
    long n = w->epoch;
    for (int p = 0; p < w->phase && p < PINN_N_PHASES; p++) n += pinn_config_phase_epochs(c, p);
    return n;
}

/* What the hooks and the report see of window slot w and the whole run. */
/* Windows finished (their weights final in t->done). */
static int pinn_train_windows_done(const pinn_trainer *t)
{
    int n = 0;
    for (int k = 0; k < t->cfg.windows; k++) n += t->state[k] == PINN_WIN_DONE;
    return n;
}

static void pinn_progress_fill(const pinn_trainer *t, const pinn_wtrain *w, pinn_progress *p)
{
    const pinn_config *c = &t->cfg;
    long per_window = c->pretrain_epochs + c->physics_epochs + c->lbfgs_iterations;
    memset(p, 0, sizeof *p);
    p->phase = (pinn_phase)(w->phase < PINN_N_PHASES ? w->phase : PINN_LBFGS);
    p->window = w->window;
    p->n_windows = c->windows;
    p->epoch = w->epoch;
    p->epochs_total = pinn_config_phase_epochs(c, p->phase);
    p->loss = w->last.total;
    p->loss_data = w->last.data;
    p->loss_physics = w->last.physics;
    p->loss_ic = w->last.ic;
    p->lambda_physics = w->lam_p;
    p->lr = w->last_lr;
    p->work_total = per_window * c->windows;
    p->windows_done = pinn_train_windows_done(t);
    p->work_done = per_window * p->windows_done;
    for (int i = 0; i < t->n_slots; i++) {
        if (!t->busy[i]) continue;
        p->work_done += pinn_train_window_work(c, &t->slots[i]);
        p->in_training++;
    }
}

/* The busy slots in increasing window order into slot[]; returns how many.
** The hooks and the checkpoint layout see windows in this order. */
static int pinn_train_in_order(const pinn_trainer *t, int *slot)
{
    int n = 0;
    for (int k = 0; k < t->cfg.windows; k++)
        for (int i = 0; i < t->n_slots; i++)
            if (t->busy[i] && t->slots[i].window == k) slot[n++] = i;
    return n;
}

/* ---------------------------------------------------------------- hooks */

/* The checkpoint hook with every window's state, if there is a hook. */
static pinn_status pinn_train_checkpoint(pinn_trainer *t)
{
    if (!t->hooks || !t->hooks->checkpoint) return PINN_OK;
    const pinn_wtrain *training[PINN_MAX_WINDOWS];
    int slot[PINN_MAX_WINDOWS], n = pinn_train_in_order(t, slot);
    for (int i = 0; i < n; i++) training[i] = &t->slots[slot[i]];
    pinn_ckpt_run run = {&t->cfg, t->data, t->n_params, t->state, t->done};
    size_t len;
    unsigned char *buf = pinn_ckpt_encode(&run, training, n, &len);
    if (!buf) {
        msg_format(t->err, t->err_size, "out of memory while writing a checkpoint");
        return PINN_ENOMEM;
    }
    int rc = t->hooks->checkpoint(buf, len, &t->last, t->hooks->checkpoint_ctx);
    free(buf);
    if (rc != 0) {
        msg_format(t->err, t->err_size, "stopped by the checkpoint hook");
        return PINN_CANCELLED;
    }
    return PINN_OK;
}

/* A checkpoint if the hook says one is due (no due hook: always). */
static pinn_status pinn_train_checkpoint_if_due(pinn_trainer *t)
{
    const pinn_hooks *h = t->hooks;
    if (!h || !h->checkpoint) return PINN_OK;
    t->last.windows_done =
        pinn_train_windows_done(t); /* the last progress may predate a window's end */
    if (h->checkpoint_due && !h->checkpoint_due(&t->last, h->checkpoint_ctx)) return PINN_OK;
    return pinn_train_checkpoint(t);
}

/* The progress hook for slot w, if there is one. */
static pinn_status pinn_train_progress(pinn_trainer *t, const pinn_wtrain *w)
{
    pinn_progress_fill(t, w, &t->last);
    if (!t->hooks || !t->hooks->progress) return PINN_OK;
    if (t->hooks->progress(&t->last, t->hooks->progress_ctx) != 0) {
        msg_format(t->err, t->err_size, "stopped by the progress hook");
        return PINN_CANCELLED;
    }
    return PINN_OK;
}

/* Epochs from epoch (< total) to the next one after which a hook may be
** due: the next multiple of either interval, or the end of the phase. */
static long pinn_train_epochs_to_hook(const pinn_config *c, long epoch, long total)
{
    long next = total;
    if (c->progress_every > 0 && (epoch / c->progress_every + 1) * c->progress_every < next)
        next = (epoch / c->progress_every + 1) * c->progress_every;
    if (c->checkpoint_every > 0 && (epoch / c->checkpoint_every + 1) * c->checkpoint_every < next)
        next = (epoch / c->checkpoint_every + 1) * c->checkpoint_every;
    assert(next > epoch);
    return next - epoch;
}

/* ---------------------------------------------------------------- windows */

/* The message of a non-finite loss, where the window's state says it was. */
static void pinn_train_diverged(pinn_trainer *t, const pinn_wtrain *w)
{
    if (w->phase == PINN_LBFGS)
        msg_format(t->err, t->err_size,
                   "loss is non-finite at the start of the lbfgs phase (window %d)", w->window);
    else
        msg_format(t->err, t->err_size,
                   "loss became non-finite in the %s phase at epoch %ld (window %d)",
                   pinn_phase_name((pinn_phase)w->phase), w->epoch, w->window);
}

/* Past the phases of w that are over (done, or planned with no epochs);
** the window's weights are kept and its slot freed when all are. */
static void pinn_train_next_phases(pinn_trainer *t, int i)
{
    pinn_wtrain *w = &t->slots[i];
    while (w->phase < PINN_N_PHASES && w->epoch >= pinn_config_phase_epochs(&t->cfg, w->phase)) {
        pinn_wtrain_end_phase(w);
        w->phase++;
        w->epoch = 0;
    }
    if (w->phase < PINN_N_PHASES) return;
    memcpy(t->done + (size_t)w->window * t->n_params, w->net.params, t->n_params * sizeof(double));
    t->state[w->window] = PINN_WIN_DONE;
    t->busy[i] = 0;
}

/* Start the pending windows in the free slots, up to cfg.threads of them
** in training. */
static pinn_status pinn_train_fill(pinn_trainer *t)
{
    int width = t->cfg.threads > 0 ? t->cfg.threads : 1, in_training = 0;
    for (int i = 0; i < t->n_slots; i++) in_training += t->busy[i];
    for (int i = 0; i < t->n_slots && in_training < width && t->next < t->cfg.windows; i++) {
        if (t->busy[i]) continue;
        pinn_wtrain *w = &t->slots[i];
        while (t->next < t->cfg.windows && t->state[t->next] != PINN_WIN_PENDING) t->next++;
        if (t->next == t->cfg.windows) break;
        w->window = t->next++;
        w->phase = PINN_PRETRAIN;
        w->epoch = 0;
        pinn_status s = pinn_wtrain_begin(w);
        if (s != PINN_OK) return s;
        w->init = t->init ? t->init->windows[w->window].net.params : NULL;
        pinn_wtrain_fresh(w);
        t->state[w->window] = PINN_WIN_TRAINING;
        t->busy[i] = 1;
        in_training++;
        pinn_train_next_phases(t, i);
        if (!t->busy[i]) { /* no epochs at all: done already, its slot takes the next */
            in_training--;
            i--;
        }
    }
    return PINN_OK;
}

/* A round's tasks: the busy slots, in window order. */
typedef struct pinn_round {
    pinn_trainer *t;
    int slot[PINN_MAX_WINDOWS];
} pinn_round;

/* Task i: slot r->slot[i] advances to its next hook; its status and time
** go to the slot's own entries, so tasks share nothing. */
static void pinn_train_task(void *arg, int i)
{
    pinn_round *r = arg;
    pinn_trainer *t = r->t;
    int k = r->slot[i];
    pinn_wtrain *w = &t->slots[k];
    long total = pinn_config_phase_epochs(&t->cfg, w->phase);
    const atomic_int *cancel = t->hooks ? t->hooks->cancel : NULL;
    double start = pinn_now();
    t->round[k] =
        pinn_wtrain_advance(w, pinn_train_epochs_to_hook(&t->cfg, w->epoch, total), cancel);
    w->seconds[w->phase] += pinn_now() - start;
}

/* One round over the busy slots (in the caller's thread without a
** parallel hook). Returns the number of tasks run. */
static int pinn_train_round(pinn_trainer *t)
{
    pinn_round r = {.t = t};
    int n = pinn_train_in_order(t, r.slot);
    if (t->hooks && t->hooks->parallel && n > 1)
        t->hooks->parallel(t->hooks->parallel_ctx, n, pinn_train_task, &r);
    else
        for (int i = 0; i < n; i++) pinn_train_task(&r, i);
    return n;
}

/* After a round, slot i in window order: its status, its hooks (progress
** every progress_every epochs and at a phase end; *ckpt set when a
** checkpoint interval is reached), then past its finished phases. */
static pinn_status pinn_train_after(pinn_trainer *t, int i, int *ckpt, int *cancelled)
{
    pinn_wtrain *w = &t->slots[i];
    const pinn_config *c = &t->cfg;
    pinn_status s = t->round[i];
    if (s == PINN_CANCELLED) {
        *cancelled = 1;
        return PINN_OK;
    }
    if (s == PINN_EDIVERGED) pinn_train_diverged(t, w);
    if (s != PINN_OK) return s;
    long e = w->epoch, total = pinn_config_phase_epochs(c, w->phase);
    if ((c->progress_every > 0 && e % c->progress_every == 0) || e == total)
        s = pinn_train_progress(t, w);
    if (c->checkpoint_every > 0 && e % c->checkpoint_every == 0) *ckpt = 1;
    if (s == PINN_OK) pinn_train_next_phases(t, i);
    /* A window's end is a checkpoint moment too: its final weights are then
    ** in the state (what a partial prediction reads); the due hook decides. */
    if (s == PINN_OK && c->checkpoint_every > 0 && !t->busy[i]) *ckpt = 1;
    return s;
}

/* Rounds until every window is done, a hook stops the run, or the cancel
** flag is seen (then one last checkpoint). */
static pinn_status pinn_train_windows(pinn_trainer *t)
{
    pinn_status s = pinn_train_fill(t);
    while (s == PINN_OK && pinn_train_round(t) > 0) {
        int ckpt = 0, cancelled = 0, slot[PINN_MAX_WINDOWS], n = pinn_train_in_order(t, slot);
        for (int i = 0; s == PINN_OK && i < n; i++)
            s = pinn_train_after(t, slot[i], &ckpt, &cancelled);
        if (s == PINN_OK && cancelled) {
            if ((s = pinn_train_checkpoint(t)) == PINN_OK) {
                msg_format(t->err, t->err_size, "cancelled");
                s = PINN_CANCELLED;
            }
        } else if (s == PINN_OK && ckpt) {
            s = pinn_train_checkpoint_if_due(t);
        }
        if (s == PINN_OK) s = pinn_train_fill(t);
    }
    return s;
}

/* ---------------------------------------------------------------- runs */

/* An empty trainer reporting into err. */
static void pinn_train_zero(pinn_trainer *t, char *err, size_t err_size)
{
    memset(t, 0, sizeof *t);
    t->err = err;
    t->err_size = err_size;
    if (err && err_size) err[0] = '\0';
}

/* Validate; the features, network shape and the finished-weights table. */
static pinn_status pinn_train_setup(pinn_trainer *t, const pinn_data *data, const pinn_config *cfg,
                                    const pinn_hooks *hooks)
{
    char why[96];
    const char *field = pinn_config_validate(cfg, why, sizeof why);
    if (field) {
        msg_format(t->err, t->err_size, "config field %s %s", field, why);
        return PINN_EINVAL;
    }
    const char *bad = pinn_data_validate(data, cfg);
    if (bad) {
        msg_format(t->err, t->err_size, "reference data: %s", bad);
        return PINN_EINVAL;
    }
    t->data = data;
    t->cfg = *cfg;
    if (t->cfg.threads < 1) t->cfg.threads = 1;
    if (t->cfg.threads > cfg->windows) t->cfg.threads = cfg->windows;
    t->hooks = hooks;
    t->n_freq = pinn_config_features(cfg, &data->params, t->freq);
    t->n_layers = pinn_model_net_sizes(cfg->hidden_layers, cfg->width, t->n_freq, t->sizes);
    for (int l = 0; l < t->n_layers; l++) /* weights and biases, as mlp_init lays them out */
        t->n_params += (size_t)t->sizes[l + 1] * (size_t)(t->sizes[l] + 1);
    return PINN_OK;
}

/* n slots (at least cfg.threads), each a window's state, and the table of
** finished weights. */
static pinn_status pinn_train_slots(pinn_trainer *t, int n)
{
    assert(n <= PINN_MAX_WINDOWS);
    if (n < t->cfg.threads) n = t->cfg.threads;
    t->slots = calloc((size_t)n, sizeof *t->slots);
    if (!t->slots) return PINN_ENOMEM;
    for (; t->n_slots < n; t->n_slots++)
        if (pinn_wtrain_init(&t->slots[t->n_slots], t->data, &t->cfg, t->n_freq, t->freq,
                             t->n_layers, t->sizes) != 0) {
            t->n_slots++; /* partly made: freed with the others */
            return PINN_ENOMEM;
        }
    assert(t->n_params == t->slots[0].n_params);
    t->done = malloc((size_t)t->cfg.windows * t->n_params * sizeof(double));
    return t->done ? PINN_OK : PINN_ENOMEM;
}

/* From a checkpoint: the window states, the finished weights and the
** windows in training in their slots, set up to continue. */
static pinn_status pinn_train_resume(pinn_trainer *t, const unsigned char *p, size_t len)
{
    pinn_ckpt_run run = {&t->cfg, t->data, t->n_params, t->state, NULL};
    int n_training = 0;
    pinn_status s = pinn_ckpt_peek(&run, p, len, &n_training, t->err, t->err_size);
    if (s == PINN_OK) s = pinn_train_slots(t, n_training > 0 ? n_training : 1);
    if (s != PINN_OK) return s;
    run.done = t->done;
    s = pinn_ckpt_decode(&run, t->slots, n_training, p, len, t->err, t->err_size);
    for (int i = 0; s == PINN_OK && i < n_training; i++) {
        t->busy[i] = 1;
        s = pinn_wtrain_begin(&t->slots[i]);
        if (s == PINN_OK) pinn_train_next_phases(t, i);
    }
    return s;
}

/* The model of windows 0..n_windows - 1 with the weights in done: each
** window's span and norm from its slice. NULL on no memory. */
static pinn_model *pinn_train_model(const pinn_trainer *t, int n_windows)
{
    size_t np = t->n_params;
    pinn_model *m = pinn_model_new(&t->data->params, &t->cfg, t->n_freq, t->freq, n_windows);
    for (int k = 0; m && k < n_windows; k++) {
        pinn_slice s;
        if (pinn_slice_init(&s, t->data, &t->cfg, k) != 0) {
            pinn_model_free(m);
            return NULL;
        }
        pinn_window *pw = &m->windows[k];
        assert(pw->net.n_params == np);
        pw->t_start = s.t_start;
        pw->t_end = s.t_end;
        pw->norm = s.norm;
        memcpy(pw->net.params, t->done + (size_t)k * np, np * sizeof(double));
        pinn_slice_free(&s);
    }
    return m;
}

/* The report of a finished run: the state of the last window at its end. */
static void pinn_train_report_last(pinn_trainer *t)
{
    for (int i = 0; i < t->n_slots; i++) {
        pinn_wtrain *w = &t->slots[i];
        if (w->window != t->cfg.windows - 1 || w->phase != PINN_N_PHASES) continue;
        w->phase = PINN_LBFGS;
        w->epoch = pinn_config_phase_epochs(&t->cfg, PINN_LBFGS);
        pinn_progress_fill(t, w, &t->last);
    }
}

/* The end of a call: the message of no memory, the report, the frees. */
static pinn_status pinn_train_finish(pinn_trainer *t, pinn_status s)
{
    if (s == PINN_ENOMEM && t->err && t->err_size && !t->err[0])
        msg_format(t->err, t->err_size, "out of memory");
    if (t->rep) {
        for (int i = 0; i < t->n_slots; i++)
            for (int p = 0; p < PINN_N_PHASES; p++) {
                t->rep->epochs[p] += t->slots[i].epochs[p];
                t->rep->evaluations[p] += t->slots[i].evaluations[p];
                t->rep->seconds[p] += t->slots[i].seconds[p];
            }
        t->rep->last = t->last;
    }
    for (int i = 0; i < t->n_slots; i++) pinn_wtrain_free(&t->slots[i]);
    free(t->slots);
    free(t->done);
    return s;
}

const char *pinn_init_check(const pinn_model *init, const pinn_config *cfg,
                            const pendulum_params *p, char *why, size_t size)
{
    double freq[PINN_MAX_FREQ];
    int n_freq = pinn_config_features(cfg, p, freq);
    const struct {
        const char *what;
        int have, want;
    } dims[] = {{"windows", init->n_windows, cfg->windows},
                {"hidden_layers", init->hidden_layers, cfg->hidden_layers},
                {"width", init->width, cfg->width},
                {"time features", init->n_freq, n_freq},
                {"hard_ic", init->hard_ic, cfg->hard_ic}};
    for (size_t i = 0; i < sizeof dims / sizeof dims[0]; i++)
        if (dims[i].have != dims[i].want) {
            msg_format(why, size, "%s %d is not %d", dims[i].what, dims[i].have, dims[i].want);
            return why;
        }
    return NULL;
}

pinn_status pinn_train(const pinn_data *data, const pinn_config *cfg, const pinn_hooks *hooks,
                       const unsigned char *resume, size_t resume_len, pinn_model **out,
                       pinn_report *report, char *err, size_t err_size)
{
    return pinn_train_from(data, cfg, hooks, NULL, resume, resume_len, out, report, err, err_size);
}

/* Setup, the resume state if any, the windows from there, the model. */
pinn_status pinn_train_from(const pinn_data *data, const pinn_config *cfg, const pinn_hooks *hooks,
                            const pinn_model *init, const unsigned char *resume, size_t resume_len,
                            pinn_model **out, pinn_report *report, char *err, size_t err_size)
{
    pinn_trainer tr;
    char why[96];
    pinn_train_zero(&tr, err, err_size);
    *out = NULL;
    if (report) memset(report, 0, sizeof *report);
    tr.rep = report;
    if (init && pinn_init_check(init, cfg, &data->params, why, sizeof why)) {
        msg_format(err, err_size, "init model: %s", why);
        return PINN_EINVAL;
    }
    tr.init = init;
    pinn_status s = pinn_train_setup(&tr, data, cfg, hooks);
    if (s == PINN_OK)
        s = resume ? pinn_train_resume(&tr, resume, resume_len) : pinn_train_slots(&tr, 1);
    if (s == PINN_OK) s = pinn_train_windows(&tr);
    if (s == PINN_OK) {
        pinn_train_report_last(&tr);
        *out = pinn_train_model(&tr, cfg->windows);
        s = *out ? PINN_OK : PINN_ENOMEM;
    }
    return pinn_train_finish(&tr, s);
}

/* The decoded state's finished windows and (unless finished_only) the
** current weights of those in training, up to the first window not
** started (finished_only: not finished), as a model. */
static pinn_status pinn_checkpoint_windows(const pinn_data *data, const pinn_config *cfg,
                                           const unsigned char *state, size_t len,
                                           int finished_only, pinn_model **out, char *err,
                                           size_t err_size)
{
    pinn_trainer tr;
    pinn_train_zero(&tr, err, err_size);
    *out = NULL;
    pinn_status s = pinn_train_setup(&tr, data, cfg, NULL);
    if (s == PINN_OK) s = pinn_train_resume(&tr, state, len);
    if (s == PINN_OK) {
        for (int i = 0; i < tr.n_slots; i++)
            if (tr.busy[i])
                memcpy(tr.done + (size_t)tr.slots[i].window * tr.n_params, tr.slots[i].net.params,
                       tr.n_params * sizeof(double));
        int k = 0;
        while (k < cfg->windows && tr.state[k] != PINN_WIN_PENDING &&
               (!finished_only || tr.state[k] == PINN_WIN_DONE))
            k++;
        *out = k > 0 ? pinn_train_model(&tr, k) : NULL;
        if (k == 0)
            msg_format(err, err_size, "checkpoint holds no %s window yet",
                       finished_only ? "finished" : "trained");
        s = *out ? PINN_OK : (k == 0 ? PINN_EBADRESUME : PINN_ENOMEM);
    }
    return pinn_train_finish(&tr, s);
}

pinn_status pinn_checkpoint_model(const pinn_data *data, const pinn_config *cfg,
                                  const unsigned char *state, size_t len, pinn_model **out,
                                  char *err, size_t err_size)
{
    return pinn_checkpoint_windows(data, cfg, state, len, 0, out, err, err_size);
}

pinn_status pinn_checkpoint_finished(const pinn_data *data, const pinn_config *cfg,
                                     const unsigned char *state, size_t len, pinn_model **out,
                                     char *err, size_t err_size)
{
    return pinn_checkpoint_windows(data, cfg, state, len, 1, out, err, err_size);
}
