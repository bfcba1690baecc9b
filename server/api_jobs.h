/*
** api_jobs.h: the job queue as clients see it. Trainings, fits and sweeps
** wait in one queue of the worker pool (jobs.h); GET /v1/jobs lists the
** running and queued ones with their place and an estimated start, and a
** queued model, fit or sweep says the same about itself. Also the cancel
** that the database cannot take (a full disk): kept in memory by the
** pool, answered 202 all the same.
*/
#ifndef API_JOBS_H
#define API_JOBS_H

#include <jansson.h>

#include "http.h"
#include "jobs.h"
#include "store.h"

/* GET /v1/jobs: the running jobs, then the queued ones in the order the
** workers will take them; ?limit and ?cursor as every list. */
void api_jobs_list(http_request *req, http_response *res);

/* Add to doc (the document of job id: a model, fit or sweep, in state
** status) "queue_position" (1 = next) and "estimated_start" (RFC 3339)
** with "estimated_start_in_s": numbers while it is queued and they are
** known, null otherwise; and job.cancel_requested = true while a cancel of
** it is kept in memory. doc is borrowed; NULL does nothing. */
void api_jobs_annotate(http_request *req, json_t *doc, const char *id, const char *status);

/* A cancel of job id failed in the database with rc: when rc is a write
** that failed (STORE_ERROR, STORE_BUSY), keep the cancel in memory
** (jobs_cancel_later) and return 1: the caller answers 202 as for any
** cancel. 0 otherwise (the caller answers the error). */
int api_jobs_cancel_kept(http_request *req, jobs_kind kind, const char *id, store_rc rc);

#endif
