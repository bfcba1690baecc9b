/*
** jobs.c: the training worker pool (see jobs.h).
**
** Each worker owns a slot that the request threads can see under the pool
** mutex: which model it trains, its cancel flag (the atomic_int pinn_train
** polls every epoch) and its live epochs/s. Everything else a worker
** learns goes to the database from the pinn hooks: progress and history
** rows at most once a second, checkpoints every checkpoint_s seconds and
** one last time when training stops early. The JSON it stores (progress,
** losses, normalisation, metrics, timings) is written by jtext, as every
** document the daemon emits.
**
** One job runs as jobs_run_one: jobs_prepare (spec and RK45 reference),
** jobs_train (pinn_train with the hooks, on a jobs_train_ctx), then
** jobs_conclude (succeeded, back in the queue, cancelled or failed).
*/
#include "jobs.h"

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include "fits.h"
#include "sweeps.h"
#include "jtext.h"
#include "metrics.h"
#include "model_io.h"
#include "pinn.h"
#include "render.h"
#include "sim.h"
#include "team.h"

#define JOBS_FLUSH_S     1.0 /* progress and history writes, at most this often */
#define JOBS_HISTORY_MAX 64
#define JOBS_EVERY       10 /* progress and checkpoint hooks every K epochs */
#define JOBS_NICE        10 /* scheduling priority of training threads */
/* A result that cannot be stored is kept and its write retried, every
** JOBS_STORE_BACKOFF_S doubling to JOBS_STORE_BACKOFF_MAX_S, for
** --store-retry-for seconds (cfg.store_retry_s) before the job is stored
** failed instead. */
#define JOBS_STORE_BACKOFF_S     0.5
#define JOBS_STORE_BACKOFF_MAX_S 30.0
/* Cancels of queued jobs that the database could not take (a full disk)
** are kept in memory, at most this many, and applied once it can. */
#define JOBS_CANCELS_MAX 256

typedef struct jobs_slot {
    jobs *owner;
    pthread_t thread;
    int started;
    atomic_int cancel; /* pinn_train's flag: user cancel or shutdown */
    /* guarded by owner->mu */
    int busy, user_cancel;
    char model_id[STORE_ID_MAX];
    double epochs_per_s;
    struct timespec since; /* when the slot took its job */
} jobs_slot;

/* A cancel the database could not take yet. */
typedef struct jobs_pending {
    jobs_kind kind;
    char id[STORE_ID_MAX];
} jobs_pending;

struct jobs {
    jobs_config cfg;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int stop;
    unsigned long pending; /* notifications not yet seen */
    int n;
    jobs_slot *slots;
    /* guarded by mu */
    jobs_pending cancels[JOBS_CANCELS_MAX];
    int ncancels;
    pthread_t keeper; /* applies the kept cancels (jobs_keeper) */
    int keeper_started;
    /* rates measured here, for the estimated starts of queued jobs (0: none yet) */
    double train_epochs_per_s, sweep_runs_per_s, fit_seconds;
};

/* State of one training run, seen by the hooks. */
typedef struct jobs_train_ctx {
    jobs_slot *slot;
    store *s;
    const store_job *job;
    long total;  /* epochs planned over all phases and windows */
    long global; /* epochs done over all phases and windows */
    pinn_progress last;
    /* t_start: for wall_seconds; t_due: when a checkpoint was last due */
    struct timespec t_start, t_flush, t_ckpt, t_rate, t_due;
    long rate_epoch;
    long long stored_ckpt_epoch; /* of the last checkpoint this run stored; 0: none */
    int ckpt_windows_done;       /* finished windows in the last checkpoint (or the resume) */
    double epochs_per_s;
    store_history_row hist[JOBS_HISTORY_MAX];
    int nhist;
} jobs_train_ctx;

static double jobs_since(const struct timespec *a)
{
    struct timespec b;
    clock_gettime(CLOCK_MONOTONIC, &b);
    return (double)(b.tv_sec - a->tv_sec) + 1e-9 * (double)(b.tv_nsec - a->tv_nsec);
}

/* ---- progress documents ------------------------------------------------------ */

/* The text of doc through jtext (jtext.h), doc released; NULL when doc is
** NULL or memory ran out. */
static char *jobs_dump(json_t *doc)
{
    char *s = jtext_dumps(doc, NULL);
    json_decref(doc);
    return s;
}

static json_t *jobs_num_or_null(double v) { return isfinite(v) ? json_real(v) : json_null(); }

static char *jobs_progress_json(const jobs_train_ctx *r)
{
    const pinn_progress *p = &r->last;
    double fraction = r->total > 0 ? (double)r->global / (double)r->total : 1.0;
    double eta = r->epochs_per_s > 0 ? (double)(r->total - r->global) / r->epochs_per_s : NAN;
    json_t *doc = json_pack(
        "{s:s, s:i, s:i, s:i, s:I, s:I, s:I, s:I, s:f, s:o, s:o}", "phase",
        pinn_phase_name(p->phase), "window", p->window, "n_windows", p->n_windows,
        "windows_in_training", p->in_training, "epoch", (json_int_t)r->global, "epochs_total",
        (json_int_t)r->total, "phase_epoch", (json_int_t)p->epoch, "phase_epochs_total",
        (json_int_t)p->epochs_total, "fraction", fraction > 1 ? 1.0 : fraction, "epochs_per_s",
        jobs_num_or_null(r->epochs_per_s > 0 ? r->epochs_per_s : NAN), "eta_s",
        jobs_num_or_null(eta));
    return jobs_dump(doc);
}

static char *jobs_losses_json(const pinn_progress *p)
{
    json_t *doc =
        json_pack("{s:o, s:o, s:o, s:o, s:o, s:o}", "loss", jobs_num_or_null(p->loss), "data",
                  jobs_num_or_null(p->loss_data), "physics", jobs_num_or_null(p->loss_physics),
                  "ic", jobs_num_or_null(p->loss_ic), "lambda_physics",
                  jobs_num_or_null(p->lambda_physics), "lr", jobs_num_or_null(p->lr));
    return jobs_dump(doc);
}

