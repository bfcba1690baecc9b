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
**
** Time limits per phase of a connection. libmicrohttpd's connection
** timeout is an inactivity timeout (every byte received resets it), kept
** per connection and switchable with MHD_set_connection_option; the
** daemon-wide default is --idle-timeout, the phase most connections are in
** when many are open, because libmicrohttpd scans every connection whose
** timeout differs from the default on each turn of its loop. The body
** phase (first handler call to response sent) switches to
** --body-timeout and back. The header phase has a real deadline, kept
** here (see "header deadlines").
*/
#include "http.h"

#include "jtext.h"
#include "replies.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <microhttpd.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#define HTTP_TICK_MS      250         /* how late a header deadline may be enforced */
#define HTTP_BACKLOG      1024        /* connections the kernel holds for the acceptor */
#define HTTP_ACCEPT_BATCH 64          /* accepts between two looks at the deadlines */
#define HTTP_REFUSED_S    1.0         /* refused connections are logged once per this */
#define HTTP_SHARED_BYTES (64u << 20) /* replies kept for HTTP_SHARED routes, in all */
#define HTTP_SHARED_MIN   (64u << 10) /* smaller replies are cheaper to render again */
/* What libmicrohttpd logs for each connection refused at --max-conns or
** --max-conns-per-ip (0.9.75 says the same for both). */
#define HTTP_MHD_REFUSED "Server reached connection limit"
/* libmicrohttpd's memory per connection: the request line and headers (what
** it cannot fit is answered 431) and the read buffer, which body chunks pass
** through. Once a connection has served a request all of it stays
** resident while the connection is kept alive (64 KiB measured 70 KiB
** per idle connection), so it is what thousands of kept-alive connections
** cost: 16 KiB (17 KiB measured) holds headers of about 16,000 bytes, more
** than nginx forwards by default (lines of 8 KiB). */
#define HTTP_CONN_MEMORY (16 * 1024)

/* A connection waiting for a request's header, on one of the waitlists. */
typedef struct http_conn {
    struct http_conn *prev, *next;
    struct http_waitlist *list; /* NULL: not waiting (answering) */
    double deadline;            /* CLOCK_MONOTONIC seconds */
    MHD_socket fd;
    char *raw_path; /* the current request's path when it has %00 (see http_on_uri) */
} http_conn;

/* Connections in deadline order: each deadline is the time of insertion
** plus the list's grace, so appending keeps the order and the reaper only
** looks at the head. */
typedef struct http_waitlist {
    http_conn *head, *tail;
    double grace;
} http_waitlist;

