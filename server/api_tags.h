/*
** api_tags.h: tags and notes on simulations, models, datasets, fits and
** sweeps:
** PATCH {"tags": [...], "notes": "..."} on each, the two fields in every
** document, and the filters every list shares (?tag= repeatable, ?status,
** ?name_prefix, ?created_after, ?created_before; spec_parse_filter says
** which list takes which).
*/
#ifndef API_TAGS_H
#define API_TAGS_H

#include <jansson.h>

#include "http.h"
#include "store.h"

/* Set "tags" (a list) and "notes" (text or null) of row id of table t
** into doc (tags [] and notes null when the row has none or cannot be
** read: a document never lacks them). */
void api_tags_add(http_request *req, store_table t, const char *id, json_t *doc);

/* The list filters of req that a list of kind allowed (SPEC_FILTER_*)
** takes, into *f (spec_filter_free it) and *sf (borrows f); or -1 with a
** 422 naming the filter in res. */
int api_tags_filter_or_reply(http_request *req, int allowed, spec_filter *f, store_filter *sf,
                             http_response *res);

/* PATCH handlers: set tags and/or notes, reply with the resource's GET
** document. Models take any model reference (name, name@3, ...). */
void api_simulations_patch(http_request *req, http_response *res);
void api_models_patch(http_request *req, http_response *res);
void api_datasets_patch(http_request *req, http_response *res);
void api_fits_patch(http_request *req, http_response *res);
void api_sweeps_patch(http_request *req, http_response *res);

#endif