/* Write progress, losses and the buffered history rows. */
static void jobs_flush(jobs_train_ctx *r)
{
    char *prog = jobs_progress_json(r), *loss = jobs_losses_json(&r->last);
    store_rc rc = store_job_progress(r->s, r->job->id, prog, loss);
    if (rc == STORE_OK && r->nhist)
        rc = store_history_add(r->s, r->job->model_id, r->hist, r->nhist);
    if (rc == STORE_OK)
        r->nhist = 0; /* else keep the rows for the next try */
    else if (r->nhist == JOBS_HISTORY_MAX)
        r->nhist = 0;
    if (rc == STORE_ERROR) guard_note(r->slot->owner->cfg.guard, store_last_fault(r->s));
    if (rc != STORE_OK)
        log_event(r->slot->owner->cfg.log, LOG_WARN, "job_progress_write_failed", "job=%s rc=%d",
                  r->job->id, (int)rc);
    free(prog);
    free(loss);
    clock_gettime(CLOCK_MONOTONIC, &r->t_flush);
}

/* Cancellation requested through the database (a request thread that ran
** before this worker registered the job in its slot). */
static void jobs_poll_cancel(jobs_train_ctx *r)
{
    int cancel = 0;
    if (store_job_cancel_requested(r->s, r->job->id, &cancel) == STORE_OK && cancel) {
        jobs *j = r->slot->owner;
        pthread_mutex_lock(&j->mu);
        r->slot->user_cancel = 1;
        pthread_mutex_unlock(&j->mu);
        atomic_store(&r->slot->cancel, 1);
    }
}

static void jobs_track(jobs_train_ctx *r, const pinn_progress *p)
{
    r->last = *p;
    r->global = p->work_done; /* over every window, some of them side by side */
    double dt = jobs_since(&r->t_rate);
    if (dt >= 0.5 && r->global > r->rate_epoch) {
        r->epochs_per_s = (double)(r->global - r->rate_epoch) / dt;
        r->rate_epoch = r->global;
        clock_gettime(CLOCK_MONOTONIC, &r->t_rate);
        jobs *j = r->slot->owner;
        pthread_mutex_lock(&j->mu);
        r->slot->epochs_per_s = r->epochs_per_s;
        j->train_epochs_per_s = r->epochs_per_s;
        pthread_mutex_unlock(&j->mu);
    }
}

static int jobs_on_progress(const pinn_progress *p, void *ctx)
{
    jobs_train_ctx *r = ctx;
    jobs_track(r, p);
    if (r->nhist < JOBS_HISTORY_MAX) {
        store_history_row *h = &r->hist[r->nhist++];
        h->window = p->window;
        h->phase = (int)p->phase;
        h->epoch = p->epoch;
        h->loss = p->loss;
        h->loss_data = p->loss_data;
        h->loss_physics = p->loss_physics;
        h->loss_ic = p->loss_ic;
        h->lr = p->lr;
    }
    if (jobs_since(&r->t_flush) >= JOBS_FLUSH_S || r->nhist == JOBS_HISTORY_MAX) {
        jobs_flush(r);
        jobs_poll_cancel(r);
    }
    return 0;
}

/* Due every checkpoint_s seconds of training, when a window has finished
** since the last one (so that predictions of a model in training answer
** from it at once: api_models' partial answers read the checkpoint), and
** once when the job stops (shutdown or cancel): the trainer builds the
** state only then. */
static int jobs_checkpoint_due(const pinn_progress *p, void *ctx)
{
    jobs_train_ctx *r = ctx;
    int due = atomic_load(&r->slot->cancel) != 0 || p->windows_done > r->ckpt_windows_done ||
              jobs_since(&r->t_ckpt) >= r->slot->owner->cfg.checkpoint_s;
    if (due) clock_gettime(CLOCK_MONOTONIC, &r->t_due); /* the cost is timed from here */
    return due;
}

static int jobs_on_checkpoint(const unsigned char *state, size_t len, const pinn_progress *p,
                              void *ctx)
{
    jobs_train_ctx *r = ctx;
    jobs *j = r->slot->owner;
    int final = atomic_load(&r->slot->cancel) != 0;
    jobs_track(r, p);
    pthread_mutex_lock(&j->mu); /* user_cancel is written by request threads */
    int user_cancel = r->slot->user_cancel;
    pthread_mutex_unlock(&j->mu);
    if (final && user_cancel) return 0; /* cancelled for good: nothing to resume */
    double encode_ms = 1e3 * jobs_since(&r->t_due);
    store_rc rc = store_job_checkpoint(r->s, r->job->id, state, len, r->global);
    double ms = 1e3 * jobs_since(&r->t_due);
    if (rc == STORE_OK) {
        r->stored_ckpt_epoch = r->global;
        r->ckpt_windows_done = p->windows_done;
    }
    if (rc == STORE_ERROR) guard_note(j->cfg.guard, store_last_fault(r->s));
    log_event(j->cfg.log, rc == STORE_OK ? LOG_INFO : LOG_WARN, "job_checkpoint",
              "job=%s model=%s epoch=%ld phase=%s windows_in_training=%d bytes=%zu ok=%d "
              "ms=%.1f encode_ms=%.1f store_ms=%.1f",
              r->job->id, r->job->model_id, r->global, pinn_phase_name(p->phase), p->in_training,
              len, rc == STORE_OK, ms, encode_ms, ms - encode_ms);
    clock_gettime(CLOCK_MONOTONIC, &r->t_ckpt);
    jobs_flush(r);
    return 0;
}

/* ---- outcome documents ---------------------------------------------------------- */

