/*
** http.h: the HTTP layer on libmicrohttpd: routing, limits, auth, errors.
**
** The server owns everything that is the same for every endpoint, so that
** handlers only read a complete, size-checked body and fill a response:
**   - a fixed route table ("/v1/simulations/{id}" patterns); a path that
**     matches a pattern under another method gets 405 with Allow, no
**     pattern at all 404;
**   - bearer-token auth with scopes (read < write < admin), tokens
**     compared in constant time, for every route not flagged HTTP_OPEN:
**     401 for a missing or unknown token, 403 when its scope is not
**     enough; a path without a route (404, 405) is answered only to an
**     authenticated client, so that no one learns the routes without a
**     token;
**   - HEAD on every GET route (the GET handler runs; libmicrohttpd sends
**     the headers only); a path that decodes to a NUL byte is 400;
**   - the Content-Type of bodies (415) and the body cap, enforced from
**     Content-Length before reading and again while reading, so that an
**     oversized upload is answered 413 without being buffered;
**   - error documents: application/problem+json (RFC 9457) on /v1 and the
**     rest, the Open Inference Protocol's {"error": ...} on /v2; a 404
**     problem of a route with placeholders echoes them ("id": "sim_...",
**     and in the detail), whichever handler wrote it;
**   - one `event=request` log line and the metrics of every request;
**   - what a handler borrows for its request (a database connection, see
**     api.h), given back by the server when the handler returns;
**   - libmicrohttpd's limits, set explicitly (its defaults are none):
**     total and per-IP connection limits, and a time limit per phase of a
**     connection: a deadline for the header, an inactivity timeout while
**     the body is read and the response sent, another between requests;
**     deadlines for the header and for the body, however steadily bytes
**     arrive; refused connections counted and logged once a second.
** Connections are served by a fixed pool of event loops (epoll), each
** thread its own loop and its own share of the connections: an idle
** connection costs memory, not a thread. A handler runs in its loop's
** thread, so the pool is sized for the cores (see http_config.threads):
** while one loop computes a simulation, the others keep answering.
*/
#ifndef HTTP_H
#define HTTP_H

#include <jansson.h>
#include <stddef.h>

#include "log.h"
#include "metrics.h"
#include "spec.h"

#define HTTP_MAX_PARAMS  2
#define HTTP_PARAM_MAX   160
#define HTTP_MAX_HEADERS 4

struct MHD_Connection;

typedef struct http_request {
    const char *method;
    const char *path;                            /* without the query string */
    char param[HTTP_MAX_PARAMS][HTTP_PARAM_MAX]; /* the {...} segments, decoded */
    const char *body;                            /* NUL-terminated; "" when none */
    size_t body_len;
    void *app; /* http_config.app */
    struct MHD_Connection *conn;
    int scope;  /* HTTP_SCOPE_* of the request's token; HTTP_SCOPE_ADMIN without auth */
    void *loan; /* what the handler borrowed (http_lend), NULL when nothing */
    void (*give_back)(void *app, void *loan);
} http_request;

typedef struct http_response {
    int status;
    const char *content_type; /* static string */
    char *body;               /* malloc'd; the server frees it */
    size_t len;
    int nheaders;
    char header_name[HTTP_MAX_HEADERS][32];
    char header_value[HTTP_MAX_HEADERS][256];
} http_response;

typedef void (*http_handler)(http_request *req, http_response *res);

enum {
    HTTP_OPEN = 1,        /* no token needed (health, metrics) */
    HTTP_JSON_BODY = 2,   /* requires Content-Type: application/json */
    HTTP_BINARY_BODY = 4, /* requires Content-Type: application/octet-stream */
    HTTP_COMPUTES = 8,    /* a POST that only computes (predict, infer): read scope */
    HTTP_SHARED = 16      /* a GET whose reply depends only on path, query and Accept
                             until a DELETE: large replies are shared (replies.h) */
};

/* What a token may do. A route needs, from its method: GET (and HEAD)
** read, DELETE admin, any other method write; a POST flagged
** HTTP_COMPUTES read. */
enum { HTTP_SCOPE_NONE = 0, HTTP_SCOPE_READ, HTTP_SCOPE_WRITE, HTTP_SCOPE_ADMIN };

/* One accepted bearer token and its scope. */
typedef struct http_token {
    const char *token;
    int scope; /* HTTP_SCOPE_READ .. HTTP_SCOPE_ADMIN */
} http_token;

typedef struct http_route {
    const char *method;
    const char *pattern; /* literal segments and "{name}" placeholders */
    http_handler fn;
    int flags;
} http_route;

