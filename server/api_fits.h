/*
** api_fits.h: /v1/fits: queue least-squares fits of the model's parameters
** to stored (or inline) datasets, follow them, read their estimates, cancel
** and delete them. A fit is a job of the worker pool (fits.h); its document
** carries status, progress (iteration, cost) and, once it succeeded, the
** result document of fits.h, the best-fit simulation's id, and with
** ?residuals=true the residual arrays.
*/
#ifndef API_FITS_H
#define API_FITS_H

#include "http.h"

void api_fits_create(http_request *req, http_response *res);
void api_fits_get(http_request *req, http_response *res);
void api_fits_list(http_request *req, http_response *res);
void api_fits_delete(http_request *req, http_response *res);
void api_fits_cancel(http_request *req, http_response *res);

#endif
