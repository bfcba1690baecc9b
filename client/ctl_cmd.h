/*
** ctl_cmd.h: what every pendulumctl subcommand shares: the context, the
** exit codes, requests that report their own errors, and the subcommands
** that work on simulations and models alike (status, list, delete).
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
} ctl;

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

/* The flag tables every command accepts, and the shared subcommands. */
extern const ctl_flag ctl_cmd_global_flags[];
extern const ctl_command ctl_cmd_status, ctl_cmd_list, ctl_cmd_delete, ctl_cmd_health;

#endif
