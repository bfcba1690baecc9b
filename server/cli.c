/*
** cli.c: `pendulumd simulate` (see cli.h).
*/
#include "cli.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "render.h"
#include "spec.h"

#define CLI_MAX_INPUT (256u << 20) /* 256 MiB: far above any sane spec */

int cli_read_all(FILE *f, size_t max, char **buf, size_t *len)
{
    size_t cap = 4096, n = 0;
    char *b = malloc(cap);
    if (!b) return -1;
    for (;;) {
        if (n + 1 >= cap) {
            char *nb = cap > max ? NULL : realloc(b, cap * 2);
            if (!nb) {
                free(b);
                return cap > max ? -2 : -1;
            }
            b = nb;
            cap *= 2;
        }
        size_t got = fread(b + n, 1, cap - n - 1, f);
        n += got;
        if (got == 0) break;
    }
    if (ferror(f)) {
        free(b);
        return -1;
    }
    if (n > max) {
        free(b);
        return -2;
    }
    b[n] = '\0';
    *buf = b;
    *len = n;
    return 0;
}

static void cli_simulate_usage(FILE *out)
{
    fputs("usage: pendulumd simulate [SPEC.json | -] [--format json|csv] [--max-points N]\n"
          "  Runs one RK simulation of the dual-spring pendulum. The spec (the body of\n"
          "  POST /v1/simulations) is read from SPEC.json, or stdin when absent or '-'.\n"
          "  --format json   the result document (default)\n"
          "  --format csv    t,x,theta,v,omega,energy with a header row\n"
          "  --max-points N  refuse specs asking for more than N output times (100000)\n"
          "Exit status: 0 success, 1 the solver stopped early, 2 invalid spec or usage.\n",
          out);
}

typedef struct {
    const char *path;
    int csv;
    spec_limits lim;
} cli_simulate_args;

static int cli_simulate_parse_args(int argc, char **argv, cli_simulate_args *a)
{
    a->path = "-";
    a->csv = 0;
    spec_limits_default(&a->lim);
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        if (!strcmp(arg, "--help") || !strcmp(arg, "-h")) {
            cli_simulate_usage(stdout);
            exit(0);
        } else if (!strcmp(arg, "--format") && i + 1 < argc) {
            const char *f = argv[++i];
            if (strcmp(f, "json") != 0 && strcmp(f, "csv") != 0) {
                fprintf(stderr, "pendulumd simulate: --format must be json or csv, got '%s'\n", f);
                return -1;
            }
            a->csv = !strcmp(f, "csv");
        } else if (!strcmp(arg, "--max-points") && i + 1 < argc) {
            char *end;
            long n = strtol(argv[++i], &end, 10);
            if (*end || n < 1) {
                fprintf(stderr, "pendulumd simulate: --max-points must be a positive integer\n");
                return -1;
            }
            a->lim.max_points = (size_t)n;
        } else if (arg[0] == '-' && arg[1] != '\0') {
            fprintf(stderr, "pendulumd simulate: unknown option '%s'\n", arg);
            cli_simulate_usage(stderr);
            return -1;
        } else {
            a->path = arg;
        }
    }
    return 0;
}

/* Load and validate the spec; prints the errors and returns -1 when bad. */
static int cli_load_spec(const cli_simulate_args *a, sim_spec *spec)
{
    char *buf = NULL, msg[4096];
    size_t len = 0;
    spec_errors err = {0};
    FILE *f = strcmp(a->path, "-") ? fopen(a->path, "rb") : stdin;
    if (!f) {
        fprintf(stderr, "pendulumd simulate: cannot open %s: %s\n", a->path, strerror(errno));
        return -1;
    }
    int rc = cli_read_all(f, CLI_MAX_INPUT, &buf, &len);
    if (f != stdin) fclose(f);
    if (rc) {
        fprintf(stderr, "pendulumd simulate: cannot read %s\n", a->path);
        return -1;
    }
    json_t *root = spec_load(buf, len, &err);
    free(buf);
    if (root && spec_parse_simulation(root, &a->lim, spec, NULL, &err) == SPEC_OK) {
        json_decref(root);
        return 0;
    }
    json_decref(root);
    spec_errors_format(&err, msg, sizeof msg);
    fprintf(stderr, "pendulumd simulate: invalid spec: %s\n", msg);
    return -1;
}

static int cli_write_result(const sim_spec *spec, const sim_result *res, int csv)
{
    if (csv) return render_sim_csv(res, stdout);
    json_t *doc = render_sim_result(spec, res, 1);
    int rc = doc ? json_dumpf(doc, stdout, RENDER_JSON_FLAGS) : -1;
    json_decref(doc);
    if (rc == 0 && fputc('\n', stdout) == EOF) rc = -1;
    return rc;
}

int cli_simulate(int argc, char **argv)
{
    cli_simulate_args a;
    sim_spec spec;
    sim_result res;
    sim_spec_default(&spec);
    if (cli_simulate_parse_args(argc, argv, &a) || cli_load_spec(&a, &spec)) {
        sim_spec_free(&spec);
        return 2;
    }
    if (sim_run(&spec, &res)) {
        fprintf(stderr, "pendulumd simulate: out of memory\n");
        sim_spec_free(&spec);
        return 1;
    }
    int rc = cli_write_result(&spec, &res, a.csv);
    if (rc || fflush(stdout)) fprintf(stderr, "pendulumd simulate: error writing the result\n");
    if (res.status != ODE_SUCCESS)
        fprintf(stderr, "pendulumd simulate: solver stopped early: %s\n", ode_status_name(res.status));
    int status = (rc || res.status != ODE_SUCCESS) ? 1 : 0;
    sim_result_free(&res);
    sim_spec_free(&spec);
    return status;
}
