/*
** api_compare.h: many models side by side.
**
** POST /v1/comparisons {"models": [...], "against": ...} predicts every
** model on one grid and measures each against one reference: the RK run of
** the first model's training simulation ("reference"), of a stored
** simulation ("sim_..."), or a measured dataset ("ds_...", on its own
** times, over the samples it has). The answer is one metrics table (MAE,
** RMSE, max abs, relative L2 per component, training time, epochs,
** parameter count) and the trajectories; ?format=csv (or Accept: text/csv)
** gives the table as CSV, and ?format=csv&part=trajectories the overlaid
** trajectories. GET /v1/models?view=compare turns a (filtered) model list
** into the compare table of MLflow: the hyperparameters that differ
** between the rows, next to each model's errors and time, sortable.
*/
#ifndef API_COMPARE_H
#define API_COMPARE_H

#include "http.h"
#include "spec.h"
#include "store.h"

void api_comparisons_create(http_request *req, http_response *res);

/* ?view=list|compare of GET /v1/models into *compare; -1 with err filled. */
int api_compare_view_of(const http_request *req, int *compare, spec_errors *err);

/* Reply with the compare table of rows[n] (a page of the list; more: an
** older page exists), sorted by ?sort= (a field, "-" first for
** descending: metrics.rmse.theta, training_seconds, epochs, version,
** created_at, name, params.<field>; nulls last; default the list's order);
** csv: as CSV, one row per model (columns in docs/API.md). */
void api_compare_view(http_request *req, const store_model *rows, int n, int more, int csv,
                      http_response *res);

#endif
