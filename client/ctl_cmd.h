/*
** ctl_cmd.h: what every pendulumctl subcommand shares: the context, the
** exit codes, requests that report their own errors, and the subcommands
** that work on simulations and models alike (list, delete; status and
** wait, which route every kind of id, are ctl_jobs.h's).
**
** Exit codes are part of the interface (scripts and the Slurm job rely on
** them): 0 success, 1 the server refused or the job failed/was cancelled,
** 2 usage or local input error, 3 the server could not be reached.
*/
#ifndef CTL_CMD_H
#define CTL_CMD_H

#include <jansson.h>

#include "ctl_args.h"
#include "ctl_http.h"

enum { CTL_OK = 0, CTL_EFAIL = 1, CTL_EUSAGE = 2, CTL_ECONN = 3 };

typedef struct {
    ctl_http http;
    const char *cmd; /* subcommand name, for messages */
    int json;        /* --json: print the server's documents as they are */
    int csv;         /* --csv: trajectories as CSV (commands that have it) */
    int tty;         /* stdout is a terminal */
    double line_at;  /* when a wait last wrote a plain progress line (ctl_cmd_now) */
} ctl;

/* A wait into a pipe or file writes a line when the job's status or phase
** changes, and otherwise at most one every CTL_LINE_SECONDS: a log of a
** long job stays short (a terminal keeps its live line). */
#define CTL_LINE_SECONDS 10.0

typedef struct {
    const char *name;
    const char *synopsis; /* arguments, for the usage line */
    const char *summary;
    const ctl_flag *flags; /* its own flags */
    const ctl_flag *extra; /* a shared table it also takes, or NULL */
    int (*run)(ctl *c, const ctl_args *a);
} ctl_command;

