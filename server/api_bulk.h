/*
** api_bulk.h: DELETE on a list (/v1/simulations, /v1/models, /v1/sweeps,
** /v1/datasets, /v1/fits): every row the list's filters keep, each
** through the resource's own single DELETE, so a bulk delete follows the
** same cascade rules, stops the same workers and unloads the same caches.
**
**   DELETE /v1/simulations?tag=scratch[&cascade=true][&dry_run=true]
**   -> 200 {"dry_run": false, "matched": 3, "deleted_count": 2,
**           "deleted": ["sim_...", ...], "refused_count": 1,
**           "refused": [{"id": "sim_...", "status": 409, "detail": "..."}],
**           "more": false}
**
** At least one filter (?tag=, ?status=, ?name_prefix=, ?created_after=,
** ?created_before=, as the list takes them) is required: no filter is a
** 422, never "delete everything". At most API_BULK_MAX rows go in one
** request (newest first); "more" says that others matched, and a client
** repeats while it is true and something was deleted. ?dry_run=true
** deletes nothing and answers what would go and what would be refused.
** DELETE needs the admin scope (http.h), as a single DELETE does.
*/
#ifndef API_BULK_H
#define API_BULK_H

#include "http.h"

/* Most rows one bulk delete walks: a bounded request, whatever matched. */
#define API_BULK_MAX 1000

void api_simulations_delete_many(http_request *req, http_response *res);
void api_models_delete_many(http_request *req, http_response *res);
void api_datasets_delete_many(http_request *req, http_response *res);
void api_fits_delete_many(http_request *req, http_response *res);
void api_sweeps_delete_many(http_request *req, http_response *res);

#endif
