/*
** api_sweeps.h: /v1/sweeps: many simulations of one base spec at once
** (sweeps.h), as columns of figures, one entry per run. A small sweep
** answers 201 with its columns; a large one (or "async": true) answers 202
** and runs in the worker pool with progress, as fits do. GET as JSON or
** CSV (one row per run), list, cancel, delete, and any run again as a
** simulation document (recomputed from the stored spec: same numbers).
*/
#ifndef API_SWEEPS_H
#define API_SWEEPS_H

#include "http.h"

void api_sweeps_create(http_request *req, http_response *res);
void api_sweeps_get(http_request *req, http_response *res);
void api_sweeps_list(http_request *req, http_response *res);
void api_sweeps_cancel(http_request *req, http_response *res);
void api_sweeps_delete(http_request *req, http_response *res);
/* GET /v1/sweeps/{id}/runs/{i}: run i as a simulation document (JSON,
** summary or CSV as GET /v1/simulations/{id}), with "sweep_id", "run" and
** "values" (the varied fields). */
void api_sweeps_run(http_request *req, http_response *res);

#endif
