/*
** api_oip.h: the Open Inference Protocol v2 (KServe / Triton) over HTTP
** with JSON tensors, so that existing inference clients work unchanged:
** server metadata and health, model metadata and readiness, and infer.
** {name} is a model's id, name or name@version (the name alone: its newest
** succeeded version); /v2/models/{name}/versions/{v}/... address version v
** (or an alias). /v2/models/{name} lists the succeeded versions it serves.
** The one input is "t" (FP64, [-1, 1]),
** the one output "state" (FP64, [-1, 4]: x, theta, v, omega per row).
** Errors are application/json {"error": "..."} as the protocol says.
*/
#ifndef API_OIP_H
#define API_OIP_H

#include "http.h"

void api_oip_server(http_request *req, http_response *res);
void api_oip_live(http_request *req, http_response *res);
void api_oip_ready(http_request *req, http_response *res);
void api_oip_model(http_request *req, http_response *res);
void api_oip_model_ready(http_request *req, http_response *res);
void api_oip_infer(http_request *req, http_response *res);

#endif