struct http_server {
    http_config cfg;
    http_token *tokens; /* copies of cfg.tokens */
    struct MHD_Daemon *d;
    MHD_socket listen_fd; /* taken from libmicrohttpd's loops (MHD_quiesce_daemon) */
    atomic_int inflight;
    atomic_int draining, stopping;
    int wake[2];        /* a byte here wakes the acceptor */
    pthread_t acceptor; /* accepts, hands out connections, enforces deadlines */
    int acceptor_started;
    pthread_mutex_t wait_mu; /* guards the waitlists */
    http_waitlist fresh;     /* accepted, first header incomplete: grace header_timeout */
    http_waitlist kept;      /* kept alive after a response: grace idle + header */
    http_waitlist body;      /* header in, body incomplete: grace body_timeout */
    atomic_int refused;      /* connections refused at a limit since the last log line */
    replies *shared;         /* large replies of HTTP_SHARED routes */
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

/* The collector of http_query_all. */
typedef struct http_values {
    const char *key;
    const char **out;
    int max, n;
} http_values;

static enum MHD_Result http_collect(void *cls, enum MHD_ValueKind kind, const char *key,
                                    const char *value)
{
    http_values *v = cls;
    (void)kind;
    if (key && !strcmp(key, v->key)) {
        if (v->n < v->max) v->out[v->n] = value ? value : "";
        v->n++;
    }
    return MHD_YES;
}

int http_query_all(const http_request *req, const char *key, const char **out, int max)
{
    http_values v = {key, out, max, 0};
    (void)MHD_get_connection_values(req->conn, MHD_GET_ARGUMENT_KIND, http_collect, &v);
    return v.n;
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
    case 403: return "Forbidden";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    case 409: return "Conflict";
    case 413: return "Content Too Large";
    case 415: return "Unsupported Media Type";
    case 422: return "Unprocessable Content";
    case 429: return "Too Many Requests";
    case 500: return "Internal Server Error";
    case 503: return "Service Unavailable";
    case 507: return "Insufficient Storage";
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

const char *http_scope_name(int scope)
{
    static const char *const names[] = {NULL, "read", "write", "admin"};
    return scope > 0 && scope <= HTTP_SCOPE_ADMIN ? names[scope] : NULL;
}

int http_scope_parse(const char *name)
{
    for (int k = HTTP_SCOPE_READ; k <= HTTP_SCOPE_ADMIN; k++)
        if (!strcmp(name, http_scope_name(k))) return k;
    return HTTP_SCOPE_NONE;
}

int http_route_scope(const http_route *r)
{
    if (r->flags & HTTP_OPEN) return HTTP_SCOPE_NONE;
    if (!strcmp(r->method, "GET") || (r->flags & HTTP_COMPUTES)) return HTTP_SCOPE_READ;
    return !strcmp(r->method, "DELETE") ? HTTP_SCOPE_ADMIN : HTTP_SCOPE_WRITE;
}

int http_route_creates(const http_route *r)
{
    return !strcmp(r->method, "POST") && !(r->flags & HTTP_COMPUTES) && !strchr(r->pattern, '{');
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

/* The scope of the request's bearer token: HTTP_SCOPE_NONE when it has
** none or an unknown one. Every token is compared, whichever matches, so
** the time does not tell which one did or how much of one matched. */
static int http_token_scope(const http_server *s, struct MHD_Connection *conn)
{
    const char *h = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Authorization");
    if (!h || strncasecmp(h, "Bearer ", 7) != 0) return HTTP_SCOPE_NONE;
    h += 7;
    while (*h == ' ') h++;
    int scope = HTTP_SCOPE_NONE;
    for (int i = 0; i < s->cfg.ntokens; i++) {
        int eq = http_token_equal(h, s->tokens[i].token);
        int take = -(eq & (s->tokens[i].scope > scope)); /* all ones when it wins */
        scope = (scope & ~take) | (s->tokens[i].scope & take);
    }
    return scope;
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
    const char *method = strcmp(c->method, "HEAD") ? c->method : "GET"; /* RFC 9110 9.3.2 */
    c->route = -1;
    for (int i = 0; i < cfg->nroutes; i++) {
        if (!http_match(cfg->routes[i].pattern, c->path, NULL)) continue;
        if (!strcmp(cfg->routes[i].method, method)) {
            c->route = i;
            http_match(cfg->routes[i].pattern, c->path, c->req.param);
            return 0;
        }
        if (!strstr(allow, cfg->routes[i].method))
            snprintf(allow + strlen(allow), sizeof allow - strlen(allow), "%s%s%s",
                     *allow ? ", " : "", cfg->routes[i].method,
                     strcmp(cfg->routes[i].method, "GET") ? "" : ", HEAD");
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

static http_conn *http_conn_of(struct MHD_Connection *conn);

/* Decide what can be decided from the headers; returns 0 to go on reading
** the body, or the error status with res filled. */
static int http_admit_or_reply(http_server *s, http_ctx *c, struct MHD_Connection *conn,
                               http_response *res)
{
    const http_config *cfg = &s->cfg;
    http_conn *hc = http_conn_of(conn);
    c->req.conn = conn;
    if (hc && hc->raw_path) {
        http_error(res, &c->req, 400, "the path contains an encoded NUL byte (%00)");
        return 400;
    }
    c->req.scope = cfg->ntokens ? http_token_scope(s, conn) : HTTP_SCOPE_ADMIN;
    http_response refusal = {0};
    int refused = http_route_or_reply(cfg, c, &refusal);
    /* No route (404, 405) is told to a client without a valid token: it
    ** would map the routes. */
    int need = refused ? HTTP_SCOPE_READ : http_route_scope(&cfg->routes[c->route]);
    if (need && c->req.scope == HTTP_SCOPE_NONE) {
        free(refusal.body);
        http_error(res, &c->req, 401,
                   "missing or unknown bearer token (Authorization: Bearer <token>)");
        http_set_header(res, "WWW-Authenticate", "Bearer realm=\"pendulumd\"");
        return 401;
    }
    if (refused) {
        *res = refusal;
        return refused;
    }
    const http_route *r = &cfg->routes[c->route];
    if (c->req.scope < need) {
        char detail[160];
        snprintf(detail, sizeof detail, "this token's scope is %s; %s %s needs %s",
                 http_scope_name(c->req.scope), r->method, r->pattern, http_scope_name(need));
        http_error(res, &c->req, 403, detail);
        return 403;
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
    if (cfg->guard && http_route_creates(r)) return cfg->guard(cfg->app, &c->req, res);
    return 0;
}

/* ---- header deadlines ---------------------------------------------------------
**
** An inactivity timeout lets a client that sends its header a byte a second
** hold a connection forever. So a request's header must be complete by a
** deadline: --header-timeout after the connection was accepted, or
** --idle-timeout + --header-timeout after the previous response on a
** kept-alive connection. A reaper thread wakes every HTTP_REAP_TICK_MS and
** shuts down the sockets at the heads of the waitlists whose deadline has
** passed; the connection's loop then reads the end of the stream and
** closes it (no response: a client that has not sent its header cannot
** be told much). shutdown(2) from another thread is safe because the fd
** stays open until libmicrohttpd's CLOSED notification, which unlinks the
** connection under the same lock before the fd is closed. Cost: one
** allocation per connection, a lock and O(1) list work at accept, at each
** header and at each response.
*/

static double http_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Take hc off its waitlist, if any (wait_mu held). */
static void http_wait_unlink(http_conn *hc)
{
    http_waitlist *l = hc->list;
    if (!l) return;
    if (hc->prev)
        hc->prev->next = hc->next;
    else
        l->head = hc->next;
    if (hc->next)
        hc->next->prev = hc->prev;
    else
        l->tail = hc->prev;
    hc->prev = hc->next = NULL;
    hc->list = NULL;
}

/* hc waits for a header from now on, on list l (NULL: it does not). */
static void http_wait(http_server *s, http_conn *hc, http_waitlist *l)
{
    if (!hc) return;
    pthread_mutex_lock(&s->wait_mu);
    http_wait_unlink(hc);
    if (l) {
        hc->deadline = http_now() + l->grace;
        hc->prev = l->tail;
        if (l->tail)
            l->tail->next = hc;
        else
            l->head = hc;
        l->tail = hc;
        hc->list = l;
    }
    pthread_mutex_unlock(&s->wait_mu);
}

/* Shut down the connections of l past their deadline (wait_mu held);
** returns how many. */
static int http_reap(http_waitlist *l, double now)
{
    int n = 0;
    while (l->head && l->head->deadline <= now) {
        http_conn *hc = l->head;
        shutdown(hc->fd, SHUT_RDWR);
        http_wait_unlink(hc);
        n++;
    }
    return n;
}

/* The waitlist entry libmicrohttpd keeps for conn, or NULL (out of memory
** at accept: that connection has inactivity timeouts only). */
static http_conn *http_conn_of(struct MHD_Connection *conn)
{
    const union MHD_ConnectionInfo *i =
        MHD_get_connection_info(conn, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    return i ? i->socket_context : NULL;
}

static void http_on_connection(void *cls, struct MHD_Connection *conn, void **socket_context,
                               enum MHD_ConnectionNotificationCode code)
{
    http_server *s = cls;
    http_conn *hc = *socket_context;
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
        const union MHD_ConnectionInfo *i =
            MHD_get_connection_info(conn, MHD_CONNECTION_INFO_CONNECTION_FD);
        if (!i || !(hc = calloc(1, sizeof *hc))) return;
        hc->fd = i->connect_fd;
        *socket_context = hc;
        http_wait(s, hc, &s->fresh);
        return;
    }
    if (!hc) return;
    http_wait(s, hc, NULL);
    free(hc->raw_path);
    free(hc);
    *socket_context = NULL;
}

/* libmicrohttpd's look at the request line before it decodes the path: a
** path with %00 would reach the handler cut at the NUL (and be logged cut),
** so it is kept whole for the 400 and the log. Query values may hold %00:
** they are the handlers' to check. Returns NULL: the request's context is
** made by the first call of the access handler. */
static void *http_on_uri(void *cls, const char *uri, struct MHD_Connection *conn)
{
    (void)cls;
    http_conn *hc = http_conn_of(conn);
    if (!hc) return NULL;
    free(hc->raw_path);
    hc->raw_path = NULL;
    size_t n = strcspn(uri, "?");
    for (size_t i = 0; i + 3 <= n; i++)
        if (uri[i] == '%' && uri[i + 1] == '0' && uri[i + 2] == '0') {
            hc->raw_path = strndup(uri, n); /* NULL (out of memory): cut, as before */
            break;
        }
    return NULL;
}

/* Switch conn's inactivity timeout, when the phases' differ (a connection
** whose timeout is not the default costs libmicrohttpd a look every turn). */
static void http_set_timeout(const http_server *s, struct MHD_Connection *conn, unsigned sec)
{
    if (s->cfg.body_timeout_s != s->cfg.idle_timeout_s)
        MHD_set_connection_option(conn, MHD_CONNECTION_OPTION_TIMEOUT, sec);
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

static void http_release_shared(void *cls) { replies_release(cls); }

/* Queue the shared body b (the caller's reference is the response's). */
static enum MHD_Result http_queue_shared(http_ctx *c, struct MHD_Connection *conn, replies_body *b)
{
    struct MHD_Response *r = MHD_create_response_from_buffer_with_free_callback_cls(
        b->len, b->data, http_release_shared, b);
    if (!r) {
        replies_release(b);
        return MHD_NO;
    }
    if (b->head.content_type)
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, b->head.content_type);
    for (int i = 0; i < b->head.nheaders; i++)
        MHD_add_response_header(r, b->head.header_name[i], b->head.header_value[i]);
    c->status = b->head.status;
    c->bytes_out = b->len;
    c->responded = 1;
    enum MHD_Result ok = MHD_queue_response(conn, (unsigned)b->head.status, r);
    MHD_destroy_response(r);
    return ok;
}

typedef struct http_keybuf {
    char *p;
    size_t left;
    int full;
} http_keybuf;

static enum MHD_Result http_key_arg(void *cls, enum MHD_ValueKind kind, const char *k,
                                    const char *v)
{
    http_keybuf *kb = cls;
    (void)kind;
    int n = snprintf(kb->p, kb->left, "%s=%s&", k, v ? v : "");
    if (n < 0 || (size_t)n >= kb->left) {
        kb->full = 1;
        return MHD_NO;
    }
    kb->p += n;
    kb->left -= (size_t)n;
    return MHD_YES;
}

/* The key of c's reply on a shared route: path, query arguments in order,
** Accept. 0, or -1 when it does not fit (the reply is not shared). */
static int http_shared_key(const http_ctx *c, struct MHD_Connection *conn, char *key, size_t size)
{
    const char *accept = MHD_lookup_connection_value(conn, MHD_HEADER_KIND, "Accept");
    int n = snprintf(key, size, "%s\n", c->path);
    if (n < 0 || (size_t)n >= size) return -1;
    http_keybuf kb = {key + n, size - (size_t)n, 0};
    MHD_get_connection_values(conn, MHD_GET_ARGUMENT_KIND, http_key_arg, &kb);
    if (kb.full) return -1;
    n = snprintf(kb.p, kb.left, "\n%s", accept ? accept : "");
    return n < 0 || (size_t)n >= kb.left ? -1 : 0;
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

/* The placeholder names of pattern ("id", "alias") into names[], in
** order; returns how many (at most HTTP_MAX_PARAMS). */
static int http_placeholders(const char *pattern, char (*names)[32])
{
    int n = 0;
    for (const char *p = strchr(pattern, '{'); p && n < HTTP_MAX_PARAMS; p = strchr(p, '{')) {
        const char *e = strchr(++p, '}');
        size_t len = e ? (size_t)(e - p) : 0;
        if (!len || len >= 32) break;
        memcpy(names[n], p, len);
        names[n++][len] = '\0';
    }
    return n;
}

/* A 404 problem document of route r echoes what the path asked for: each
** placeholder as a member ("id": "sim_..."), and the detail names them
** unless it does already ("no such simulation (id \"sim_...\")"), so that
** a client that walked a list of ids knows which one was missing. */
static void http_echo_not_found(const http_route *r, const http_request *req, http_response *res)
{
    char names[HTTP_MAX_PARAMS][32], detail[512];
    int n = http_placeholders(r->pattern, names);
    if (res->status != 404 || !n || !res->body || !res->content_type ||
        strcmp(res->content_type, "application/problem+json") != 0)
        return;
    json_t *doc = json_loadb(res->body, res->len, 0, NULL);
    const char *was = json_string_value(json_object_get(doc, "detail"));
    if (!was) {
        json_decref(doc);
        return;
    }
    /* the path's values are at most HTTP_PARAM_MAX each: they fit */
    int used = snprintf(detail, sizeof detail, "%.200s", was), k = 0;
    for (int i = 0; i < n; i++) {
        if (!json_object_get(doc, names[i]))
            json_object_set_new(doc, names[i], json_string(req->param[i]));
        if (strstr(was, req->param[i])) continue;
        used += snprintf(detail + used, sizeof detail - (size_t)used, "%s%s \"%.*s\"",
                         k++ ? ", " : " (", names[i], (int)(HTTP_PARAM_MAX / 2), req->param[i]);
    }
    if (k) snprintf(detail + used, sizeof detail - (size_t)used, ")");
    json_object_set_new(doc, "detail", json_string(detail));
    size_t len = 0;
    char *text = jtext_dumps(doc, &len);
    json_decref(doc);
    if (!text) return; /* the document as the handler wrote it is still right */
    free(res->body);
    res->body = text;
    res->len = len;
}

/* The whole request is in: run its handler, then take back whatever the
** handler borrowed before the response goes out (a slow reader must not
** hold a database connection). */
static void http_dispatch(http_server *s, http_ctx *c, struct MHD_Connection *conn,
                          http_response *res)
{
    const http_route *r = &s->cfg.routes[c->route];
    c->req.body = c->buf ? c->buf : "";
    c->req.body_len = c->len;
    c->req.conn = conn;
    r->fn(&c->req, res);
    http_give_back(&c->req);
    http_echo_not_found(r, &c->req, res);
}

/* Run c's handler, or send the reply kept for the same request on a
** shared route (and keep a large one). */
static enum MHD_Result http_answer(http_server *s, http_ctx *c, struct MHD_Connection *conn)
{
    http_response res = {0};
    char key[1024];
    const http_route *r = &s->cfg.routes[c->route];
    int shared =
        (r->flags & HTTP_SHARED) && s->shared && !http_shared_key(c, conn, key, sizeof key);
    int deletes = !strcmp(r->method, "DELETE") && s->shared;
    replies_body *b = shared ? replies_find(s->shared, key) : NULL;
    if (b) return http_queue_shared(c, conn, b);
    unsigned long gen = shared ? replies_generation(s->shared) : 0;
    http_dispatch(s, c, conn, &res);
    if (deletes) replies_forget(s->shared);
    if (shared && (b = replies_keep(s->shared, key, gen, &res)))
        return http_queue_shared(c, conn, b);
    return http_queue(c, conn, &res);
}

static enum MHD_Result http_on_request(void *cls, struct MHD_Connection *conn, const char *url,
                                       const char *method, const char *version, const char *upload,
                                       size_t *upload_size, void **con_cls)
{
    http_server *s = cls;
    http_ctx *c = *con_cls;
    http_response res = {0};
    (void)version;
    if (!c) { /* the header is complete: the body phase begins */
        http_conn *hc = http_conn_of(conn);
        http_wait(s, hc, &s->body);
        http_set_timeout(s, conn, s->cfg.body_timeout_s);
        if (!(c = http_ctx_new(s, hc && hc->raw_path ? hc->raw_path : url, method))) return MHD_NO;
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
    http_wait(s, http_conn_of(conn), NULL); /* the body is in: the handler's time is not */
    if (c->too_large) {
        http_too_large(c, &s->cfg, &res);
        return http_queue(c, conn, &res);
    }
    return http_answer(s, c, conn);
}

static void http_on_completed(void *cls, struct MHD_Connection *conn, void **con_cls,
                              enum MHD_RequestTerminationCode toe)
{
    http_server *s = cls;
    http_ctx *c = *con_cls;
    struct timespec end;
    char route[160], path[2 * sizeof c->path + 3];
    if (!c) return;
    if (toe == MHD_REQUEST_TERMINATED_COMPLETED_OK) { /* kept alive, or closed next */
        http_set_timeout(s, conn, s->cfg.idle_timeout_s);
        http_wait(s, http_conn_of(conn), &s->kept);
    }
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
    if (!strncmp(msg, HTTP_MHD_REFUSED, sizeof HTTP_MHD_REFUSED - 1)) {
        atomic_fetch_add(&s->refused, 1); /* a flood of refusals is one line a second */
        return;
    }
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

/* ---- the acceptor -------------------------------------------------------------
**
** libmicrohttpd's loops share the listen socket, and the first loop to wake
** accepts up to ten connections in a row: wrk's two connections, or a
** proxy's burst of keep-alive connections, would all land on one loop and
** one core. So the listen socket is taken back from the loops right after
** start (MHD_quiesce_daemon) and one thread accepts: MHD_add_connection
** then spreads connections over the loops (by descriptor number) and
** applies the total and per-address limits, closing what it refuses. The
** same thread enforces the header deadlines between accepts. It sleeps in
** poll(2) on the listen socket and a pipe (drain, stop), at most
** HTTP_TICK_MS at a time.
*/

/* Accept what is waiting, at most a batch; -1 when out of descriptors
** (the caller then stops polling the socket for a tick: it stays readable,
** and retrying at once would spin). */
static int http_accept_some(http_server *s)
{
    for (int i = 0; i < HTTP_ACCEPT_BATCH; i++) {
        struct sockaddr_storage a;
        socklen_t alen = sizeof a;
        int fd = accept(s->listen_fd, (struct sockaddr *)&a, &alen);
        if (fd < 0) {
            if (errno != EMFILE && errno != ENFILE && errno != ENOBUFS && errno != ENOMEM)
                return 0; /* EAGAIN, or a connection reset while waiting */
            log_event(s->cfg.log, LOG_WARN, "accept_failed", "errno=%d", errno);
            return -1;
        }
        MHD_add_connection(s->d, fd, (struct sockaddr *)&a, alen); /* closes fd on refusal */
    }
    return 0;
}

/* Shut down the connections whose header or body is late. */
static void http_reap_late(http_server *s)
{
    double now = http_now();
    pthread_mutex_lock(&s->wait_mu);
    int n = http_reap(&s->fresh, now) + http_reap(&s->kept, now);
    int nb = http_reap(&s->body, now);
    pthread_mutex_unlock(&s->wait_mu);
    /* one line per tick, not per connection: a flood must not flood the log */
    if (n) log_event(s->cfg.log, LOG_INFO, "header_timeout", "closed=%d", n);
    if (nb) log_event(s->cfg.log, LOG_INFO, "body_timeout", "closed=%d", nb);
}

/* One line for the connections refused since *last (CLOCK_MONOTONIC), at
** most once per HTTP_REFUSED_S. */
static void http_log_refused(http_server *s, double *last)
{
    double now = http_now();
    if (now - *last < HTTP_REFUSED_S) return;
    int n = atomic_exchange(&s->refused, 0);
    if (n)
        log_event(s->cfg.log, LOG_WARN, "conn_refused",
                  "refused=%d seconds=%.1f max_conns=%u max_conns_per_ip=%u", n, now - *last,
                  s->cfg.max_conns, s->cfg.max_conns_per_ip);
    *last = now;
}

static void *http_acceptor(void *arg)
{
    http_server *s = arg;
    int paused = 0;
    double refused_at = http_now();
    while (!atomic_load(&s->stopping)) {
        if (atomic_load(&s->draining) && s->listen_fd != MHD_INVALID_SOCKET) {
            close(s->listen_fd);
            s->listen_fd = MHD_INVALID_SOCKET;
        }
        struct pollfd p[2] = {{.fd = s->wake[0], .events = POLLIN},
                              {.fd = s->listen_fd, .events = POLLIN}};
        int np = s->listen_fd != MHD_INVALID_SOCKET && !paused ? 2 : 1;
        int n = poll(p, (nfds_t)np, HTTP_TICK_MS);
        char drop[64];
        while (n > 0 && (p[0].revents & POLLIN) && read(s->wake[0], drop, sizeof drop) > 0) {
        } /* non-blocking: empties the pipe */
        paused = n > 0 && np == 2 && (p[1].revents & POLLIN) ? http_accept_some(s) < 0 : 0;
        http_reap_late(s);
        http_log_refused(s, &refused_at);
    }
    refused_at -= HTTP_REFUSED_S; /* the last ones, whenever they came */
    http_log_refused(s, &refused_at);
    return NULL;
}

static void http_wake(http_server *s)
{
    if (write(s->wake[1], "w", 1) < 0) {
    } /* the pipe is full: the acceptor has wake-ups pending already */
}

/* The waitlists' lock, the wake pipe and the acceptor; 0 on success. */
static int http_acceptor_start(http_server *s)
{
    if (pipe(s->wake)) return -1;
    int fds[3] = {s->wake[0], s->wake[1], s->listen_fd}; /* accept must not block the deadlines */
    for (int i = 0; i < 3; i++)
        if (fcntl(fds[i], F_SETFL, fcntl(fds[i], F_GETFL) | O_NONBLOCK)) return -1;
    if (pthread_create(&s->acceptor, NULL, http_acceptor, s)) return -1;
    s->acceptor_started = 1;
    return 0;
}

static void http_acceptor_stop(http_server *s)
{
    if (s->acceptor_started) {
        atomic_store(&s->stopping, 1);
        http_wake(s);
        pthread_join(s->acceptor, NULL);
        s->acceptor_started = 0;
    }
    if (s->listen_fd != MHD_INVALID_SOCKET) close(s->listen_fd);
    s->listen_fd = MHD_INVALID_SOCKET;
}

/* libmicrohttpd on addr (port already set): a pool of cfg->threads epoll
** loops, the inactivity timeout between requests as the default (see the
** top of this file). */
static struct MHD_Daemon *http_daemon_start(http_server *s, const struct addrinfo *ai, int port)
{
    const http_config *cfg = &s->cfg;
    unsigned flags = MHD_USE_EPOLL_INTERNAL_THREAD | MHD_USE_ITC | MHD_USE_ERROR_LOG;
    if (ai->ai_family == AF_INET6) flags |= MHD_USE_IPv6;
    /* One loop is the daemon's own thread: libmicrohttpd warns at a pool of 1. */
    struct MHD_OptionItem pool[] = {{MHD_OPTION_THREAD_POOL_SIZE, (intptr_t)cfg->threads, NULL},
                                    {MHD_OPTION_END, 0, NULL}};
    if (cfg->threads < 2) pool[0].option = MHD_OPTION_END;
    return MHD_start_daemon(flags, (uint16_t)port, NULL, NULL, http_on_request, s,
                            MHD_OPTION_EXTERNAL_LOGGER, http_on_mhd_log, s, MHD_OPTION_SOCK_ADDR,
                            ai->ai_addr, MHD_OPTION_ARRAY, pool, MHD_OPTION_CONNECTION_TIMEOUT,
                            (unsigned int)cfg->idle_timeout_s, MHD_OPTION_CONNECTION_LIMIT,
                            (unsigned int)cfg->max_conns, MHD_OPTION_PER_IP_CONNECTION_LIMIT,
                            (unsigned int)cfg->max_conns_per_ip, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
                            (size_t)HTTP_CONN_MEMORY, MHD_OPTION_LISTEN_BACKLOG_SIZE,
                            (unsigned int)HTTP_BACKLOG, MHD_OPTION_NOTIFY_COMPLETED,
                            http_on_completed, s, MHD_OPTION_NOTIFY_CONNECTION, http_on_connection,
                            s, MHD_OPTION_URI_LOG_CALLBACK, http_on_uri, s, MHD_OPTION_END);
}

static void http_free_tokens(http_server *s)
{
    if (!s || !s->tokens) return;
    for (int i = 0; i < s->cfg.ntokens; i++) free((char *)s->tokens[i].token);
    free(s->tokens);
    s->tokens = NULL;
}

/* s->tokens: copies of cfg's (s->cfg.ntokens set); 0, or -1 out of memory. */
static int http_copy_tokens(http_server *s, const http_config *cfg)
{
    if (cfg->ntokens <= 0) return 0;
    if (!(s->tokens = calloc((size_t)cfg->ntokens, sizeof *s->tokens))) return -1;
    s->cfg.ntokens = cfg->ntokens;
    for (int i = 0; i < cfg->ntokens; i++) {
        s->tokens[i].scope = cfg->tokens[i].scope;
        if (!(s->tokens[i].token = strdup(cfg->tokens[i].token))) return -1;
    }
    return 0;
}

http_server *http_start(const http_config *cfg, char *err, size_t errsize)
{
    int port;
    struct addrinfo *ai = http_listen_addr(cfg->listen, &port, err, errsize);
    if (!ai) return NULL;
    http_server *s = calloc(1, sizeof *s);
    if (!s || http_copy_tokens(s, cfg)) {
        snprintf(err, errsize, "out of memory");
        http_free_tokens(s);
        free(s);
        freeaddrinfo(ai);
        return NULL;
    }
    s->cfg = *cfg;
    s->cfg.tokens = s->tokens;
    s->shared = replies_new(HTTP_SHARED_BYTES, HTTP_SHARED_MIN); /* NULL: nothing shared */
    s->listen_fd = MHD_INVALID_SOCKET;
    s->wake[0] = s->wake[1] = -1;
    /* before the loops start: they may take a connection before the acceptor does */
    s->fresh.grace = s->cfg.header_timeout_s;
    s->kept.grace = (double)s->cfg.idle_timeout_s + s->cfg.header_timeout_s;
    s->body.grace = s->cfg.body_timeout_s;
    pthread_mutex_init(&s->wait_mu, NULL);
    if (ai->ai_family == AF_INET6)
        ((struct sockaddr_in6 *)ai->ai_addr)->sin6_port = htons((uint16_t)port);
    else
        ((struct sockaddr_in *)ai->ai_addr)->sin_port = htons((uint16_t)port);
    if (!(s->d = http_daemon_start(s, ai, port)))
        snprintf(err, errsize, "cannot listen on %s (in use, or not an address of this host)",
                 cfg->listen);
    else if ((s->listen_fd = MHD_quiesce_daemon(s->d)) == MHD_INVALID_SOCKET ||
             http_acceptor_start(s))
        snprintf(err, errsize, "cannot start the acceptor thread");
    freeaddrinfo(ai);
    if (!s->acceptor_started) {
        http_stop(s);
        return NULL;
    }
    return s;
}

void http_drain(http_server *s)
{
    if (!s || atomic_load(&s->draining)) return;
    /* Refuse new connections now (on Linux a listening socket that is shut
    ** down stops listening), then let the acceptor close it: only the
    ** acceptor closes it, and only once draining is set, so the descriptor
    ** is still this socket here. */
    if (s->listen_fd != MHD_INVALID_SOCKET) shutdown(s->listen_fd, SHUT_RDWR);
    atomic_store(&s->draining, 1);
    http_wake(s);
}

int http_inflight(http_server *s) { return atomic_load(&s->inflight); }

void http_stop(http_server *s)
{
    if (!s) return;
    http_acceptor_stop(s);           /* no connection is added from here on */
    if (s->d) MHD_stop_daemon(s->d); /* every CLOSED notification has run */
    for (int i = 0; i < 2; i++)
        if (s->wake[i] >= 0) close(s->wake[i]);
    pthread_mutex_destroy(&s->wait_mu);
    http_free_tokens(s);
    replies_free(s->shared);
    free(s);
}
