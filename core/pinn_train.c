/*
** pinn_train.c: the training loop: windows in order, each through its
** phases, with the hooks (progress, checkpoints, cancellation) between
** epochs, resumption from a checkpoint, and the model at the end (see
** pinn_train.h).
**
** Tuned for being the one serial place: the window being trained
** (pinn_wtrain) advances on its own up to the next epoch at which a hook
** is due, and only here are hooks called, messages formatted, the report
** summed and the finished windows' weights kept. Nothing in a window's
** arithmetic depends on when the hooks run, so intervals may differ
** between a run and its resumption.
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
    double *done;    /* finished windows' weights, W x n_params */
    pinn_wtrain win; /* the window in training (its cfg points to cfg above) */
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

/* What the hooks and the report see of the current state. */
static void pinn_progress_fill(const pinn_trainer *t, pinn_progress *p)
{
    const pinn_wtrain *w = &t->win;
    memset(p, 0, sizeof *p);
    p->phase = (pinn_phase)(w->phase < PINN_N_PHASES ? w->phase : PINN_LBFGS);
    p->window = w->window;
    p->n_windows = t->cfg.windows;
    p->epoch = w->epoch;
    p->epochs_total = pinn_config_phase_epochs(&t->cfg, p->phase);
    p->loss = w->last.total;
    p->loss_data = w->last.data;
    p->loss_physics = w->last.physics;
    p->loss_ic = w->last.ic;
    p->lambda_physics = w->lam_p;
    p->lr = w->last_lr;
}

/* ---------------------------------------------------------------- hooks */

/* The checkpoint hook with the current state, if there is one. */
static pinn_status pinn_train_checkpoint(pinn_trainer *t)
{
    if (!t->hooks || !t->hooks->checkpoint) return PINN_OK;
    size_t len;
    unsigned char *buf = pinn_ckpt_encode(&t->win, t->done, &len);
    if (!buf) {
        msg_format(t->err, t->err_size, "out of memory while writing a checkpoint");
        return PINN_ENOMEM;
    }
    pinn_progress p;
    pinn_progress_fill(t, &p);
    int rc = t->hooks->checkpoint(buf, len, &p, t->hooks->checkpoint_ctx);
    free(buf);
    if (rc != 0) {
        msg_format(t->err, t->err_size, "stopped by the checkpoint hook");
        return PINN_CANCELLED;
    }
    return PINN_OK;
}

/* The progress hook, if there is one. */
static pinn_status pinn_train_progress(pinn_trainer *t)
{
    if (!t->hooks || !t->hooks->progress) return PINN_OK;
    pinn_progress p;
    pinn_progress_fill(t, &p);
    if (t->hooks->progress(&p, t->hooks->progress_ctx) != 0) {
        msg_format(t->err, t->err_size, "stopped by the progress hook");
        return PINN_CANCELLED;
    }
    return PINN_OK;
}

/* The cancel flag was seen before an epoch: one last checkpoint. */
static pinn_status pinn_train_cancelled(pinn_trainer *t)
{
    pinn_status s = pinn_train_checkpoint(t);
    if (s != PINN_OK) return s;
    msg_format(t->err, t->err_size, "cancelled");
    return PINN_CANCELLED;
}

