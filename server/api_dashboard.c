/*
** api_dashboard.c: the dashboard's static files (see api_dashboard.h).
**
** Only names present in the embedded table can be served, and the lookup
** is an exact string match under "client/dashboard/", so no request path
** can reach anything else (".." is just a name that is not there). Each
** reply carries a strong ETag of its bytes and "Cache-Control: no-cache":
** browsers revalidate, and a rebuilt daemon is picked up at once while an
** unchanged file costs a 304.
*/
#include "api_dashboard.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "embed.h"

#define API_DASHBOARD_PREFIX "client/dashboard/"

/* The page loads only its own files; uPlot sets element styles. */
#define API_DASHBOARD_CSP                                                                          \
    "default-src 'none'; script-src 'self'; style-src 'self' 'unsafe-inline'; "                    \
    "img-src 'self' data:; connect-src 'self'; font-src 'self'; base-uri 'none'; "                 \
    "form-action 'none'; frame-ancestors 'none'"
_Static_assert(sizeof API_DASHBOARD_CSP <= sizeof((http_response *)0)->header_value[0],
               "the CSP must fit a response header");

const char *api_dashboard_content_type(const char *name)
{
    static const struct {
        const char *ext, *type;
    } types[] = {
        {".html", "text/html; charset=utf-8"},
        {".js", "text/javascript; charset=utf-8"},
        {".css", "text/css; charset=utf-8"},
        {".json", "application/json"},
        {".svg", "image/svg+xml"},
        {".png", "image/png"},
        {".ico", "image/x-icon"},
        {".map", "application/json"},
    };
    const char *dot = strrchr(name, '.');
    for (size_t i = 0; dot && i < sizeof types / sizeof types[0]; i++)
        if (!strcmp(dot, types[i].ext)) return types[i].type;
    return "application/octet-stream";
}

/* FNV-1a 64 of the bytes, as a quoted strong ETag. */
static void api_dashboard_etag(const embed_file *f, char *out, size_t size)
{
    uint64_t h = 1469598103934665603ULL;
    for (size_t i = 0; i < f->len; i++) h = (h ^ f->data[i]) * 1099511628211ULL;
    snprintf(out, size, "\"%016llx-%zx\"", (unsigned long long)h, f->len);
}

static void api_dashboard_send(http_request *req, http_response *res, const char *file)
{
    char name[HTTP_PARAM_MAX + sizeof API_DASHBOARD_PREFIX], etag[48];
    snprintf(name, sizeof name, "%s%s", API_DASHBOARD_PREFIX, file);
    const embed_file *f = embed_find(name);
    if (!f) {
        http_problem(res, 404, "no such dashboard file", NULL);
        return;
    }
    api_dashboard_etag(f, etag, sizeof etag);
    const char *inm = http_header(req, "If-None-Match");
    int fresh = inm && strstr(inm, etag);
    char *body = fresh ? strdup("") : malloc(f->len + 1);
    if (!body) {
        http_problem(res, 500, "out of memory", NULL);
        return;
    }
    if (!fresh) memcpy(body, f->data, f->len + 1);
    http_reply_body(res, fresh ? 304 : 200, fresh ? NULL : api_dashboard_content_type(name), body,
                    fresh ? 0 : f->len);
    http_set_header(res, "ETag", etag);
    http_set_header(res, "Cache-Control", "no-cache");
    http_set_header(res, "X-Content-Type-Options", "nosniff");
    if (!fresh && strstr(name, ".html"))
        http_set_header(res, "Content-Security-Policy", API_DASHBOARD_CSP);
}

void api_dashboard_index(http_request *req, http_response *res)
{
    api_dashboard_send(req, res, "index.html");
}

void api_dashboard_file(http_request *req, http_response *res)
{
    api_dashboard_send(req, res, req->param[0]);
}
