/*
** ctl_args.c: table-driven flags (see ctl_args.h).
*/
#include "ctl_args.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "ctl_spec.h"

static const ctl_flag *ctl_args_find(const ctl_flag *const *tables, const char *name, size_t n)
{
    for (; *tables; tables++)
        for (const ctl_flag *f = *tables; f->name; f++)
            if (strlen(f->name) == n && !strncmp(f->name, name, n)) return f;
    return NULL;
}

/* One "--flag[=value]" at argv[*i]; takes the next argument as its value
** when the flag needs one and no '=' was given. */
static int ctl_args_flag(ctl_args *a, int argc, char **argv, int *i, const ctl_flag *const *tables,
                         char *err, size_t errlen)
{
    const char *arg = argv[*i];
    if (!strcmp(arg, "-h")) arg = "--help";
    const char *name = arg + 2, *eq = strchr(name, '=');
    size_t n = eq ? (size_t)(eq - name) : strlen(name);
    const ctl_flag *f = !strcmp(argv[*i], "-o") ? ctl_args_find(tables, "output", 6)
                                                : ctl_args_find(tables, name, n);
    if (!f || (arg[1] != '-' && strcmp(argv[*i], "-o") != 0)) {
        snprintf(err, errlen, "unknown option '%s'", argv[*i]);
        return -1;
    }
    const char *val = eq ? eq + 1 : "1";
    if (f->kind == CTL_BOOL && eq) {
        snprintf(err, errlen, "--%s takes no value", f->name);
        return -1;
    }
    if (f->kind != CTL_BOOL && !eq) {
        if (*i + 1 >= argc) {
            snprintf(err, errlen, "--%s needs a value (%s)", f->name, f->metavar);
            return -1;
        }
        val = argv[++*i];
    }
    if (a->nset == CTL_MAX_SET) {
        snprintf(err, errlen, "too many options");
        return -1;
    }
    a->set[a->nset].flag = f;
    a->set[a->nset++].val = val;
    return 0;
}

int ctl_args_parse(ctl_args *a, int argc, char **argv, const ctl_flag *const *tables, char *err,
                   size_t errlen)
{
    int flags_done = 0;
    memset(a, 0, sizeof *a);
    for (int i = 0; i < argc; i++) {
        const char *arg = argv[i];
        if (!flags_done && !strcmp(arg, "--")) {
            flags_done = 1;
        } else if (!flags_done && arg[0] == '-' && arg[1]) { /* "-" alone is stdin */
            if (ctl_args_flag(a, argc, argv, &i, tables, err, errlen)) return -1;
        } else if (a->npos == CTL_MAX_POS) {
            snprintf(err, errlen, "too many arguments");
            return -1;
        } else {
            a->pos[a->npos++] = arg;
        }
    }
    return 0;
}

const char *ctl_args_get(const ctl_args *a, const char *name)
{
    for (int i = a->nset - 1; i >= 0; i--)
        if (!strcmp(a->set[i].flag->name, name)) return a->set[i].val;
    return NULL;
}

int ctl_args_all(const ctl_args *a, const char *name, const char **out, int max)
{
    int n = 0;
    for (int i = 0; i < a->nset; i++)
        if (!strcmp(a->set[i].flag->name, name)) {
            if (n < max) out[n] = a->set[i].val;
            n++;
        }
    return n;
}

/* s as a finite double, the whole of it. */
static int ctl_parse_real(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || errno || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

static int ctl_parse_int(const char *s, long long *out)
{
    char *end;
    errno = 0;
    long long v = strtoll(s, &end, 10);
    if (end == s || *end || errno) return -1;
    *out = v;
    return 0;
}

int ctl_args_real(const ctl_args *a, const char *name, double *out, char *err, size_t errlen)
{
    const char *s = ctl_args_get(a, name);
    if (!s || !ctl_parse_real(s, out)) return 0;
    snprintf(err, errlen, "--%s must be a number, got '%s'", name, s);
    return -1;
}

int ctl_args_int(const ctl_args *a, const char *name, long long *out, char *err, size_t errlen)
{
    const char *s = ctl_args_get(a, name);
    if (!s || !ctl_parse_int(s, out)) return 0;
    snprintf(err, errlen, "--%s must be a whole number, got '%s'", name, s);
    return -1;
}

/* The JSON value for a flag's text, or NULL when it does not parse. */
static json_t *ctl_args_value(ctl_kind kind, const char *s)
{
    double d;
    long long n;
    switch (kind) {
    case CTL_BOOL: return json_true();
    case CTL_STR: return json_string(s);
    case CTL_INT: return ctl_parse_int(s, &n) ? NULL : json_integer((json_int_t)n);
    case CTL_REAL: return ctl_parse_real(s, &d) ? NULL : json_real(d);
    case CTL_SET: break;
    }
    json_t *v = json_loads(s, JSON_DECODE_ANY, NULL);
    return v ? v : json_string(s); /* --set name=tiny-1 needs no quotes */
}

/* Write one flag's value at path. */
static int ctl_args_put(json_t *body, const char *path, ctl_kind kind, const char *text,
                        const char *flag, char *err, size_t errlen)
{
    json_t *v = ctl_args_value(kind, text);
    if (!v) {
        snprintf(err, errlen, "--%s must be %s, got '%s'", flag,
                 kind == CTL_INT ? "a whole number" : "a number", text);
        return -1;
    }
    if (ctl_spec_set(body, path, v)) {
        snprintf(err, errlen, "--%s: cannot set '%s' in this spec", flag, path);
        return -1;
    }
    return 0;
}

static int ctl_args_in(const ctl_flag *table, const ctl_flag *f)
{
    for (const ctl_flag *t = table; t->name; t++)
        if (t == f) return 1;
    return 0;
}

int ctl_args_apply(const ctl_args *a, const ctl_flag *table, json_t *body, char *err, size_t errlen)
{
    for (int i = 0; i < a->nset; i++) {
        const ctl_flag *f = a->set[i].flag;
        const char *val = a->set[i].val;
        if (table && !ctl_args_in(table, f)) continue;
        if (f->kind == CTL_SET) {
            char path[128];
            const char *eq = strchr(val, '=');
            if (!eq || eq == val || (size_t)(eq - val) >= sizeof path) {
                snprintf(err, errlen, "--%s wants PATH=VALUE, got '%s'", f->name, val);
                return -1;
            }
            snprintf(path, sizeof path, "%.*s", (int)(eq - val), val);
            if (ctl_args_put(body, path, f->kind, eq + 1, f->name, err, errlen)) return -1;
        } else if (f->path && ctl_args_put(body, f->path, f->kind, val, f->name, err, errlen)) {
            return -1;
        }
    }
    return 0;
}

void ctl_args_usage(FILE *out, const ctl_flag *table)
{
    for (const ctl_flag *f = table; f->name; f++) {
        char left[64];
        snprintf(left, sizeof left, "--%s%s%s", f->name, f->kind == CTL_BOOL ? "" : " ",
                 f->kind == CTL_BOOL ? "" : f->metavar);
        fprintf(out, "  %-24s %s\n", left, f->help);
    }
}