/* "pendulumctl CMD: message" and a pointer to --help on stderr; returns
** CTL_EUSAGE. */
int ctl_cmd_usage_error(const ctl *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Send a request (body: JSON document or NULL) and check it: on a 2xx
** response fills *res and returns CTL_OK; otherwise prints the error (the
** problem's title and field messages on stderr, and with --json also the
** document on stdout) and returns CTL_EFAIL or CTL_ECONN, *res empty. */
int ctl_cmd_call(ctl *c, const char *method, const char *path, const json_t *body,
                 ctl_response *res);

/* The same with a raw body of type ctype. */
int ctl_cmd_call_raw(ctl *c, const char *method, const char *path, const char *ctype,
                     const void *data, size_t len, ctl_response *res);

/* The request without the check: 0 with *res filled whatever the status,
** or CTL_ECONN after printing why. For callers that handle statuses
** themselves (wait retries a 503). */
int ctl_cmd_send(ctl *c, const char *method, const char *path, const char *ctype, const void *data,
                 size_t len, ctl_response *res);

/* Print a 2xx response (freed here) as it came with --json or --csv, else
** its document with render. The exit code. */
int ctl_cmd_print(ctl *c, ctl_response *res, void (*render)(FILE *, const json_t *));

/* GET path and print it as ctl_cmd_print does. */
int ctl_cmd_show(ctl *c, const char *path, void (*render)(FILE *, const json_t *));

/* The end of a followed job (doc: its last document): CTL_OK when it
** succeeded, else CTL_EFAIL after "pendulumctl CMD: KIND ID failed: WHY"
** (or "was cancelled") on stderr. */
int ctl_cmd_job_outcome(const ctl *c, const char *kind, const char *id, const json_t *doc);

/* Print the error for a non-2xx response; returns CTL_EFAIL. */
int ctl_cmd_report(const ctl *c, const ctl_response *res);

/* Parse a 2xx response's JSON into *doc (caller decrefs). Returns CTL_OK,
** or CTL_EFAIL after a message when the body is not JSON. */
int ctl_cmd_doc(const ctl *c, const ctl_response *res, json_t **doc);

/* prefix + id (escaped as one path segment) + suffix into buf. Returns 0,
** or CTL_EUSAGE after a message when it does not fit. */
int ctl_cmd_path(ctl *c, char *buf, size_t len, const char *prefix, const char *id,
                 const char *suffix);

/* Is id a simulation's (sim_...) rather than a model's id or name? */
int ctl_cmd_is_simulation(const char *id);

/* Up to want items (0: all) of the collection at base (filter: "&k=v..."
** or ""), following next_cursor, appended to items. */
int ctl_cmd_collect(ctl *c, const char *base, const char *filter, long long want, json_t *items);

/* Up to limit items (0: all) of the collection at base as ctl_cmd_collect
** gathers them, printed as {"items": [...]} with --json, else with render
** (given the items array). The exit code. */
int ctl_cmd_list_of(ctl *c, const char *base, const char *filter, long long limit,
                    void (*render)(FILE *, const json_t *));

/* The list filters of a that are in which (CTL_FILTER_* bits) as
** "&tag=..&tag=..&status=.." (escaped) into buf: ctl_cmd_filter_flags
** --tag (repeatable), --status, --name-prefix, --created-after,
** --created-before. The server judges the values. CTL_OK, or CTL_EUSAGE
** after a message when they do not fit. */
enum {
    CTL_FILTER_TAG = 1,
    CTL_FILTER_STATUS = 2,
    CTL_FILTER_NAME = 4,
    CTL_FILTER_TIME = 8,
    CTL_FILTER_ALL = 15
};
int ctl_cmd_filters(ctl *c, const ctl_args *a, int which, char *buf, size_t len);

/* --limit N (20 by default, at least 1) and --all (0: every one) of a
** list: CTL_OK, or CTL_EUSAGE after a message. */
int ctl_cmd_limit(ctl *c, const ctl_args *a, long long *limit);

/* Should a wait into a pipe write a line now? Always when changed (the
** status or phase moved), else when moved (anything else did) and
** CTL_LINE_SECONDS have passed since the last line; a yes restarts the
** clock. */
int ctl_cmd_line_due(ctl *c, int changed, int moved);

/* Member key of a and of b the same (both absent counts as the same,
** which json_equal does not say)? */
int ctl_cmd_same(const json_t *a, const json_t *b, const char *key);

/* ---- waiting on jobs (models, fits) ---- */

void ctl_cmd_sleep(double seconds);
double ctl_cmd_now(void); /* a monotonic clock, in seconds */

/* GET path as a document (*doc, caller decrefs), retrying 503s quietly
** (a busy database, a daemon restarting: a job survives both, so does a
** wait). CTL_OK, or the code after the error was reported. */
int ctl_cmd_fetch(ctl *c, const char *path, json_t **doc);

/* Is a job status final (succeeded, failed, cancelled)? */
int ctl_cmd_job_done(const char *status);

/* What a wait follows: the collection ("/v1/models/"), the word for
** messages ("model") and how each poll's document is shown (last: the
** previous poll's, NULL at first). */
typedef struct {
    const char *prefix, *kind;
    void (*progress)(ctl *c, const char *id, const json_t *doc, const json_t *last);
} ctl_job;

/* Poll the job's document every interval seconds until its status is
** final (or timeout seconds pass, 0: never: CTL_EFAIL after a message).
** *last receives the final document (caller decrefs; may be set on error). */
int ctl_cmd_follow(ctl *c, const ctl_job *job, const char *id, double interval, double timeout,
                   json_t **last);

/* --interval (0.5 s by default, 0.01 to 3600) and --timeout (0: never)
** from a, checked: CTL_OK or CTL_EUSAGE after a message. */
int ctl_cmd_wait_opts(ctl *c, const ctl_args *a, double *interval, double *timeout);

/* The flag tables every command accepts, and the shared subcommands. */
extern const ctl_flag ctl_cmd_global_flags[];
extern const ctl_flag ctl_cmd_filter_flags[]; /* --tag ... --created-before (list filters) */
extern const ctl_command ctl_cmd_list, ctl_cmd_delete, ctl_cmd_health;

#endif
