/*
** jobs.h: the training worker pool.
**
** The queue is the jobs table: POST /v1/models inserts a queued job and
** calls jobs_notify; each of a fixed number of worker threads takes the
** oldest queued job (store_job_claim), runs the RK45 reference and
** pinn_train with its own SQLite connection, and writes progress, the loss
** history, checkpoints and the outcome back. Because nothing lives only in
** memory, a job accepted with 202 survives a crash: jobs_start puts jobs
** left running back in the queue, and a claimed job resumes from its last
** checkpoint (saved at least every --checkpoint-interval seconds of
** training, and at shutdown).
**
** Cancellation (jobs_cancel) sets the job's flag that pinn_train checks
** every epoch. Shutdown (jobs_stop) sets every running job's flag, lets it
** write a final checkpoint, puts it back in the queue and joins the
** threads. A failing job (diverged loss, bad reference, bad spec) ends
** `failed` with its message; nothing a job does can stop the daemon. A
** result the database cannot take (a full disk) is kept and its write
** retried with backoff: the job stays with its worker, and a cancel still
** ends it.
*/
#ifndef JOBS_H
#define JOBS_H

#include <stdio.h>

#include "guard.h"
#include "log.h"
#include "spec.h"
#include "store.h"

typedef struct jobs jobs;

/* The kinds of job the workers run (trainings are known by their model). */
typedef enum { JOBS_MODEL, JOBS_FIT, JOBS_SWEEP } jobs_kind;

typedef struct jobs_config {
    const char *db;       /* database path (each worker opens its connection) */
    int workers;          /* threads; 0 = accept jobs but never run them */
    int blas_threads;     /* BLAS threads of a one-window run (process-wide, set by serve) */
    int train_threads;    /* cores for training in all (>= 1): each job trains up to
                             max(1, train_threads / workers) windows side by side */
    double checkpoint_s;  /* seconds of training between checkpoints */
    double store_retry_s; /* how long a result that cannot be stored is retried (> 0) */
    spec_limits limits;   /* to re-read stored specs */
    const logger *log;
    guard *guard; /* disk faults of the workers' writes are noted here */
} jobs_config;

/* Requeue jobs interrupted by a crash and start the workers. NULL + err. */
jobs *jobs_start(const jobs_config *cfg, char *err, size_t errsize);

/* A job was queued: wake an idle worker. */
void jobs_notify(jobs *j);

/* Flag the running job of this model (if a worker here runs it) so that
** it stops at the next epoch and ends `cancelled`. Returns 1 when found. */
int jobs_cancel(jobs *j, const char *model_id);

/* The database could not take the cancel of a queued job (a full disk, a
** failing write): keep it in memory. A thread of the pool applies it as
** soon as a write works (it tries every second), and a worker that claims
** the job before then stops it before its first step: it ends cancelled. A
** restart before then forgets it (the job runs). Returns 1 when kept, 0
** when 256 cancels wait already. */
int jobs_cancel_later(jobs *j, jobs_kind kind, const char *id);

/* 1 when a kept cancel of this job (a model, fit or sweep id) waits. */
int jobs_cancel_pending(jobs *j, const char *id);

/* Estimated starts of the jobs items[n] (store_queue_list's order:
** running, then queued as the workers will claim them), in seconds from
** now, into start_s[n]: 0 for a running job; for a queued one, when a
** worker would be free if each running job ends when its progress says
** (a training: its epochs left at its live epochs/s; a sweep or fit: the
** time its worker has run it over the fraction done) and each queued one
** ahead takes what was measured last here (a training's epochs at the
** last training rate, a sweep's runs at the last sweep's runs/s, a fit as
** long as the last fit). NAN when something ahead is unknown (nothing
** measured yet, no progress, no workers). */
void jobs_estimate(jobs *j, const store_queue_item *items, int n, double *start_s);

/* Live figures of a running job (fresher than the database). */
typedef struct jobs_live {
    double epochs_per_s;
} jobs_live;

/* 1 and *out filled when a worker here runs this model's job. */
int jobs_live_info(jobs *j, const char *model_id, jobs_live *out);

/* Stop: running jobs checkpoint and go back to the queue; joins the
** threads and frees j (NULL is fine). */
void jobs_stop(jobs *j);

/* Gauges: jobs by state, queue depth, training epochs/s (Prometheus). */
int jobs_write_metrics(jobs *j, store *s, FILE *out);

#endif
