/*
** http.c: libmicrohttpd glue (see http.h).
**
** libmicrohttpd calls the access handler several times per request: once
** with the headers (no body yet), then once per chunk of body, then once
** with nothing left. Everything that can be decided from the headers
** (route, method, auth, content type, declared length) is decided on the
** first call, and a refusal is queued right there: the client that sent
** "Expect: 100-continue" never gets its 100 and never sends the body. A
** chunked upload stops being buffered as soon as the running total passes
** the cap (see http_on_request).
*/
#include "http.h"

#include "jtext.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <microhttpd.h>
#include <netdb.h>
#include <netinet/in.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

struct http_server {
    http_config cfg;
    char *token;
    struct MHD_Daemon *d;
    MHD_socket quiesced; /* listen socket returned by MHD_quiesce_daemon */
    atomic_int inflight;
};

/* Per-request state, from the first call to the completion callback. */
typedef struct http_ctx {
    struct timespec start;
    int route;      /* matched route, -1 when none */
    int status;     /* status queued */
    int responded;  /* a response is queued: ignore further body */
    int too_large;  /* the body passed the cap: dropping the rest */
    size_t dropped; /* bytes dropped since */
    http_request req;
    char *buf;
    size_t len, cap;
    size_t bytes_out;
    char method[16];
    char path[256];
} http_ctx;

/* ---- helpers for handlers -------------------------------------------------- */

const char *http_query(const http_request *req, const char *key)
{
    return MHD_lookup_connection_value(req->conn, MHD_GET_ARGUMENT_KIND, key);
}

const char *http_header(const http_request *req, const char *key)
{
    return MHD_lookup_connection_value(req->conn, MHD_HEADER_KIND, key);
}

void http_set_header(http_response *res, const char *name, const char *value)
{
    if (res->nheaders >= HTTP_MAX_HEADERS) return;
    snprintf(res->header_name[res->nheaders], sizeof res->header_name[0], "%s", name);
    snprintf(res->header_value[res->nheaders], sizeof res->header_value[0], "%s", value);
    res->nheaders++;
}

void http_reply_body(http_response *res, int status, const char *content_type, char *body,
                     size_t len)
{
    free(res->body);
    res->status = status;
    res->content_type = content_type;
    res->body = body;
    res->len = len;
}

static void http_reply_oom(http_response *res)
{
    static const char oom[] = "{\"type\":\"about:blank\",\"title\":\"Internal Server Error\","
                              "\"status\":500,\"detail\":\"out of memory\"}";
    char *b = strdup(oom);
    http_reply_body(res, 500, "application/problem+json", b, b ? strlen(b) : 0);
}

void http_reply_json(http_response *res, int status, json_t *doc)
{
    size_t len = 0;
    char *s = jtext_dumps(doc, &len);
    json_decref(doc);
    if (!s) {
        http_reply_oom(res);
        return;
    }
    http_reply_body(res, status, "application/json", s, len);
}

const char *http_status_title(int status)
{
    switch (status) {
    case 200: return "OK";
    case 201: return "Created";
    case 202: return "Accepted";
    case 204: return "No Content";
    case 400: return "Bad Request";
    case 401: return "Unauthorized";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    case 409: return "Conflict";
    case 413: return "Content Too Large";
    case 415: return "Unsupported Media Type";
    case 422: return "Unprocessable Content";
    case 500: return "Internal Server Error";
    case 503: return "Service Unavailable";
    default: return "Error";
    }
}

void http_problem(http_response *res, int status, const char *detail, const spec_errors *errs)
{
    json_t *doc =
        json_pack("{s:s, s:s, s:i, s:s}", "type", "about:blank", "title", http_status_title(status),
                  "status", status, "detail", detail ? detail : http_status_title(status));
    if (doc && errs && errs->n) {
        json_t *list = json_array();
        for (int i = 0; i < errs->n; i++)
            json_array_append_new(list, json_pack("{s:s, s:s}", "field", errs->e[i].field,
                                                  "message", errs->e[i].message));
        json_object_set_new(doc, "errors", list);
        if (errs->truncated) json_object_set_new(doc, "errors_truncated", json_true());
    }
    size_t len = 0;
    char *s = jtext_dumps(doc, &len);
    json_decref(doc);
    if (!s) {
        http_reply_oom(res);
        return;
    }
    http_reply_body(res, status, "application/problem+json", s, len);
}