/* The same documents as the report of `pendulumd train` (render.c). */
static char *jobs_metrics_json(const pinn_metrics *m, size_t n)
{
    json_t *doc = render_pinn_metrics(m);
    if (doc) json_object_set_new(doc, "reference_points", json_integer((json_int_t)n));
    return jobs_dump(doc);
}

static char *jobs_timings_json(const pinn_report *rep, double wall)
{
    json_t *doc = render_pinn_timing(rep);
    if (doc) json_object_set_new(doc, "wall_seconds", json_real(wall));
    return jobs_dump(doc);
}

/* ---- one job ----------------------------------------------------------------------- */

/* Wait up to sec seconds for a shutdown, or a user cancel of r's job when
** on_cancel; returns 1 on a shutdown. */
static int jobs_backoff(jobs_train_ctx *r, double sec, int on_cancel)
{
    jobs *j = r->slot->owner;
    struct timespec until;
    clock_gettime(CLOCK_REALTIME, &until);
    long long ns = until.tv_nsec + (long long)(sec * 1e9);
    until.tv_sec += (time_t)(ns / 1000000000LL);
    until.tv_nsec = (long)(ns % 1000000000LL);
    pthread_mutex_lock(&j->mu);
    while (!j->stop && !(on_cancel && r->slot->user_cancel) &&
           pthread_cond_timedwait(&j->cv, &j->mu, &until) == 0) {
    }
    int stop = j->stop;
    pthread_mutex_unlock(&j->mu);
    return stop;
}

/* The outcome to store after a failed try (*o after `waited` seconds of
** tries): cancelled once the user cancelled, failed with why once a
** trained result has been kept --store-retry-for seconds (the job's last
** checkpoint is kept then, in the database: the trained weights are
** lost, the work up to the checkpoint is not); else *o itself (a cancel
** or a failure is small, and final: it is retried as it is). */
static const store_job_outcome *jobs_fallback(jobs_train_ctx *r, const store_job_outcome *o,
                                              double waited, store_job_outcome *alt, char *why,
                                              size_t size)
{
    jobs *j = r->slot->owner;
    pthread_mutex_lock(&j->mu);
    int cancel = r->slot->user_cancel;
    pthread_mutex_unlock(&j->mu);
    if (cancel && !strcmp(o->state, "succeeded")) {
        *alt = (store_job_outcome){.state = "cancelled"};
        return alt;
    }
    if (waited < j->cfg.store_retry_s || strcmp(o->state, "succeeded") != 0) return o;
    char ckpt[96] = "; there is no checkpoint";
    if (r->job->checkpoint_epoch > 0 || r->stored_ckpt_epoch > 0)
        snprintf(ckpt, sizeof ckpt, "; the job's last checkpoint (epoch %lld) is kept",
                 r->stored_ckpt_epoch > 0 ? r->stored_ckpt_epoch : r->job->checkpoint_epoch);
    snprintf(why, size,
             "the trained model could not be stored in %.0f s of tries (--store-retry-for; "
             "%.200s): its weights are lost%s; train it again when the database can be written",
             waited, store_errmsg(r->s), ckpt);
    *alt = (store_job_outcome){.state = "failed", .error = why, .keep_checkpoint = 1};
    return alt;
}

/* Record the end of the job. A write that fails (the database busy, the
** disk full or failing) is retried with backoff, the result kept in memory
** meanwhile, so that the job is never left running without its worker: a
** cancel meanwhile stores it cancelled; after JOBS_STORE_RETRY_S it is
** stored failed, saying why; a shutdown leaves it running in the database,
** for the next start to requeue from its last checkpoint. */
static void jobs_finish(jobs_train_ctx *r, const store_job_outcome *o)
{
    char q[600], why[600];
    const logger *lg = r->slot->owner->cfg.log;
    store_job_outcome alt;
    double wait = JOBS_STORE_BACKOFF_S, waited = 0;
    store_rc rc = store_job_finish(r->s, r->job->id, o);
    for (int tries = 1; rc != STORE_OK && rc != STORE_NOT_FOUND; tries++) {
        if (rc == STORE_ERROR) guard_note(r->slot->owner->cfg.guard, store_last_fault(r->s));
        log_event(lg, LOG_WARN, "job_store_retry",
                  "job=%s model=%s state=%s tries=%d waited_s=%.1f message=%s", r->job->id,
                  r->job->model_id, o->state, tries, waited,
                  log_quote(q, sizeof q, store_errmsg(r->s)));
        if (jobs_backoff(r, wait, strcmp(o->state, "cancelled") != 0)) break;
        waited += wait;
        wait = wait * 2 < JOBS_STORE_BACKOFF_MAX_S ? wait * 2 : JOBS_STORE_BACKOFF_MAX_S;
        o = jobs_fallback(r, o, waited, &alt, why, sizeof why);
        rc = store_job_finish(r->s, r->job->id, o);
    }
    log_event(lg, rc == STORE_OK ? LOG_INFO : LOG_ERROR, "job_state",
              "job=%s model=%s state=%s epoch=%ld%s%s stored=%d", r->job->id, r->job->model_id,
              o->state, r->global, o->error ? " error=" : "",
              o->error ? log_quote(q, sizeof q, o->error) : "", rc == STORE_OK);
}

/* End the job without a model: "failed" with its reason, or "cancelled". */
static void jobs_end(jobs_train_ctx *r, const char *state, const char *error)
{
    store_job_outcome o = {.state = state, .error = error};
    jobs_finish(r, &o);
}

