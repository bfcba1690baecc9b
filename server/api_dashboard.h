/*
** api_dashboard.h: the lab dashboard's static files, from the table of
** embedded files (embed.h): GET / is client/dashboard/index.html, GET
** /dashboard/{file} any other embedded client/dashboard/{file} (the page's
** script and style, uPlot, the standard cases). Both are open (no token):
** the page holds no data and asks for the token itself.
*/
#ifndef API_DASHBOARD_H
#define API_DASHBOARD_H

#include "http.h"

void api_dashboard_index(http_request *req, http_response *res);
void api_dashboard_file(http_request *req, http_response *res);

/* The Content-Type for a file name, by its extension (a static string). */
const char *api_dashboard_content_type(const char *name);

#endif
