/*
** ctl_http.h: pendulumctl's HTTP layer (libcurl).
**
** One ctl_http per process holds the server's base URL, the bearer token
** and one curl handle, reused so that a `wait` loop keeps its connection
** alive. A request either gets a response (any status, body kept as raw
** bytes) or fails in transport (connection refused, DNS, timeout): callers
** turn the first into exit code 1 when the status is >= 400 and the second
** into exit code 3.
*/
#ifndef CTL_HTTP_H
#define CTL_HTTP_H

#include <stddef.h>

#include <curl/curl.h>

typedef struct {
    CURL *curl;
    char *base;  /* server URL without a trailing '/', owned */
    char *token; /* bearer token or NULL, owned */
} ctl_http;

typedef struct {
    long status;        /* HTTP status */
    char *body;         /* owned, always NUL-terminated (binary bodies too) */
    size_t len;         /* body bytes, not counting the NUL */
    char *content_type; /* owned, or NULL when the server sent none */
} ctl_response;

/* Set h up for base (e.g. http://127.0.0.1:8080) and token (NULL or "" for
** none); both are copied. curl_global_init must have run. Returns 0, or -1
** when out of memory. */
int ctl_http_init(ctl_http *h, const char *base, const char *token);

/* Release everything h owns. Safe on a zeroed or failed ctl_http. */
void ctl_http_free(ctl_http *h);

/* Send METHOD base+path (path starts with '/', query included, already
** escaped) with an optional body of len bytes of type ctype (NULL: no
** body). On a response of any status fills *res (free with
** ctl_response_free) and returns 0. On a transport failure writes a message
** to err (errlen bytes) and returns -1, leaving *res empty. */
int ctl_http_request(ctl_http *h, const char *method, const char *path, const char *ctype,
                     const void *body, size_t len, ctl_response *res, char *err, size_t errlen);

/* s escaped for use as one URL path segment or query value; the caller frees
** it with curl_free. NULL when out of memory. */
char *ctl_http_escape(ctl_http *h, const char *s);

/* Does the response say it is JSON (application/json or problem+json)? */
int ctl_response_is_json(const ctl_response *res);

void ctl_response_free(ctl_response *res);

#endif
