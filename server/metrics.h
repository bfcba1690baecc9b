/*
** metrics.h: request counters and latency histograms for GET /metrics, in
** the Prometheus text exposition format (version 0.0.4).
**
** The HTTP layer reports every finished request here with the index of the
** route it matched (the route table is fixed at start-up, so the label set
** is bounded: a client cannot create series by inventing URLs). Gauges that
** live elsewhere (jobs by state, queue depth) are written by their owner
** with metrics_write_gauge at scrape time. Thread-safe: one mutex.
*/
#ifndef METRICS_H
#define METRICS_H

#include <stdio.h>

typedef struct metrics metrics;

/* Counters for nroutes routes, labelled by methods[i] and patterns[i] (the
** arrays must outlive the metrics); requests that matched no route are
** counted under route="unmatched". NULL when memory ran out. */
metrics *metrics_new(int nroutes, const char *const *methods, const char *const *patterns);
void metrics_free(metrics *m);

/* One finished request: route index (or -1), HTTP status, duration. */
void metrics_observe(metrics *m, int route, int status, double seconds);

/* Count a non-finite number written as null in a response. */
void metrics_add_nonfinite(metrics *m, long n);

/* The request counters and histograms in exposition format. Returns 0, or
** -1 on a write error. */
int metrics_write(metrics *m, FILE *out);

/* One gauge or counter sample with its HELP and TYPE lines when help is not
** NULL (write HELP/TYPE once, then further samples with help = NULL).
** labels is "" or `key="value",...`. */
int metrics_write_sample(FILE *out, const char *name, const char *type, const char *help,
                         const char *labels, double value);

#endif
