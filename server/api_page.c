/*
** api_page.c: list pages in and out (see api_page.h).
*/
#include "api_page.h"

#include "serve.h"

int api_page_or_reply(const http_request *req, int *limit, long long *before, http_response *res)
{
    spec_errors err = {0};
    spec_status st =
        spec_parse_page(http_query(req, "limit"), http_query(req, "cursor"), limit, before, &err);
    if (st == SPEC_OK) return 0;
    serve_spec_error(res, st, &err);
    return -1;
}

void api_page_reply(http_response *res, json_t *items, int more, long long last_seq)
{
    char cur[32];
    if (more) spec_format_cursor(last_seq, cur, sizeof cur);
    http_reply_json(res, 200,
                    json_pack("{s:o, s:o}", "items", items, "next_cursor",
                              more ? json_string(cur) : json_null()));
}