/* After an epoch: the hooks that are due (progress also at the phase end). */
static pinn_status pinn_train_after_epoch(pinn_trainer *t, long total)
{
    const pinn_config *c = &t->cfg;
    pinn_status s = PINN_OK;
    long e = t->win.epoch;
    if ((c->progress_every > 0 && e % c->progress_every == 0) || e == total)
        s = pinn_train_progress(t);
    if (s == PINN_OK && c->checkpoint_every > 0 && e % c->checkpoint_every == 0)
        s = pinn_train_checkpoint(t);
    return s;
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

/* ---------------------------------------------------------------- the loop */

/* The message of a non-finite loss, where the window's state says it was. */
static void pinn_train_diverged(pinn_trainer *t)
{
    const pinn_wtrain *w = &t->win;
    if (w->phase == PINN_LBFGS)
        msg_format(t->err, t->err_size,
                   "loss is non-finite at the start of the lbfgs phase (window %d)", w->window);
    else
        msg_format(t->err, t->err_size,
                   "loss became non-finite in the %s phase at epoch %ld (window %d)",
                   pinn_phase_name((pinn_phase)w->phase), w->epoch, w->window);
}

/* The current phase of the current window, from its epoch to its end. */
static pinn_status pinn_train_phase(pinn_trainer *t)
{
    pinn_wtrain *w = &t->win;
    long total = pinn_config_phase_epochs(&t->cfg, w->phase);
    const atomic_int *cancel = t->hooks ? t->hooks->cancel : NULL;
    double start = pinn_now();
    pinn_status s = PINN_OK;
    while (s == PINN_OK && w->epoch < total) {
        s = pinn_wtrain_advance(w, pinn_train_epochs_to_hook(&t->cfg, w->epoch, total), cancel);
        if (s == PINN_OK)
            s = pinn_train_after_epoch(t, total);
        else if (s == PINN_CANCELLED)
            s = pinn_train_cancelled(t);
        else if (s == PINN_EDIVERGED)
            pinn_train_diverged(t);
    }
    if (t->rep) t->rep->seconds[w->phase] += pinn_now() - start;
    return s;
}

/* The current window from its phase and epoch to its end (fresh: from new
** weights), its weights then kept in done. */
static pinn_status pinn_train_window(pinn_trainer *t, int fresh)
{
    pinn_wtrain *w = &t->win;
    pinn_status s = pinn_wtrain_begin(w);
    if (s != PINN_OK) return s;
    if (fresh) pinn_wtrain_fresh(w);
    for (; w->phase < PINN_N_PHASES; w->phase++, w->epoch = 0) {
        if ((s = pinn_train_phase(t)) != PINN_OK) return s;
        pinn_wtrain_end_phase(w);
    }
    memcpy(t->done + (size_t)w->window * w->n_params, w->net.params, w->n_params * sizeof(double));
    w->phase = PINN_PRETRAIN;
    return PINN_OK;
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

/* Validate and allocate everything a run needs; the state is fresh. */
static pinn_status pinn_train_setup(pinn_trainer *t, const pinn_data *data, const pinn_config *cfg,
                                    const pinn_hooks *hooks)
{
    const char *why = NULL, *field = pinn_config_validate(cfg, &why);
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
    t->hooks = hooks;
    t->n_freq = pinn_config_features(cfg, &data->params, t->freq);
    int sizes[MLP_MAX_LAYERS + 1];
    int n_layers = pinn_model_net_sizes(cfg->hidden_layers, cfg->width, t->n_freq, sizes);
    if (pinn_wtrain_init(&t->win, data, &t->cfg, t->n_freq, t->freq, n_layers, sizes) != 0)
        return PINN_ENOMEM;
    t->done = malloc((size_t)cfg->windows * t->win.n_params * sizeof(double));
    return t->done ? PINN_OK : PINN_ENOMEM;
}

/* The model of windows 0..n_windows - 1 with the weights in done: each
** window's span and norm from its slice. NULL on no memory. */
static pinn_model *pinn_train_model(const pinn_trainer *t, int n_windows)
{
    size_t np = t->win.n_params;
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

/* The end of a call: the message of no memory, the report, the frees. */
static pinn_status pinn_train_finish(pinn_trainer *t, pinn_status s)
{
    if (s == PINN_ENOMEM && t->err && t->err_size && !t->err[0])
        msg_format(t->err, t->err_size, "out of memory");
    if (t->rep) {
        for (int p = 0; p < PINN_N_PHASES; p++) {
            t->rep->epochs[p] += t->win.epochs[p];
            t->rep->evaluations[p] += t->win.evaluations[p];
        }
        pinn_progress_fill(t, &t->rep->last);
    }
    pinn_wtrain_free(&t->win);
    free(t->done);
    return s;
}

/* Setup, the resume state if any, the windows from there, the model. */
pinn_status pinn_train(const pinn_data *data, const pinn_config *cfg, const pinn_hooks *hooks,
                       const unsigned char *resume, size_t resume_len, pinn_model **out,
                       pinn_report *report, char *err, size_t err_size)
{
    pinn_trainer tr;
    pinn_train_zero(&tr, err, err_size);
    *out = NULL;
    if (report) memset(report, 0, sizeof *report);
    tr.rep = report;
    pinn_status s = pinn_train_setup(&tr, data, cfg, hooks);
    int fresh = 1;
    if (s == PINN_OK && resume) {
        s = pinn_ckpt_decode(&tr.win, tr.done, resume, resume_len, err, err_size);
        fresh = 0;
    }
    while (s == PINN_OK && tr.win.window < cfg->windows) {
        s = pinn_train_window(&tr, fresh);
        if (s == PINN_OK) tr.win.window++;
        fresh = 1;
    }
    if (s == PINN_OK) {
        tr.win.window = cfg->windows - 1;
        tr.win.phase = PINN_LBFGS;
        *out = pinn_train_model(&tr, cfg->windows);
        s = *out ? PINN_OK : PINN_ENOMEM;
    }
    return pinn_train_finish(&tr, s);
}

/* The decoded state's finished windows and current weights as a model. */
pinn_status pinn_checkpoint_model(const pinn_data *data, const pinn_config *cfg,
                                  const unsigned char *state, size_t len, pinn_model **out,
                                  char *err, size_t err_size)
{
    pinn_trainer tr;
    pinn_train_zero(&tr, err, err_size);
    *out = NULL;
    pinn_status s = pinn_train_setup(&tr, data, cfg, NULL);
    if (s == PINN_OK) s = pinn_ckpt_decode(&tr.win, tr.done, state, len, err, err_size);
    if (s == PINN_OK) {
        pinn_wtrain *w = &tr.win;
        memcpy(tr.done + (size_t)w->window * w->n_params, w->net.params,
               w->n_params * sizeof(double));
        *out = pinn_train_model(&tr, w->window + 1);
        s = *out ? PINN_OK : PINN_ENOMEM;
    }
    return pinn_train_finish(&tr, s);
}
