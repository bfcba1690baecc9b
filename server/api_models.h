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

/* The loaded, succeeded model called id_or_name, pinned in the cache
** (cache_release it); id receives its id (STORE_ID_MAX bytes). On failure
** res holds the error (404, 409 not trained yet, 500), as an Open
** Inference Protocol error when oip, and NULL is returned. */
cache_entry *api_models_acquire(void *app, const char *id_or_name, int oip, char *id,
                                http_response *res);

/* Forget a model that is going away: cancel its job if running here and
** evict it from the cache (DELETE of a model or a cascading simulation). */
void api_models_forget(void *app, const char *model_id);

#endif
