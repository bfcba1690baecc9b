/*
** api_page.h: the two halves every list handler shares: ?limit and
** ?cursor in (spec_parse_page), {"items": [...], "next_cursor": ...} out.
*/
#ifndef API_PAGE_H
#define API_PAGE_H

#include <jansson.h>

#include "http.h"

/* The page asked for into *limit and *before; or -1 with a 422 in res. */
int api_page_or_reply(const http_request *req, int *limit, long long *before, http_response *res);

/* Reply 200 {"items": items (taken), "next_cursor": the cursor after
** last_seq when more, else null}. */
void api_page_reply(http_response *res, json_t *items, int more, long long last_seq);

#endif
