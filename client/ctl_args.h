/*
** ctl_args.h: command-line flags for pendulumctl, driven by tables.
**
** Each subcommand declares its flags once, in a ctl_flag table; the same
** table parses argv, prints the usage text and, for flags that name a
** path, writes the value into the request body. So `--lr 1e-3` is nothing
** more than "set training.lr to 0.001", and a new field of the API needs
** one table row (or no change at all: `--set training.lambda_ic=10`).
*/
#ifndef CTL_ARGS_H
#define CTL_ARGS_H

#include <stddef.h>
#include <stdio.h>

#include <jansson.h>

typedef enum {
    CTL_BOOL, /* no value */
    CTL_STR,  /* any text */
    CTL_INT,  /* a whole number */
    CTL_REAL, /* a finite number */
    CTL_SET   /* PATH=VALUE, the value parsed as JSON when it is JSON, else a string */
} ctl_kind;

typedef struct {
    const char *name; /* without the leading "--"; NULL ends a table */
    ctl_kind kind;
    const char *path;    /* body path set from the value (ctl_spec_set syntax), or NULL */
    const char *metavar; /* the value's name in the usage text */
    const char *help;
} ctl_flag;

#define CTL_MAX_POS 8
#define CTL_MAX_SET 64

typedef struct {
    const char *pos[CTL_MAX_POS]; /* positional arguments, in order */
    int npos;
    struct {
        const ctl_flag *flag;
        const char *val; /* "1" for CTL_BOOL; borrowed from argv */
    } set[CTL_MAX_SET];  /* flags as given, in order (later ones win) */
    int nset;
} ctl_args;

/* Parse argv[0..argc) against the NULL-terminated list of tables (flags
** may come in any order, mixed with positionals; "--" ends the flags;
** "--name=value" and "--name value" both work; -h and -o stand for --help
** and --output). Returns 0, or -1 after writing the reason to err. */
int ctl_args_parse(ctl_args *a, int argc, char **argv, const ctl_flag *const *tables, char *err,
                   size_t errlen);

/* The last value given for flag name, or NULL. */
const char *ctl_args_get(const ctl_args *a, const char *name);

/* Every value given for flag name (a repeatable flag such as --tag), in
** order, into out[max] (borrowed from argv); returns how many were given
** (more than max when some did not fit). */
int ctl_args_all(const ctl_args *a, const char *name, const char **out, int max);

/* Flag name as a number: 0 with *out set (left alone when the flag is
** absent), -1 after writing to err when it does not parse. */
int ctl_args_real(const ctl_args *a, const char *name, double *out, char *err, size_t errlen);
int ctl_args_int(const ctl_args *a, const char *name, long long *out, char *err, size_t errlen);

/* Write every given flag of table (NULL: of any table) that has a path, and
** every --set, into body in command-line order. Returns 0, or -1 after
** writing to err. */
int ctl_args_apply(const ctl_args *a, const ctl_flag *table, json_t *body, char *err,
                   size_t errlen);

/* Usage lines for a table: "  --name METAVAR   help". */
void ctl_args_usage(FILE *out, const ctl_flag *table);

#endif
