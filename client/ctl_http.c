/*
** ctl_http.c: pendulumctl's HTTP layer (see ctl_http.h).
**
** The handle is reset before each request (curl_easy_reset keeps the
** connection cache) so that no option of one request leaks into the next,
** e.g. a POST body into a following GET.
*/
#include "ctl_http.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* No total timeout: a big simulation or prediction is computed before the
** first byte and may legitimately take a while. But a transfer that moves
** nothing for CTL_STALL_S is given up (exit 3), so that a hung daemon cannot
** hold a script, or a cluster allocation, forever. */
#define CTL_CONNECT_TIMEOUT_S 10L
#define CTL_STALL_S           600L

int ctl_http_init(ctl_http *h, const char *base, const char *token)
{
    memset(h, 0, sizeof *h);
    size_t n = strlen(base);
    while (n && base[n - 1] == '/') n--; /* "http://host/" + "/v1/..." would double the slash */
    h->base = malloc(n + 1);
    h->curl = curl_easy_init();
    if (token && *token) h->token = strdup(token);
    if (!h->base || !h->curl || (token && *token && !h->token)) {
        ctl_http_free(h);
        return -1;
    }
    memcpy(h->base, base, n);
    h->base[n] = '\0';
    return 0;
}

void ctl_http_free(ctl_http *h)
{
    if (h->curl) curl_easy_cleanup(h->curl);
    free(h->base);
    free(h->token);
    memset(h, 0, sizeof *h);
}

/* CURLOPT_WRITEFUNCTION: append to the response body, keeping a NUL after it. */
static size_t ctl_http_write(char *data, size_t size, size_t nmemb, void *arg)
{
    ctl_response *res = arg;
    size_t n = size * nmemb;
    char *p = realloc(res->body, res->len + n + 1);
    if (!p) return 0; /* makes curl fail the transfer with CURLE_WRITE_ERROR */
    memcpy(p + res->len, data, n);
    res->body = p;
    res->len += n;
    p[res->len] = '\0';
    return n;
}

/* The request's header list: auth, body type, and no "Expect: 100-continue"
** (which would stall every large model upload for a round trip). */
static struct curl_slist *ctl_http_headers(const ctl_http *h, const char *ctype)
{
    char line[1200];
    struct curl_slist *list = curl_slist_append(NULL, "Expect:"), *next;
    if (list && h->token) {
        snprintf(line, sizeof line, "Authorization: Bearer %s", h->token);
        if (!(next = curl_slist_append(list, line))) goto oom;
        list = next;
    }
    if (list && ctype) {
        snprintf(line, sizeof line, "Content-Type: %s", ctype);
        if (!(next = curl_slist_append(list, line))) goto oom;
        list = next;
    }
    return list;
oom:
    curl_slist_free_all(list);
    return NULL;
}

/* Apply this request's options to the (freshly reset) handle. */
static void ctl_http_setup(ctl_http *h, const char *method, const char *url,
                           struct curl_slist *headers, const void *body, size_t len,
                           ctl_response *res, char *errbuf)
{
    CURL *c = h->curl;
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_HTTPHEADER, headers);
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, ctl_http_write);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, res);
    curl_easy_setopt(c, CURLOPT_ERRORBUFFER, errbuf);
    curl_easy_setopt(c, CURLOPT_CONNECTTIMEOUT, CTL_CONNECT_TIMEOUT_S);
    curl_easy_setopt(c, CURLOPT_LOW_SPEED_LIMIT, 1L);
    curl_easy_setopt(c, CURLOPT_LOW_SPEED_TIME, CTL_STALL_S);
    curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(c, CURLOPT_USERAGENT, "pendulumctl/1");
    /* PUT and PATCH send their body as a POST does, under their own method */
    if (!strcmp(method, "POST") || body) {
        curl_easy_setopt(c, CURLOPT_POST, 1L);
        curl_easy_setopt(c, CURLOPT_POSTFIELDS, body ? body : "");
        curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)(body ? len : 0));
    }
    if (strcmp(method, "GET") != 0 && strcmp(method, "POST") != 0)
        curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, method);
}

int ctl_http_request(ctl_http *h, const char *method, const char *path, const char *ctype,
                     const void *body, size_t len, ctl_response *res, char *err, size_t errlen)
{
    char errbuf[CURL_ERROR_SIZE] = "";
    size_t ulen = strlen(h->base) + strlen(path) + 1;
    char *url = malloc(ulen);
    struct curl_slist *headers = ctl_http_headers(h, body ? ctype : NULL);
    memset(res, 0, sizeof *res);
    if (!url || !headers) {
        snprintf(err, errlen, "out of memory");
        free(url);
        curl_slist_free_all(headers);
        return -1;
    }
    snprintf(url, ulen, "%s%s", h->base, path);
    curl_easy_reset(h->curl);
    ctl_http_setup(h, method, url, headers, body, len, res, errbuf);
    CURLcode rc = curl_easy_perform(h->curl);
    if (rc == CURLE_OK) {
        char *ct = NULL;
        curl_easy_getinfo(h->curl, CURLINFO_RESPONSE_CODE, &res->status);
        if (curl_easy_getinfo(h->curl, CURLINFO_CONTENT_TYPE, &ct) == CURLE_OK && ct)
            res->content_type = strdup(ct);
        if (!res->body) res->body = calloc(1, 1); /* an empty body is still a string */
    } else {
        snprintf(err, errlen, "%s: %s", url, errbuf[0] ? errbuf : curl_easy_strerror(rc));
    }
    free(url);
    curl_slist_free_all(headers);
    if (rc == CURLE_OK && res->body) return 0;
    if (rc == CURLE_OK) snprintf(err, errlen, "out of memory");
    ctl_response_free(res);
    return -1;
}

char *ctl_http_escape(ctl_http *h, const char *s) { return curl_easy_escape(h->curl, s, 0); }

int ctl_response_is_json(const ctl_response *res)
{
    const char *ct = res->content_type;
    return ct &&
           (!strncmp(ct, "application/json", 16) || !strncmp(ct, "application/problem+json", 24));
}

void ctl_response_free(ctl_response *res)
{
    free(res->body);
    free(res->content_type);
    memset(res, 0, sizeof *res);
}
