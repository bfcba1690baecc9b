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

#include "cache.h"
#include "http.h"
#include "store.h"

void api_models_create(http_request *req, http_response *res);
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

/* The model's state at t[n] (4 columns of n, malloc'd: free it); or NULL
** with a 500 in the request's protocol in res. */
double *api_models_predict_or_reply(http_request *req, const pinn_model *pm, const double *t,
                                    size_t n, http_response *res);

/* Reply to a failed store lookup of the route's model in the request's
** protocol: 404 naming it, then serve_store_error on /v1, and a 503 Open
** Inference Protocol error on /v2 (whose clients know no problem
** documents). */
void api_models_reply_lookup_error(http_request *req, http_response *res, store_rc rc);

/* Forget a model that is going away: cancel its job if running here and
** evict it from the cache (DELETE of a model or a cascading simulation). */
void api_models_forget(void *app, const char *model_id);

#endif
