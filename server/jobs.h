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

typedef struct jobs_config {
    const char *db;      /* database path (each worker opens its connection) */
    int workers;         /* threads; 0 = accept jobs but never run them */
    int blas_threads;    /* BLAS threads of a one-window run (process-wide, set by serve) */
    int train_threads;   /* cores for training in all (>= 1): each job trains up to
                            max(1, train_threads / workers) windows side by side */
    double checkpoint_s; /* seconds of training between checkpoints */
    spec_limits limits;  /* to re-read stored specs */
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