void http_oip_error(http_response *res, int status, const char *msg)
{
    http_reply_json(res, status, json_pack("{s:s}", "error", msg));
}

/* ---- routing ------------------------------------------------------------------ */

/* Does path match pattern? Placeholders go to params. */
static int http_match(const char *pattern, const char *path, char (*params)[HTTP_PARAM_MAX])
{
    int np = 0;
    const char *p = pattern, *u = path;
    while (*p && *u) {
        if (*p != '/' || *u != '/') return 0;
        p++, u++;
        const char *pe = strchr(p, '/'), *ue = strchr(u, '/');
        size_t pl = pe ? (size_t)(pe - p) : strlen(p), ul = ue ? (size_t)(ue - u) : strlen(u);
        if (p[0] == '{') {
            if (ul == 0 || ul >= HTTP_PARAM_MAX || np >= HTTP_MAX_PARAMS) return 0;
            if (params) memcpy(params[np], u, ul), params[np][ul] = '\0';
            np++;
        } else if (pl != ul || memcmp(p, u, pl) != 0) {
            return 0;
        }
        p += pl, u += ul;
    }
    return *p == '\0' && *u == '\0';
}

static int http_is_oip(const char *path)
{
    return !strncmp(path, "/v2", 3) && (path[3] == '\0' || path[3] == '/');
}

int http_oip_request(const http_request *req) { return http_is_oip(req->path); }

void http_error(http_response *res, const http_request *req, int status, const char *detail)
{
    if (http_oip_request(req))
        http_oip_error(res, status, detail);
    else
        http_problem(res, status, detail, NULL);
}

void *http_lend(http_request *req, void *item, void (*give_back)(void *app, void *item))
{
    req->loan = item;
    req->give_back = give_back;
    return item;
}

void *http_loan(const http_request *req) { return req->loan; }

void http_give_back(http_request *req)
{
    if (!req->loan) return;
    req->give_back(req->app, req->loan);
    req->loan = NULL;
}

/* Constant time in the length of the expected token. */
static int http_token_equal(const char *got, const char *want)
{
    size_t gl = strlen(got), wl = strlen(want);
    unsigned char d = (unsigned char)(gl != wl);
    for (size_t i = 0; i < wl; i++) {
        unsigned char g = i < gl ? (unsigned char)got[i] : 0;
        d |= (unsigned char)(g ^ (unsigned char)want[i]);
    }
    return d == 0;
}

static int http_authorized(const http_server *s, struct MHD_Connection *conn)
{
    const char *h = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Authorization");
    if (!h || strncasecmp(h, "Bearer ", 7) != 0) return 0;
    h += 7;
    while (*h == ' ') h++;
    return http_token_equal(h, s->token);
}

/* The media type of a Content-Type value equals want (parameters ignored). */
static int http_media_type_is(const char *ct, const char *want)
{
    size_t n = strlen(want);
    if (!ct) return 0;
    while (*ct == ' ') ct++;
    if (strncasecmp(ct, want, n) != 0) return 0;
    ct += n;
    while (*ct == ' ') ct++;
    return *ct == '\0' || *ct == ';';
}

/* 413 for a body over the cap (declared or counted); returns 413. */
static int http_too_large(const http_ctx *c, const http_config *cfg, http_response *res)
{
    char detail[160];
    snprintf(detail, sizeof detail, "the body is larger than the limit of %zu bytes",
             cfg->max_body);
    http_error(res, &c->req, 413, detail);
    return 413;
}

/* The route of c's method and path into c->route and its placeholders into
** c->req.param; returns 0, or the error status (404, 405 with Allow) with
** res filled. */
static int http_route_or_reply(const http_config *cfg, http_ctx *c, http_response *res)
{
    char allow[128] = "";
    c->route = -1;
    for (int i = 0; i < cfg->nroutes; i++) {
        if (!http_match(cfg->routes[i].pattern, c->path, NULL)) continue;
        if (!strcmp(cfg->routes[i].method, c->method)) {
            c->route = i;
            http_match(cfg->routes[i].pattern, c->path, c->req.param);
            return 0;
        }
        if (!strstr(allow, cfg->routes[i].method))
            snprintf(allow + strlen(allow), sizeof allow - strlen(allow), "%s%s",
                     *allow ? ", " : "", cfg->routes[i].method);
    }
    if (!*allow) {
        http_error(res, &c->req, 404, "no such route");
        return 404;
    }
    char detail[512];
    snprintf(detail, sizeof detail, "%s is not allowed on %s; allowed: %s", c->method, c->path,
             allow);
    http_error(res, &c->req, 405, detail);
    http_set_header(res, "Allow", allow);
    return 405;
}

