/*
** api_datasets.h: /v1/datasets: measured runs (sensor logs) uploaded as JSON
** or CSV, read back as JSON or CSV, listed and deleted. Validation is
** spec_parse_dataset / spec_parse_dataset_csv; the samples are stored as
** float64 BLOBs (NaN for a missing sample), as trajectories are.
*/
#ifndef API_DATASETS_H
#define API_DATASETS_H

#include "http.h"

void api_datasets_create(http_request *req, http_response *res);
void api_datasets_get(http_request *req, http_response *res);
void api_datasets_list(http_request *req, http_response *res);
void api_datasets_delete(http_request *req, http_response *res);

/* Store dataset d (validated) and fill id (STORE_ID_MAX bytes); returns 0,
** or -1 with res filled (500, 503). Used by POST /v1/fits for an inline
** dataset too. */
int api_dataset_store_or_reply(http_request *req, const spec_dataset *d, char *id,
                               http_response *res);

#endif