static void jobs_succeed(jobs_train_ctx *r, const pinn_model *model, const sim_result *ref,
                         const pinn_report *rep, double wall)
{
    unsigned char *buf = NULL;
    size_t len = 0;
    pinn_metrics m;
    if (model_save(model, &buf, &len) != MODEL_OK ||
        pinn_evaluate(model, ref->t, ref->y, ref->n, &m)) {
        jobs_end(r, "failed", "out of memory saving the trained model");
        free(buf);
        return;
    }
    char *norm = jobs_dump(render_model_normalisation(model)), *met = jobs_metrics_json(&m, ref->n);
    char *tim = jobs_timings_json(rep, wall);
    r->global = r->total;
    r->last.phase = rep->last.phase;
    r->epochs_per_s = 0;
    jobs_flush(r);
    store_job_outcome o = {.state = "succeeded",
                           .weights = buf,
                           .weights_len = len,
                           .normalisation = norm,
                           .metrics = met,
                           .timings = tim};
    jobs_finish(r, &o);
    free(buf);
    free(norm);
    free(met);
    free(tim);
}

/* Parse the stored training spec and run its reference. Returns 0, or -1
** with the reason in why. */
static int jobs_prepare(const jobs *j, const store_job *job, spec_training *t, sim_result *ref,
                        char *why, size_t size)
{
    spec_errors err = {0};
    char msg[1024];
    json_t *root = spec_load(job->spec_json, strlen(job->spec_json), &err);
    spec_limits lim = j->cfg.limits;
    lim.max_points = SIZE_MAX / 64; /* stored specs were checked when accepted */
    memset(t, 0, sizeof *t);        /* spec_training_free must be safe on any failure */
    memset(ref, 0, sizeof *ref);
    if (!root || spec_parse_training(root, &lim, 0, t, &err) != SPEC_OK) {
        json_decref(root);
        spec_errors_format(&err, msg, sizeof msg);
        snprintf(why, size, "the stored training spec is invalid: %.900s", msg);
        return -1;
    }
    json_decref(root);
    if (sim_run(&t->simulation, ref)) {
        snprintf(why, size, "out of memory computing the RK45 reference");
        return -1;
    }
    if (ref->status != ODE_SUCCESS) {
        snprintf(why, size, "bad reference: the RK45 run of the simulation stopped early (%s)",
                 ode_status_name(ref->status));
        return -1;
    }
    return 0;
}

static void jobs_plan(jobs_train_ctx *r, const pinn_config *cfg)
{
    long per_window = cfg->pretrain_epochs + cfg->physics_epochs + cfg->lbfgs_iterations;
    r->total = per_window * (cfg->windows > 0 ? cfg->windows : 1);
    r->global = r->job->checkpoint_epoch > 0 ? (long)r->job->checkpoint_epoch : 0;
    r->rate_epoch = r->global;
}

/* What pinn_train gave back. */
typedef struct jobs_trained {
    pinn_status st;
    pinn_model *model; /* owned, when st is PINN_OK */
    pinn_report rep;
    char why[1024]; /* the reason when st is not PINN_OK */
} jobs_trained;

/* A context for job, run by slot on connection s; the clocks start now. */
static void jobs_ctx_init(jobs_train_ctx *r, jobs_slot *slot, store *s, const store_job *job)
{
    memset(r, 0, sizeof *r);
    r->slot = slot;
    r->s = s;
    r->job = job;
    clock_gettime(CLOCK_MONOTONIC, &r->t_start);
    r->t_flush = r->t_ckpt = r->t_rate = r->t_start;
}

/* Windows this job trains side by side: its share of --train-threads
** (every worker may run a job at once, so the jobs together never use more),
** at most training.threads when the spec gives it, and never more than it
** has windows. A one-window network trains on the BLAS threads instead. */
static int jobs_width(const jobs *j, const pinn_config *cfg)
{
    int workers = j->cfg.workers > 0 ? j->cfg.workers : 1;
    int width = j->cfg.train_threads / workers;
    if (cfg->threads > 0 && cfg->threads < width) width = cfg->threads;
    if (width > cfg->windows) width = cfg->windows;
    return width > 1 ? width : 1;
}

/* pinn_hooks.parallel on the job's thread team. */
static void jobs_parallel(void *ctx, int n, pinn_task_fn task, void *arg)
{
    team_run(ctx, n, task, arg);
}

/* Train on the reference with the spec's configuration and the worker's
** settings, resuming from the job's checkpoint (from scratch when it
** cannot be used). */
static void jobs_train(jobs_train_ctx *r, const spec_training *t, const sim_result *ref,
                       const pinn_model *init, jobs_trained *out)
{
    const jobs *j = r->slot->owner;
    const store_job *job = r->job;
    pinn_config cfg = t->config;
    cfg.progress_every = JOBS_EVERY;
    cfg.checkpoint_every = JOBS_EVERY;
    jobs_plan(r, &cfg);
    int width = jobs_width(j, &cfg);
    team *tm = width > 1 ? team_new(width - 1, JOBS_NICE) : NULL;
    cfg.threads = tm ? team_size(tm) : 1;
    pinn_data data = {.params = t->simulation.params,
                      .t0 = t->simulation.t0,
                      .t1 = t->simulation.t1,
                      .n = ref->n,
                      .t = ref->t,
                      .y = ref->y};
    memcpy(data.y0, t->simulation.y0, sizeof data.y0);
    pinn_hooks hooks = {.progress = jobs_on_progress,
                        .progress_ctx = r,
                        .checkpoint = jobs_on_checkpoint,
                        .checkpoint_ctx = r,
                        .cancel = &r->slot->cancel,
                        .checkpoint_due = jobs_checkpoint_due,
                        .parallel = tm ? jobs_parallel : NULL,
                        .parallel_ctx = tm};
    jobs_poll_cancel(r);
    out->st = pinn_train_from(&data, &cfg, &hooks, init, job->checkpoint, job->checkpoint_len,
                              &out->model, &out->rep, out->why, sizeof out->why);
    if (out->st == PINN_EBADRESUME && job->checkpoint) {
        log_event(j->cfg.log, LOG_WARN, "job_checkpoint_unusable", "job=%s action=restart",
                  job->id);
        r->global = r->rate_epoch = 0;
        out->st = pinn_train_from(&data, &cfg, &hooks, init, NULL, 0, &out->model, &out->rep,
                                  out->why, sizeof out->why);
    }
    team_free(tm);
}