/* Decide what can be decided from the headers; returns 0 to go on reading
** the body, or the error status with res filled. */
static int http_admit_or_reply(http_server *s, http_ctx *c, struct MHD_Connection *conn,
                               http_response *res)
{
    const http_config *cfg = &s->cfg;
    int refused = http_route_or_reply(cfg, c, res);
    if (refused) return refused;
    const http_route *r = &cfg->routes[c->route];
    if (s->token && !(r->flags & HTTP_OPEN) && !http_authorized(s, conn)) {
        http_error(res, &c->req, 401,
                   "missing or wrong bearer token (Authorization: Bearer <token>)");
        http_set_header(res, "WWW-Authenticate", "Bearer realm=\"pendulumd\"");
        return 401;
    }
    const char *ct = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Type");
    const char *want = (r->flags & HTTP_JSON_BODY)     ? "application/json"
                       : (r->flags & HTTP_BINARY_BODY) ? "application/octet-stream"
                                                       : NULL;
    if (want && !http_media_type_is(ct, want)) {
        char detail[512];
        snprintf(detail, sizeof detail, "the body must be sent as Content-Type: %s (got %s)", want,
                 ct ? ct : "none");
        http_error(res, &c->req, 415, detail);
        return 415;
    }
    const char *cl = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Content-Length");
    if (cl && strtoull(cl, NULL, 10) > cfg->max_body) return http_too_large(c, cfg, res);
    return 0;
}

/* ---- libmicrohttpd callbacks -------------------------------------------------- */

static enum MHD_Result http_queue(http_ctx *c, struct MHD_Connection *conn, http_response *res)
{
    struct MHD_Response *r;
    if (!res->body) http_problem(res, 500, "the handler produced no response", NULL);
    r = MHD_create_response_from_buffer(res->len, res->body, MHD_RESPMEM_MUST_FREE);
    if (!r) {
        free(res->body);
        return MHD_NO;
    }
    res->body = NULL;
    if (res->content_type)
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, res->content_type);
    for (int i = 0; i < res->nheaders; i++)
        MHD_add_response_header(r, res->header_name[i], res->header_value[i]);
    c->status = res->status;
    c->bytes_out = res->len;
    c->responded = 1;
    enum MHD_Result ok = MHD_queue_response(conn, (unsigned)res->status, r);
    MHD_destroy_response(r);
    return ok;
}

/* The first call of a request: its context, from the headers alone. */
static http_ctx *http_ctx_new(http_server *s, const char *url, const char *method)
{
    http_ctx *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    atomic_fetch_add(&s->inflight, 1);
    clock_gettime(CLOCK_MONOTONIC, &c->start);
    snprintf(c->method, sizeof c->method, "%s", method);
    snprintf(c->path, sizeof c->path, "%s", url);
    c->req.method = c->method;
    c->req.path = c->path;
    c->req.app = s->cfg.app;
    return c;
}

/* One chunk of body: buffered while under the cap. MHD_NO drops the
** connection (out of memory, or far past the cap). */
static enum MHD_Result http_take_body(http_server *s, http_ctx *c, const char *upload, size_t n)
{
    if (c->too_large || c->len + n > s->cfg.max_body) {
        /* libmicrohttpd 0.9.75 cannot queue a response in the middle of
        ** an upload: drop the rest as it arrives (nothing is buffered)
        ** and answer 413 when it ends; a client that keeps going far
        ** past the cap is disconnected. */
        free(c->buf);
        c->buf = NULL;
        c->cap = 0;
        c->too_large = 1;
        c->dropped += n;
        return c->dropped > 4 * s->cfg.max_body ? MHD_NO : MHD_YES;
    }
    if (c->len + n + 1 > c->cap) {
        size_t cap = c->cap ? c->cap : 4096;
        while (cap < c->len + n + 1) cap *= 2;
        char *b = realloc(c->buf, cap);
        if (!b) return MHD_NO;
        c->buf = b;
        c->cap = cap;
    }
    memcpy(c->buf + c->len, upload, n);
    c->len += n;
    c->buf[c->len] = '\0';
    return MHD_YES;
}

