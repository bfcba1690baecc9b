/*
** api_meta.h: the endpoints about the service itself: GET /healthz
** (liveness: the process answers), GET /readyz (the database answers, its
** schema is current, the daemon is not draining), GET /metrics
** (Prometheus text), GET /openapi.json (the embedded OpenAPI document)
** and GET /v1/whoami (what the request's token may do).
*/
#ifndef API_META_H
#define API_META_H

#include "http.h"

void api_meta_healthz(http_request *req, http_response *res);
void api_meta_readyz(http_request *req, http_response *res);
void api_meta_metrics(http_request *req, http_response *res);
void api_meta_openapi(http_request *req, http_response *res);
/* {"scope": "read"|"write"|"admin", "auth": whether tokens are required}:
** what a client (the dashboard) may offer its user. */
void api_meta_whoami(http_request *req, http_response *res);

/* 1 when the daemon can take work: database reachable, schema current,
** its file in place and writable (guard_ready), not draining. Shared with
** GET /v2/health/ready. */
int api_meta_ready(http_request *req);

#endif