/* Record how training ended: succeeded with its model, back in the queue
** (stopped by the shutdown), cancelled by the user, or failed. */
static void jobs_conclude(jobs_train_ctx *r, const sim_result *ref, const jobs_trained *res)
{
    jobs *j = r->slot->owner;
    pthread_mutex_lock(&j->mu);
    int user_cancel = r->slot->user_cancel, stopping = j->stop;
    pthread_mutex_unlock(&j->mu);
    if (r->nhist) jobs_flush(r);
    if (res->st == PINN_OK) {
        jobs_succeed(r, res->model, ref, &res->rep, jobs_since(&r->t_start));
    } else if (res->st == PINN_CANCELLED && stopping && !user_cancel) {
        store_rc rc = store_job_requeue(r->s, r->job->id);
        log_event(j->cfg.log, LOG_INFO, "job_state",
                  "job=%s model=%s state=queued reason=shutdown "
                  "epoch=%ld stored=%d",
                  r->job->id, r->job->model_id, r->global, rc == STORE_OK);
    } else if (res->st == PINN_CANCELLED) {
        jobs_end(r, "cancelled", NULL);
    } else {
        char msg[1200];
        snprintf(msg, sizeof msg, "training %s%s%.1100s", pinn_status_name(res->st),
                 res->why[0] ? ": " : "", res->why);
        jobs_end(r, "failed", msg);
    }
}

/* A warm start's weights: the model the spec's init_from names (an id,
** resolved when the job was accepted) loaded into *init; NULL when the
** spec has none. -1 with why filled when it is gone or does not load. */
static int jobs_init_model(store *s, const spec_training *t, pinn_model **init, char *why,
                           size_t size)
{
    store_model m;
    char msg[256];
    *init = NULL;
    if (!t->init_from[0]) return 0;
    if (store_model_get(s, t->init_from, 1, &m) != STORE_OK) {
        snprintf(why, size, "init_from: the model %s is gone", t->init_from);
        return -1;
    }
    model_status ms =
        m.weights ? model_load(m.weights, m.weights_len, init, msg, sizeof msg) : MODEL_ETRUNCATED;
    store_model_free(&m);
    if (ms == MODEL_OK) return 0;
    snprintf(why, size, "init_from: the model file of %s does not load", t->init_from);
    return -1;
}

/* Run a claimed job to its end (or back to the queue at shutdown). */
static void jobs_run_one(jobs_slot *slot, store *s, const store_job *job)
{
    jobs_train_ctx r;
    spec_training t;
    sim_result ref;
    jobs_trained res;
    memset(&res, 0, sizeof res);
    jobs_ctx_init(&r, slot, s, job);
    log_event(slot->owner->cfg.log, LOG_INFO, "job_state",
              "job=%s model=%s state=running attempt=%d "
              "resume_epoch=%lld",
              job->id, job->model_id, job->attempts, job->checkpoint ? job->checkpoint_epoch : 0LL);
    pinn_model *init = NULL;
    if (jobs_prepare(slot->owner, job, &t, &ref, res.why, sizeof res.why) ||
        jobs_init_model(s, &t, &init, res.why, sizeof res.why)) {
        jobs_end(&r, "failed", res.why);
    } else {
        jobs_train(&r, &t, &ref, init, &res);
        jobs_conclude(&r, &ref, &res);
    }
    pinn_model_free(init);
    pinn_model_free(res.model);
    spec_training_free(&t);
    sim_result_free(&ref);
}

/* ---- workers ------------------------------------------------------------------------ */

static int jobs_pending_find(const jobs *j, const char *id);
static void jobs_pending_drop(jobs *j, int k);
static int jobs_pending_apply(jobs *j, store *s, const jobs_pending *p);

/* The slot takes job id (NULL: it is idle again). */
static void jobs_slot_set(jobs_slot *slot, const char *model_id)
{
    jobs *j = slot->owner;
    pthread_mutex_lock(&j->mu);
    slot->busy = model_id != NULL;
    slot->user_cancel = 0;
    slot->epochs_per_s = 0;
    clock_gettime(CLOCK_MONOTONIC, &slot->since);
    snprintf(slot->model_id, sizeof slot->model_id, "%s", model_id ? model_id : "");
    atomic_store(&slot->cancel, j->stop);
    pthread_mutex_unlock(&j->mu);
}

/* The slot has just claimed job id (its slot set): a cancel kept in memory
** for it (jobs_cancel_later) is its user's cancel from the start. Stored
** now as the running job's flag, which fits and sweeps read to tell a
** cancel from a shutdown (the claim's write worked, so this one should);
** kept for the keeper when it fails, the slot's flag set all the same. */
static void jobs_claimed(jobs_slot *slot, store *s, jobs_kind kind, const char *id)
{
    jobs *j = slot->owner;
    jobs_pending p = {.kind = kind};
    snprintf(p.id, sizeof p.id, "%s", id);
    if (!jobs_cancel_pending(j, id)) return;
    int stored = jobs_pending_apply(j, s, &p); /* running: sets the flag, and the slot's */
    pthread_mutex_lock(&j->mu);
    int k = jobs_pending_find(j, id);
    if (stored && k >= 0) jobs_pending_drop(j, k);
    slot->user_cancel = 1;
    atomic_store(&slot->cancel, 1);
    pthread_mutex_unlock(&j->mu);
}

/* Training yields the CPU to request threads: on Linux a thread has its own
** nice value, and a worker at nice 10 gets the cores only when requests do
** not need them, so predictions keep their latency while a job trains. */
static void jobs_lower_priority(const jobs *j)
{
    pid_t tid = (pid_t)syscall(SYS_gettid);
    if (setpriority(PRIO_PROCESS, (id_t)tid, JOBS_NICE))
        log_event(j->cfg.log, LOG_WARN, "worker_nice_failed", "nice=%d", JOBS_NICE);
}