/* The whole request is in: run its handler, then take back whatever the
** handler borrowed before the response goes out (a slow reader must not
** hold a database connection). */
static void http_dispatch(http_server *s, http_ctx *c, struct MHD_Connection *conn,
                          http_response *res)
{
    c->req.body = c->buf ? c->buf : "";
    c->req.body_len = c->len;
    c->req.conn = conn;
    s->cfg.routes[c->route].fn(&c->req, res);
    http_give_back(&c->req);
}

static enum MHD_Result http_on_request(void *cls, struct MHD_Connection *conn, const char *url,
                                       const char *method, const char *version, const char *upload,
                                       size_t *upload_size, void **con_cls)
{
    http_server *s = cls;
    http_ctx *c = *con_cls;
    http_response res = {0};
    (void)version;
    if (!c) {
        if (!(c = http_ctx_new(s, url, method))) return MHD_NO;
        *con_cls = c;
        if (http_admit_or_reply(s, c, conn, &res)) return http_queue(c, conn, &res);
        return MHD_YES;
    }
    if (c->responded) { /* refused already: drop whatever still arrives */
        *upload_size = 0;
        return MHD_YES;
    }
    if (*upload_size) {
        size_t n = *upload_size;
        *upload_size = 0;
        return http_take_body(s, c, upload, n);
    }
    if (c->too_large)
        http_too_large(c, &s->cfg, &res);
    else
        http_dispatch(s, c, conn, &res);
    return http_queue(c, conn, &res);
}

static void http_on_completed(void *cls, struct MHD_Connection *conn, void **con_cls,
                              enum MHD_RequestTerminationCode toe)
{
    http_server *s = cls;
    http_ctx *c = *con_cls;
    struct timespec end;
    char route[160], path[2 * sizeof c->path + 3];
    (void)conn;
    if (!c) return;
    clock_gettime(CLOCK_MONOTONIC, &end);
    double sec =
        (double)(end.tv_sec - c->start.tv_sec) + 1e-9 * (double)(end.tv_nsec - c->start.tv_nsec);
    int status = c->responded ? c->status : 0; /* 0: the client went away first */
    const char *pattern = c->route >= 0 ? s->cfg.routes[c->route].pattern : "unmatched";
    log_event(s->cfg.log, LOG_INFO, "request",
              "method=%s route=%s path=%s status=%d duration_ms=%.3f bytes_in=%zu bytes_out=%zu%s",
              c->method, log_quote(route, sizeof route, pattern),
              log_quote(path, sizeof path, c->path), status, sec * 1e3, c->len, c->bytes_out,
              toe == MHD_REQUEST_TERMINATED_COMPLETED_OK ? "" : " aborted=1");
    if (s->cfg.metrics) metrics_observe(s->cfg.metrics, c->route, status, sec);
    free(c->buf);
    free(c);
    *con_cls = NULL;
    atomic_fetch_sub(&s->inflight, 1);
}

static void http_on_mhd_log(void *cls, const char *fmt, va_list ap)
{
    http_server *s = cls;
    char msg[512], q[600];
    vsnprintf(msg, sizeof msg, fmt, ap);
    size_t n = strlen(msg);
    while (n && (msg[n - 1] == '\n' || msg[n - 1] == ' ')) msg[--n] = '\0';
    log_event(s->cfg.log, LOG_WARN, "mhd", "message=%s", log_quote(q, sizeof q, msg));
}

/* ---- start and stop -------------------------------------------------------------- */

