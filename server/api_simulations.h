/*
** api_simulations.h: /v1/simulations: run RK45 now, store the result, read
** it back as JSON (full or summary) or CSV, list, delete.
**
** A simulation's document is rendered by one function from the same
** numbers: on POST from the run itself, on GET from the row that stores
** it exactly (float64 BLOBs, the spec as text that parses back to the same
** spec), so the body a client got with its 201 is byte for byte what a
** later GET returns, across restarts.
*/
#ifndef API_SIMULATIONS_H
#define API_SIMULATIONS_H

#include "http.h"
#include "store.h"

void api_simulations_create(http_request *req, http_response *res);
void api_simulations_get(http_request *req, http_response *res);
void api_simulations_list(http_request *req, http_response *res);
void api_simulations_delete(http_request *req, http_response *res);
/* GET /v1/simulations/{id}/events: the stored events as JSON, or as one
** long CSV table (?format=csv or Accept: text/csv; render_sim_events_csv). */
void api_simulations_events(http_request *req, http_response *res);

/* A stored simulation back into the spec and result it came from (for the
** models side: training data and references). sim_spec_free and
** sim_result_free them; returns 0, or -1 when the stored spec does not
** parse (corruption). r needs its arrays (store_sim_get with arrays). The
** arrays of r are copied. */
int api_simulation_restore(const store_sim *r, sim_spec *spec, sim_result *res);

#endif