/* A fit (fit = 1) or a sweep of `runs` runs has just ended in slot: its
** time is what the next one is expected to take, unless it was stopped. */
static void jobs_measured(jobs_slot *slot, double runs, int fit)
{
    jobs *j = slot->owner;
    double sec = jobs_since(&slot->since);
    pthread_mutex_lock(&j->mu);
    if (!atomic_load(&slot->cancel) && sec > 0) {
        if (fit) j->fit_seconds = sec;
        if (!fit && runs > 0) j->sweep_runs_per_s = runs / sec;
    }
    pthread_mutex_unlock(&j->mu);
}

/* A queued fit (fits.c), run in this slot so that jobs_cancel finds it by
** its id. Fits come first: they take seconds, training takes minutes.
** Returns 1 when one ran. */
static int jobs_run_fit(jobs_slot *slot, store *s)
{
    store_fit fit;
    if (store_fit_claim(s, &fit) != STORE_OK) return 0;
    jobs_slot_set(slot, fit.id);
    jobs_claimed(slot, s, JOBS_FIT, fit.id);
    jobs *j = slot->owner;
    int workers = j->cfg.workers > 0 ? j->cfg.workers : 1;
    fits_run(s, &fit, &slot->cancel, &j->cfg.limits, j->cfg.log, j->cfg.train_threads / workers);
    jobs_measured(slot, 0, 1);
    jobs_slot_set(slot, NULL);
    store_fit_free(&fit);
    return 1;
}

/* A queued sweep (sweeps.c), after the fits and before training: its
** share of --train-threads, at the workers' priority. Returns 1 when one
** ran. */
static int jobs_run_sweep(jobs_slot *slot, store *s)
{
    store_sweep w;
    jobs *j = slot->owner;
    int workers = j->cfg.workers > 0 ? j->cfg.workers : 1;
    int width = j->cfg.train_threads / workers;
    if (store_sweep_claim(s, &w) != STORE_OK) return 0;
    jobs_slot_set(slot, w.id);
    jobs_claimed(slot, s, JOBS_SWEEP, w.id);
    sweeps_run_job(s, &w, &slot->cancel, width > 1 ? width : 1, JOBS_NICE, j->cfg.log);
    jobs_measured(slot, (double)w.n_runs, 0);
    jobs_slot_set(slot, NULL);
    store_sweep_free(&w);
    return 1;
}

static void *jobs_worker(void *arg)
{
    jobs_slot *slot = arg;
    jobs *j = slot->owner;
    char err[512];
    jobs_lower_priority(j);
    store *s = store_open(j->cfg.db, err, sizeof err);
    if (!s) {
        log_event(j->cfg.log, LOG_ERROR, "worker_db_failed", "message=\"%s\"", err);
        return NULL;
    }
    for (;;) {
        pthread_mutex_lock(&j->mu);
        int stop = j->stop;
        unsigned long seen = j->pending;
        pthread_mutex_unlock(&j->mu);
        if (stop) break;
        if (jobs_run_fit(slot, s) || jobs_run_sweep(slot, s)) continue;
        store_job job;
        store_rc rc = store_job_claim(s, &job);
        if (rc == STORE_OK) {
            jobs_slot_set(slot, job.model_id);
            jobs_claimed(slot, s, JOBS_MODEL, job.model_id);
            jobs_run_one(slot, s, &job);
            jobs_slot_set(slot, NULL);
            store_job_free(&job);
            continue;
        }
        if (rc != STORE_NOT_FOUND)
            log_event(j->cfg.log, LOG_WARN, "job_claim_failed", "rc=%d", (int)rc);
        /* Idle: wait for a notification (or poll again within a second). */
        struct timespec until;
        clock_gettime(CLOCK_REALTIME, &until);
        until.tv_sec += 1;
        pthread_mutex_lock(&j->mu);
        while (!j->stop && j->pending == seen &&
               pthread_cond_timedwait(&j->cv, &j->mu, &until) == 0) {
        }
        pthread_mutex_unlock(&j->mu);
    }
    store_close(s);
    return NULL;
}

/* ---- cancels kept in memory ---------------------------------------------------------- */

/* Index of the kept cancel of id, or -1; j->mu held. */
static int jobs_pending_find(const jobs *j, const char *id)
{
    for (int k = 0; k < j->ncancels; k++)
        if (!strcmp(j->cancels[k].id, id)) return k;
    return -1;
}

/* Forget kept cancel k; j->mu held. */
static void jobs_pending_drop(jobs *j, int k) { j->cancels[k] = j->cancels[--j->ncancels]; }

/* Try to store one kept cancel on s. Done (1) when stored, or when the job
** has ended or is gone meanwhile; 0 to try again later. */
static int jobs_pending_apply(jobs *j, store *s, const jobs_pending *p)
{
    int now = 0;
    store_rc rc = p->kind == JOBS_FIT     ? store_fit_cancel(s, p->id, &now)
                  : p->kind == JOBS_SWEEP ? store_sweep_cancel(s, p->id, &now)
                                          : store_job_cancel(s, p->id, &now);
    if (rc == STORE_ERROR) guard_note(j->cfg.guard, store_last_fault(s));
    if (rc == STORE_OK && !now) jobs_cancel(j, p->id); /* a worker here runs it already */
    if (rc == STORE_OK)
        log_event(j->cfg.log, LOG_INFO, "job_state", "id=%s state=%s deferred=1", p->id,
                  now ? "cancelled" : "cancel_requested");
    return rc == STORE_OK || rc == STORE_NOT_FOUND || rc == STORE_CONFLICT;
}

