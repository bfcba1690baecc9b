/*
** api_models.h: /v1/models: queue training jobs, follow them, and use the
** trained models (predict, compare with RK45, export, import).
**
** A model is addressed by its id or its name everywhere. Its document
** carries status, a progress object (phase, epoch, epochs_total, fraction,
** epochs_per_s, eta_s), the latest losses, metrics and timings when it
** succeeded, the error when it failed, and its job.
*/
#ifndef API_MODELS_H
#define API_MODELS_H

#include <stdio.h>

#include "cache.h"
#include "serve.h"
#include "http.h"
#include "store.h"

void api_models_create(http_request *req, http_response *res);
/* POST /v1/models (version_of NULL: version 1 of a new name, 409 when the
** name is taken) or POST /v1/models/{name}/versions (the next version of
** version_of, 404 when it has none); 202 with the model document. */
void api_models_submit(http_request *req, const char *version_of, http_response *res);
/* The document of model m as GET shows it: status, progress, job, spec,
** version, aliases, init_from, tags and notes (NULL on no memory). */
json_t *api_models_document(http_request *req, const store_model *m);
void api_models_get(http_request *req, http_response *res);
void api_models_list(http_request *req, http_response *res);
void api_models_delete(http_request *req, http_response *res);
void api_models_history(http_request *req, http_response *res);
void api_models_cancel(http_request *req, http_response *res);
void api_models_predict(http_request *req, http_response *res);
void api_models_compare(http_request *req, http_response *res);
void api_models_export(http_request *req, http_response *res);
void api_models_import(http_request *req, http_response *res);

/* The loaded, succeeded model named by the route ({id} or {name}: an id or
** a name), pinned in the cache (cache_release it); id receives its id
** (STORE_ID_MAX bytes). A cached model asked for by id costs no database
** call; otherwise the request's connection is given back (api_db_done)
** before returning, since the caller goes on to compute. On failure res
** holds the error in the request's protocol (404, 409 not trained yet,
** 500, 503) and NULL is returned. */
cache_entry *api_models_acquire_or_reply(http_request *req, char *id, http_response *res);

/* api_models_acquire_or_reply of model reference ref (any of
** store_model_resolve's forms); *version (may be NULL) receives its
** version number (asking for it always reads the row). */
cache_entry *api_models_acquire_ref_or_reply(http_request *req, const char *ref, char *id,
                                             http_response *res, int *version);

/* The model a prediction runs on: a succeeded one pinned in the cache,
** or, while a job trains (running, or queued with a checkpoint), the
** windows it has finished, loaded from the job's last checkpoint. */
typedef struct api_models_use {
    cache_entry *e;        /* the succeeded model, pinned; or NULL */
    pinn_model *partial;   /* owned: the finished windows of a model in training; or NULL */
    char id[STORE_ID_MAX]; /* the model's id */
    int version;           /* its version (when asked for) */
    double span[2];        /* the span it answers for: trained, or its finished windows' */
} api_models_use;

/* api_models_acquire_ref_or_reply that, for a model in training, answers
** with its finished windows instead of 409 (a 409 says so when none has
** finished, or no checkpoint holds one yet). want_version: read the row
** for u->version. 0, or -1 with res filled in the request's protocol. */
int api_models_use_or_reply(http_request *req, const char *ref, int want_version, api_models_use *u,
                            http_response *res);
const pinn_model *api_models_use_model(const api_models_use *u);
void api_models_use_release(serve_app *app, api_models_use *u);

/* The model's state at t[n] (4 columns of n, malloc'd: free it); or NULL
** with a 500 in the request's protocol in res. */
double *api_models_predict_or_reply(http_request *req, const pinn_model *pm, const double *t,
                                    size_t n, http_response *res);

/* Reply with the CSV that f, an open_memstream of *buf and *len, holds
** (closed here; bad: a write failed, then a 500), as a download named
** id + suffix + ".csv". f may be NULL (a 500). */
void api_models_reply_csv(FILE *f, char **buf, size_t *len, int bad, const char *id,
                          const char *suffix, http_response *res);

/* Reply to a failed store lookup of the route's model in the request's
** protocol: 404 naming it, then serve_store_error on /v1, and a 503 Open
** Inference Protocol error on /v2 (whose clients know no problem
** documents). */
void api_models_reply_lookup_error(http_request *req, http_response *res, store_rc rc);

/* The reference simulation of model m (its training simulation; for an
** imported model one built from its file pm) into *out (sim_spec_free
** it); -1 when it has no usable span. */
int api_models_reference_spec(serve_app *app, const store_model *m, const pinn_model *pm,
                              sim_spec *out);

/* Forget a model that is going away: cancel its job if running here and
** evict it from the cache (DELETE of a model or a cascading simulation). */
void api_models_forget(void *app, const char *model_id);

#endif