/* "read", "write", "admin" for a scope; NULL for any other. */
const char *http_scope_name(int scope);
/* The scope of a name ("read", "write", "admin"), or HTTP_SCOPE_NONE. */
int http_scope_parse(const char *name);
/* The scope route r needs (HTTP_SCOPE_NONE for an open route). */
int http_route_scope(const http_route *r);
/* Whether r creates something: a POST on a pattern without placeholders
** (a collection), not flagged HTTP_COMPUTES. */
int http_route_creates(const http_route *r);

typedef struct http_config {
    const char *listen;        /* "HOST:PORT", "[V6]:PORT" */
    size_t max_body;           /* bytes */
    unsigned threads;          /* event loops, each a thread that also runs handlers */
    unsigned header_timeout_s; /* deadline: accept (or response + idle) to complete header */
    unsigned body_timeout_s;   /* deadline: header to complete body; then inactivity until
                                  the response is sent */
    unsigned idle_timeout_s;   /* inactivity between requests */
    unsigned max_conns;        /* total connections */
    unsigned max_conns_per_ip; /* 0: no limit */
    const http_token *tokens;  /* NULL or ntokens = 0: no auth (copied) */
    int ntokens;
    const http_route *routes; /* must outlive the server */
    int nroutes;
    void *app; /* handed to handlers as req->app */
    /* Called before the body of a request that creates something (a POST
    ** on a pattern without placeholders, not HTTP_COMPUTES) is read:
    ** 0 to go on, or an error status with res filled (507 when the disk
    ** is nearly full). NULL: none. */
    int (*guard)(void *app, const http_request *req, http_response *res);
    const logger *log;
    metrics *metrics;
} http_config;

typedef struct http_server http_server;

/* Bind and start serving. Returns NULL with the reason in err. */
http_server *http_start(const http_config *cfg, char *err, size_t errsize);
/* Stop accepting connections (in-flight requests go on). */
void http_drain(http_server *s);
/* Requests being processed right now. */
int http_inflight(http_server *s);
/* Close every connection and free the server (NULL: no-op). */
void http_stop(http_server *s);

/* Parse "HOST:PORT" (also "[V6]:PORT"); 0 on success. */
int http_parse_listen(const char *listen, char *host, size_t hostsize, int *port);
/* 0 when http_start would accept listen as its address (parsed, numeric
** host), else -1 with a message for the user in err. */
int http_check_listen(const char *listen, char *err, size_t errsize);

/* ---- for handlers ---- */

/* A query parameter or request header, or NULL. */
const char *http_query(const http_request *req, const char *key);
/* Every value of a repeated query parameter (?tag=a&tag=b) in order, up to
** max of them into out[] (borrowed from the request); returns how many
** there are in all (more than max when some did not fit). */
int http_query_all(const http_request *req, const char *key, const char **out, int max);
const char *http_header(const http_request *req, const char *key);

/* Add a response header (at most HTTP_MAX_HEADERS; copies both). */
void http_set_header(http_response *res, const char *name, const char *value);

/* Respond with a JSON document (takes the reference; NULL means out of
** memory and gives 500). */
void http_reply_json(http_response *res, int status, json_t *doc);

/* Respond with body (taken: malloc'd) of the given static content type. */
void http_reply_body(http_response *res, int status, const char *content_type, char *body,
                     size_t len);

/* RFC 9457 problem document: type, title (from the status), status,
** detail, and when errs is not NULL an "errors" list of {field, message}. */
void http_problem(http_response *res, int status, const char *detail, const spec_errors *errs);

/* Open Inference Protocol error: application/json {"error": msg}. */
void http_oip_error(http_response *res, int status, const char *msg);

/* Whether req speaks the Open Inference Protocol (its path is under /v2),
** whose errors are {"error": msg}; every other path answers problem
** documents. The one place that tells the two apart. */
int http_oip_request(const http_request *req);

/* The error document of req's protocol: http_oip_error under /v2 (the
** Open Inference Protocol), http_problem without field errors elsewhere. */
void http_error(http_response *res, const http_request *req, int status, const char *detail);

/* Lend item to the request for the rest of its handler: the server calls
** give_back(req->app, item) once the handler has returned, whichever way
** it returned, so handlers never give it back themselves. One loan at a
** time (a lender asks http_loan first); returns item. */
void *http_lend(http_request *req, void *item, void (*give_back)(void *app, void *item));
/* What is lent to req, or NULL. */
void *http_loan(const http_request *req);
/* Give the loan back now, before long work that needs none (the next
** lender borrows again). No-op when nothing is lent. */
void http_give_back(http_request *req);

/* Status text ("Not Found"). */
const char *http_status_title(int status);

#endif