/* Apply what is kept on s (opened by the caller); 1 when some are left. */
static int jobs_pending_flush(jobs *j, store *s)
{
    jobs_pending todo[JOBS_CANCELS_MAX];
    pthread_mutex_lock(&j->mu);
    int n = j->ncancels;
    memcpy(todo, j->cancels, (size_t)n * sizeof *todo);
    pthread_mutex_unlock(&j->mu);
    for (int i = 0; i < n; i++) {
        if (!jobs_pending_apply(j, s, &todo[i])) continue;
        pthread_mutex_lock(&j->mu);
        int k = jobs_pending_find(j, todo[i].id);
        if (k >= 0) jobs_pending_drop(j, k);
        pthread_mutex_unlock(&j->mu);
    }
    pthread_mutex_lock(&j->mu);
    int left = j->ncancels;
    pthread_mutex_unlock(&j->mu);
    return left > 0;
}

/* The keeper: while cancels are kept, try to store them every second, on
** a connection of its own (opened when first needed), with or without
** workers. */
static void *jobs_keeper(void *arg)
{
    jobs *j = arg;
    store *s = NULL;
    char err[256];
    for (;;) {
        struct timespec until;
        clock_gettime(CLOCK_REALTIME, &until);
        until.tv_sec += 1;
        pthread_mutex_lock(&j->mu);
        while (!j->stop && j->ncancels == 0 &&
               pthread_cond_timedwait(&j->cv, &j->mu, &until) == 0) {
        }
        int stop = j->stop, n = j->ncancels;
        pthread_mutex_unlock(&j->mu);
        if (stop) break;
        if (!n) continue;
        if (!s && !(s = store_open(j->cfg.db, err, sizeof err))) continue;
        if (jobs_pending_flush(j, s)) {
            struct timespec pause = {1, 0};
            nanosleep(&pause, NULL);
        }
    }
    store_close(s);
    return NULL;
}

int jobs_cancel_later(jobs *j, jobs_kind kind, const char *id)
{
    int kept = 1;
    pthread_mutex_lock(&j->mu);
    if (jobs_pending_find(j, id) < 0) {
        if (j->ncancels < JOBS_CANCELS_MAX) {
            j->cancels[j->ncancels].kind = kind;
            snprintf(j->cancels[j->ncancels].id, sizeof j->cancels[0].id, "%s", id);
            j->ncancels++;
            pthread_cond_broadcast(&j->cv);
        } else {
            kept = 0;
        }
    }
    pthread_mutex_unlock(&j->mu);
    return kept;
}

int jobs_cancel_pending(jobs *j, const char *id)
{
    pthread_mutex_lock(&j->mu);
    int k = jobs_pending_find(j, id);
    pthread_mutex_unlock(&j->mu);
    return k >= 0;
}

/* ---- estimated starts --------------------------------------------------------------- */

