/*
** metrics.c: Prometheus counters and histograms (see metrics.h).
**
** Per route: a small open list of (status, count) pairs (a route answers
** with a handful of statuses) and one latency histogram over all statuses.
*/
#include "metrics.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>

#define METRICS_STATUSES 16

static const double metrics_bounds[] = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                        0.1,    0.25,  0.5,    1.0,   2.5,  5.0,   10.0};
#define METRICS_BUCKETS (sizeof metrics_bounds / sizeof metrics_bounds[0])

typedef struct metrics_route {
    int status[METRICS_STATUSES];
    unsigned long long count[METRICS_STATUSES];
    int nstatus;
    unsigned long long bucket[METRICS_BUCKETS]; /* non-cumulative here */
    unsigned long long total;
    double sum;
} metrics_route;

struct metrics {
    pthread_mutex_t mu;
    int nroutes;
    const char *const *methods;
    const char *const *patterns;
    metrics_route *r; /* nroutes + 1: the last is "unmatched" */
    unsigned long long nonfinite;
};

metrics *metrics_new(int nroutes, const char *const *methods, const char *const *patterns)
{
    metrics *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->r = calloc((size_t)nroutes + 1, sizeof *m->r);
    if (!m->r) {
        free(m);
        return NULL;
    }
    pthread_mutex_init(&m->mu, NULL);
    m->nroutes = nroutes;
    m->methods = methods;
    m->patterns = patterns;
    return m;
}

void metrics_free(metrics *m)
{
    if (!m) return;
    pthread_mutex_destroy(&m->mu);
    free(m->r);
    free(m);
}

void metrics_observe(metrics *m, int route, int status, double seconds)
{
    if (route < 0 || route >= m->nroutes) route = m->nroutes;
    pthread_mutex_lock(&m->mu);
    metrics_route *r = &m->r[route];
    int i = 0;
    while (i < r->nstatus && r->status[i] != status) i++;
    if (i == r->nstatus && r->nstatus < METRICS_STATUSES) r->status[r->nstatus++] = status;
    if (i < r->nstatus) r->count[i]++;
    size_t b = 0;
    while (b < METRICS_BUCKETS && seconds > metrics_bounds[b]) b++;
    if (b < METRICS_BUCKETS) r->bucket[b]++;
    r->total++;
    r->sum += seconds;
    pthread_mutex_unlock(&m->mu);
}

void metrics_add_nonfinite(metrics *m, long n)
{
    if (n <= 0) return;
    pthread_mutex_lock(&m->mu);
    m->nonfinite += (unsigned long long)n;
    pthread_mutex_unlock(&m->mu);
}

int metrics_write_sample(FILE *out, const char *name, const char *type, const char *help,
                         const char *labels, double value)
{
    int rc = 0;
    if (help) rc |= fprintf(out, "# HELP %s %s\n# TYPE %s %s\n", name, help, name, type) < 0;
    /* Integers print as integers; the range check first, because converting
    ** a double outside long long's range is undefined behaviour. */
    if (fabs(value) < 9.2e18 && value == (double)(long long)value)
        rc |= fprintf(out, "%s%s%s%s %lld\n", name, *labels ? "{" : "", labels, *labels ? "}" : "",
                      (long long)value) < 0;
    else
        rc |= fprintf(out, "%s%s%s%s %.9g\n", name, *labels ? "{" : "", labels, *labels ? "}" : "",
                      value) < 0;
    return rc ? -1 : 0;
}

static void metrics_labels(const metrics *m, int i, char *buf, size_t size)
{
    if (i == m->nroutes)
        snprintf(buf, size, "method=\"\",route=\"unmatched\"");
    else
        snprintf(buf, size, "method=\"%s\",route=\"%s\"", m->methods[i], m->patterns[i]);
}

int metrics_write(metrics *m, FILE *out)
{
    char labels[256], l2[320];
    int rc = 0;
    pthread_mutex_lock(&m->mu);
    rc |= fprintf(out, "# HELP pendulumd_http_requests_total HTTP requests by route and status.\n"
                       "# TYPE pendulumd_http_requests_total counter\n") < 0;
    for (int i = 0; i <= m->nroutes; i++) {
        metrics_labels(m, i, labels, sizeof labels);
        for (int k = 0; k < m->r[i].nstatus; k++) {
            snprintf(l2, sizeof l2, "%s,status=\"%d\"", labels, m->r[i].status[k]);
            rc |= metrics_write_sample(out, "pendulumd_http_requests_total", "counter", NULL, l2,
                                       (double)m->r[i].count[k]);
        }
    }
    rc |= fprintf(out, "# HELP pendulumd_http_request_duration_seconds Time from the first byte "
                       "of a request to its response being queued.\n"
                       "# TYPE pendulumd_http_request_duration_seconds histogram\n") < 0;
    for (int i = 0; i <= m->nroutes; i++) {
        const metrics_route *r = &m->r[i];
        unsigned long long cum = 0;
        if (!r->total) continue;
        metrics_labels(m, i, labels, sizeof labels);
        for (size_t b = 0; b < METRICS_BUCKETS; b++) {
            cum += r->bucket[b];
            rc |=
                fprintf(out, "pendulumd_http_request_duration_seconds_bucket{%s,le=\"%g\"} %llu\n",
                        labels, metrics_bounds[b], cum) < 0;
        }
        rc |= fprintf(out,
                      "pendulumd_http_request_duration_seconds_bucket{%s,le=\"+Inf\"} %llu\n"
                      "pendulumd_http_request_duration_seconds_sum{%s} %.9g\n"
                      "pendulumd_http_request_duration_seconds_count{%s} %llu\n",
                      labels, r->total, labels, r->sum, labels, r->total) < 0;
    }
    rc |= metrics_write_sample(out, "pendulumd_nonfinite_values_total", "counter",
                               "Non-finite numbers written as null in responses.", "",
                               (double)m->nonfinite);
    pthread_mutex_unlock(&m->mu);
    return rc ? -1 : 0;
}
