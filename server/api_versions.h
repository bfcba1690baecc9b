/*
** api_versions.h: versions and aliases of a model name.
**
** A name addresses a line of versions (each its own model row, id, job
** and weights): POST /v1/models/{name}/versions trains the next one, GET
** lists them newest first with what changed in the spec against the one
** before; aliases ("production") point at one version and are set with
** PUT /v1/models/{name}/aliases/{alias} {"version": N}. Everywhere a model
** id goes, "name@3" and "name@production" address a version too.
*/
#ifndef API_VERSIONS_H
#define API_VERSIONS_H

#include <jansson.h>

#include "http.h"

void api_versions_create(http_request *req, http_response *res);
void api_versions_list(http_request *req, http_response *res);
void api_aliases_list(http_request *req, http_response *res);
void api_aliases_get(http_request *req, http_response *res);
void api_aliases_put(http_request *req, http_response *res);
void api_aliases_delete(http_request *req, http_response *res);

/* The differences of spec b against spec a (either may be NULL) as
** [{"field": "training.lr", "from": ..., "to": ...}, ...], by dotted path
** (arrays by index), in a's order then b's new fields; "from" or "to" is
** null where a side lacks the field. A new reference. */
json_t *api_versions_spec_diff(const json_t *a, const json_t *b);

#endif