/* A number of the progress document, NAN when absent. */
static double jobs_progress_number(const json_t *p, const char *key)
{
    const json_t *v = json_object_get(p, key);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

/* Seconds until the running job it ends (INFINITY when unknown); j->mu held. */
static double jobs_remaining(const jobs *j, const store_queue_item *it)
{
    const jobs_slot *slot = NULL;
    for (int i = 0; i < j->n && !slot; i++)
        if (j->slots[i].busy && !strcmp(j->slots[i].model_id, it->id)) slot = &j->slots[i];
    if (!slot) return INFINITY;
    json_t *p = it->progress ? json_loads(it->progress, 0, NULL) : NULL;
    double epoch = jobs_progress_number(p, "epoch"), frac = jobs_progress_number(p, "fraction");
    json_decref(p);
    double rem = INFINITY;
    if (!strcmp(it->kind, "model") && slot->epochs_per_s > 0 && isfinite(epoch))
        rem = ((double)it->work - epoch) / slot->epochs_per_s;
    else if (frac > 0 && frac <= 1)
        rem = jobs_since(&slot->since) * (1 - frac) / frac;
    return rem > 0 ? rem : 0;
}

/* Seconds the queued job it should take (INFINITY when nothing was
** measured yet); j->mu held. */
static double jobs_duration(const jobs *j, const store_queue_item *it)
{
    double rate = !strcmp(it->kind, "model")   ? j->train_epochs_per_s
                  : !strcmp(it->kind, "sweep") ? j->sweep_runs_per_s
                                               : 0;
    if (!strcmp(it->kind, "fit")) return j->fit_seconds > 0 ? j->fit_seconds : INFINITY;
    return rate > 0 ? (double)it->work / rate : INFINITY;
}

void jobs_estimate(jobs *j, const store_queue_item *items, int n, double *start_s)
{
    double free_at[64] = {0}; /* --workers is at most 64 */
    int w = j->cfg.workers < 64 ? j->cfg.workers : 64, busy = 0;
    pthread_mutex_lock(&j->mu);
    for (int i = 0; i < n; i++) {
        if (strcmp(items[i].state, "queued") != 0) {
            start_s[i] = 0;
            if (busy < w) free_at[busy++] = jobs_remaining(j, &items[i]);
            continue;
        }
        int k = 0;
        for (int m = 1; m < w; m++)
            if (free_at[m] < free_at[k]) k = m;
        if (w == 0 || !isfinite(free_at[k])) {
            start_s[i] = NAN;
            continue;
        }
        start_s[i] = free_at[k];
        free_at[k] += jobs_duration(j, &items[i]);
    }
    pthread_mutex_unlock(&j->mu);
}

jobs *jobs_start(const jobs_config *cfg, char *err, size_t errsize)
{
    char e[512];
    int requeued = 0;
    jobs *j = calloc(1, sizeof *j);
    if (!j ||
        !(j->slots = calloc((size_t)(cfg->workers > 0 ? cfg->workers : 1), sizeof *j->slots))) {
        free(j);
        snprintf(err, errsize, "out of memory");
        return NULL;
    }
    j->cfg = *cfg;
    pthread_mutex_init(&j->mu, NULL);
    pthread_cond_init(&j->cv, NULL);
    store *s = store_open(cfg->db, e, sizeof e);
    if (!s || store_job_requeue_running(s, &requeued) != STORE_OK) {
        snprintf(err, errsize, "cannot requeue interrupted jobs: %s", s ? store_errmsg(s) : e);
        store_close(s);
        jobs_stop(j);
        return NULL;
    }
    store_close(s);
    if (requeued)
        log_event(cfg->log, LOG_INFO, "jobs_requeued", "count=%d reason=interrupted", requeued);
    if (pthread_create(&j->keeper, NULL, jobs_keeper, j)) {
        snprintf(err, errsize, "cannot start the thread that keeps cancels");
        jobs_stop(j);
        return NULL;
    }
    j->keeper_started = 1;
    for (int i = 0; i < cfg->workers; i++) {
        j->slots[i].owner = j;
        atomic_init(&j->slots[i].cancel, 0);
        if (pthread_create(&j->slots[i].thread, NULL, jobs_worker, &j->slots[i])) {
            snprintf(err, errsize, "cannot start worker thread %d", i);
            jobs_stop(j);
            return NULL;
        }
        j->slots[i].started = 1;
        j->n++;
    }
    return j;
}

void jobs_notify(jobs *j)
{
    pthread_mutex_lock(&j->mu);
    j->pending++;
    pthread_cond_broadcast(&j->cv);
    pthread_mutex_unlock(&j->mu);
}

int jobs_cancel(jobs *j, const char *model_id)
{
    int found = 0;
    pthread_mutex_lock(&j->mu);
    for (int i = 0; i < j->n; i++) {
        jobs_slot *slot = &j->slots[i];
        if (slot->busy && !strcmp(slot->model_id, model_id)) {
            slot->user_cancel = 1;
            atomic_store(&slot->cancel, 1);
            found = 1;
        }
    }
    if (found) pthread_cond_broadcast(&j->cv); /* a worker retrying a write wakes (jobs_backoff) */
    pthread_mutex_unlock(&j->mu);
    return found;
}

int jobs_live_info(jobs *j, const char *model_id, jobs_live *out)
{
    int found = 0;
    pthread_mutex_lock(&j->mu);
    for (int i = 0; i < j->n && !found; i++) {
        if (j->slots[i].busy && !strcmp(j->slots[i].model_id, model_id)) {
            out->epochs_per_s = j->slots[i].epochs_per_s;
            found = 1;
        }
    }
    pthread_mutex_unlock(&j->mu);
    return found;
}

void jobs_stop(jobs *j)
{
    if (!j) return;
    pthread_mutex_lock(&j->mu);
    j->stop = 1;
    for (int i = 0; i < j->n; i++) atomic_store(&j->slots[i].cancel, 1);
    pthread_cond_broadcast(&j->cv);
    pthread_mutex_unlock(&j->mu);
    for (int i = 0; i < j->n; i++)
        if (j->slots[i].started) pthread_join(j->slots[i].thread, NULL);
    if (j->keeper_started) pthread_join(j->keeper, NULL);
    if (j->ncancels)
        log_event(j->cfg.log, LOG_WARN, "cancels_forgotten", "count=%d reason=shutdown",
                  j->ncancels);
    pthread_mutex_destroy(&j->mu);
    pthread_cond_destroy(&j->cv);
    free(j->slots);
    free(j);
}

/* The queue as --max-queued-jobs counts it (every kind), and per kind with
** the kinds of GET /v1/jobs. */
static int jobs_write_queue_depth(store *s, FILE *out)
{
    static const char *const kinds[] = {"model", "fit", "sweep"};
    long long n[3];
    char labels[32];
    if (store_queue_kinds(s, kinds, n, 3) != STORE_OK) return -1;
    int rc = metrics_write_sample(out, "pendulumd_queue_depth", "gauge",
                                  "Jobs waiting for a worker: trainings, fits and sweeps.", "",
                                  (double)(n[0] + n[1] + n[2]));
    for (int i = 0; i < 3; i++) {
        snprintf(labels, sizeof labels, "kind=\"%s\"", kinds[i]);
        rc |= metrics_write_sample(out, "pendulumd_queue_depth_by_kind", "gauge",
                                   i ? NULL
                                     : "Jobs waiting for a worker, by kind (model: a training).",
                                   labels, (double)n[i]);
    }
    return rc;
}

int jobs_write_metrics(jobs *j, store *s, FILE *out)
{
    long long counts[5];
    char labels[64];
    int rc = 0;
    double eps = 0;
    if (store_job_counts(s, spec_model_states, counts, 5) != STORE_OK) return -1;
    rc |=
        fprintf(out,
                "# HELP pendulumd_jobs Training jobs by state.\n# TYPE pendulumd_jobs gauge\n") < 0;
    for (int i = 0; i < 5; i++) {
        snprintf(labels, sizeof labels, "state=\"%s\"", spec_model_states[i]);
        rc |= metrics_write_sample(out, "pendulumd_jobs", "gauge", NULL, labels, (double)counts[i]);
    }
    rc |= jobs_write_queue_depth(s, out);
    pthread_mutex_lock(&j->mu);
    int busy = 0;
    for (int i = 0; i < j->n; i++) {
        if (!j->slots[i].busy) continue;
        busy++;
        eps += j->slots[i].epochs_per_s;
    }
    int workers = j->n;
    pthread_mutex_unlock(&j->mu);
    rc |= metrics_write_sample(out, "pendulumd_training_epochs_per_second", "gauge",
                               "Training speed summed over the running jobs.", "", eps);
    rc |= metrics_write_sample(out, "pendulumd_workers", "gauge", "Training worker threads.", "",
                               (double)workers);
    rc |= metrics_write_sample(out, "pendulumd_workers_busy", "gauge",
                               "Workers running a job right now.", "", (double)busy);
    return rc ? -1 : 0;
}