int http_parse_listen(const char *listen, char *host, size_t hostsize, int *port)
{
    const char *colon;
    size_t hl;
    if (listen[0] == '[') {
        const char *end = strchr(listen, ']');
        if (!end || end[1] != ':') return -1;
        hl = (size_t)(end - listen - 1);
        if (hl >= hostsize) return -1;
        memcpy(host, listen + 1, hl);
        colon = end + 1;
    } else {
        colon = strrchr(listen, ':');
        if (!colon) return -1;
        hl = (size_t)(colon - listen);
        if (hl >= hostsize) return -1;
        memcpy(host, listen, hl);
    }
    host[hl] = '\0';
    char *end;
    if (!isdigit((unsigned char)colon[1])) return -1; /* strtol would take "+1" and " 1" */
    long p = strtol(colon + 1, &end, 10);
    if (*end || p < 0 || p > 65535) return -1;
    *port = (int)p;
    return 0;
}

/* The socket address of a --listen value (*ai to be freed), or NULL with a
** message in err. */
static struct addrinfo *http_listen_addr(const char *listen, int *port, char *err, size_t errsize)
{
    char host[128];
    struct addrinfo hints = {0}, *ai = NULL;
    if (http_parse_listen(listen, host, sizeof host, port)) {
        snprintf(err, errsize, "--listen must be HOST:PORT or [IPV6]:PORT, got '%s'", listen);
        return NULL;
    }
    hints.ai_flags = AI_NUMERICHOST;
    hints.ai_socktype = SOCK_STREAM;
    if (getaddrinfo(*host ? host : "0.0.0.0", NULL, &hints, &ai) || !ai) {
        snprintf(err, errsize, "--listen: '%s' is not a numeric IP address", host);
        return NULL;
    }
    return ai;
}

int http_check_listen(const char *listen, char *err, size_t errsize)
{
    int port;
    struct addrinfo *ai = http_listen_addr(listen, &port, err, errsize);
    if (!ai) return -1;
    freeaddrinfo(ai);
    return 0;
}

http_server *http_start(const http_config *cfg, char *err, size_t errsize)
{
    int port;
    struct addrinfo *ai = http_listen_addr(cfg->listen, &port, err, errsize);
    if (!ai) return NULL;
    http_server *s = calloc(1, sizeof *s);
    if (!s || (cfg->token && !(s->token = strdup(cfg->token)))) {
        snprintf(err, errsize, "out of memory");
        free(s);
        freeaddrinfo(ai);
        return NULL;
    }
    s->cfg = *cfg;
    s->quiesced = MHD_INVALID_SOCKET;
    unsigned flags = MHD_USE_THREAD_PER_CONNECTION | MHD_USE_INTERNAL_POLLING_THREAD |
                     MHD_USE_POLL | MHD_USE_ITC | MHD_USE_ERROR_LOG;
    if (ai->ai_family == AF_INET6) {
        flags |= MHD_USE_IPv6;
        ((struct sockaddr_in6 *)ai->ai_addr)->sin6_port = htons((uint16_t)port);
    } else {
        ((struct sockaddr_in *)ai->ai_addr)->sin_port = htons((uint16_t)port);
    }
    s->d = MHD_start_daemon(
        flags, (uint16_t)port, NULL, NULL, http_on_request, s, MHD_OPTION_EXTERNAL_LOGGER,
        http_on_mhd_log, s, MHD_OPTION_SOCK_ADDR, ai->ai_addr, MHD_OPTION_CONNECTION_TIMEOUT,
        (unsigned int)cfg->timeout_s, MHD_OPTION_CONNECTION_LIMIT, (unsigned int)cfg->max_conns,
        MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned int)cfg->max_conns_per_ip,
        MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)(64 * 1024), MHD_OPTION_LISTEN_BACKLOG_SIZE,
        128u, MHD_OPTION_NOTIFY_COMPLETED, http_on_completed, s, MHD_OPTION_END);
    freeaddrinfo(ai);
    if (!s->d) {
        snprintf(err, errsize, "cannot listen on %s (in use, or not an address of this host)",
                 cfg->listen);
        free(s->token);
        free(s);
        return NULL;
    }
    return s;
}

void http_drain(http_server *s)
{
    if (s && s->d && s->quiesced == MHD_INVALID_SOCKET) s->quiesced = MHD_quiesce_daemon(s->d);
}

int http_inflight(http_server *s) { return atomic_load(&s->inflight); }

void http_stop(http_server *s)
{
    if (!s) return;
    if (s->d) MHD_stop_daemon(s->d);
    if (s->quiesced != MHD_INVALID_SOCKET) close(s->quiesced);
    free(s->token);
    free(s);
}
