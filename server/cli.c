/*
** cli.c: the offline subcommands `simulate`, `sweep`, `train`, `predict` and
** `fit` (see cli.h). They share the daemon's spec parser and renderers, so a spec or a
** model behaves the same offline and served.
*/
#include "cli.h"

#include <cblas.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <time.h>
#include <unistd.h>
#include <stdlib.h>
#include <string.h>

#include "fits.h"
#include "jtext.h"
#include "model_io.h"
#include "render.h"
#include "spec.h"
#include "sweeps.h"
#include "team.h"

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

/* A whole number in [lo, hi] from a flag's text; 0 on success. */
static int cli_parse_count(const char *text, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    long n = strtol(text, &end, 10);
    if (errno || end == text || *end || n < lo || n > hi) return -1;
    *out = n;
    return 0;
}

static void cli_simulate_usage(FILE *out)
{
    fputs("usage: pendulumd simulate [SPEC.json | -] [--format json|csv|events-csv]\n"
          "                          [--max-points N]\n"
          "  Runs one RK simulation of the dual-spring pendulum. The spec (the body of\n"
          "  POST /v1/simulations) is read from SPEC.json, or stdin when absent or '-'.\n"
          "  --format json        the result document (default), events included\n"
          "  --format csv         t,x,theta,v,omega,energy with a header row\n"
          "  --format events-csv  event,t,x,theta,v,omega: every event's occurrences\n"
          "  --max-points N       refuse specs asking for more than N output times (100000)\n"
          "  \"sensitivities\": [\"k1\", \"y0.theta\"] in the spec adds dy/dq (JSON\n"
          "  \"sensitivities\", CSV columns dx/dk1, dtheta/dk1, ...).\n"
          "Exit status: 0 success or a terminal event's stop (status \"event\"), 1 the\n"
          "solver (or the sensitivities' run) stopped early, 2 invalid spec or usage.\n",
          out);
}

typedef struct {
    const char *path;
    int csv; /* 1: the trajectory as CSV, 2: the events as CSV */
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
            if (strcmp(f, "json") != 0 && strcmp(f, "csv") != 0 && strcmp(f, "events-csv") != 0) {
                fprintf(stderr,
                        "pendulumd simulate: --format must be json, csv or events-csv, got '%s'\n",
                        f);
                return -1;
            }
            a->csv = !strcmp(f, "csv") ? 1 : !strcmp(f, "events-csv") ? 2 : 0;
        } else if (!strcmp(arg, "--max-points") && i + 1 < argc) {
            long n;
            if (cli_parse_count(argv[++i], 1, 100000000L, &n)) {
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

/* Read a whole file ("-" is stdin) into *buf; prints why on failure. */
static int cli_slurp(const char *cmd, const char *path, char **buf, size_t *len)
{
    FILE *f = strcmp(path, "-") ? fopen(path, "rb") : stdin;
    if (!f) {
        fprintf(stderr, "pendulumd %s: cannot open %s: %s\n", cmd, path, strerror(errno));
        return -1;
    }
    int rc = cli_read_all(f, CLI_MAX_INPUT, buf, len);
    if (f != stdin) fclose(f);
    if (rc) fprintf(stderr, "pendulumd %s: cannot read %s\n", cmd, path);
    return rc ? -1 : 0;
}

/* Read and parse a JSON document; prints why on failure. */
static json_t *cli_load_json(const char *cmd, const char *path)
{
    char *buf = NULL, msg[4096];
    size_t len = 0;
    spec_errors err = {0};
    if (cli_slurp(cmd, path, &buf, &len)) return NULL;
    json_t *root = spec_load(buf, len, &err);
    free(buf);
    if (!root) {
        spec_errors_format(&err, msg, sizeof msg);
        fprintf(stderr, "pendulumd %s: invalid spec: %s\n", cmd, msg);
    }
    return root;
}

static void cli_report_errors(const char *cmd, const spec_errors *err)
{
    char msg[4096];
    spec_errors_format(err, msg, sizeof msg);
    fprintf(stderr, "pendulumd %s: invalid spec: %s\n", cmd, msg);
}

/* Load and validate the spec (the body of POST /v1/simulations: its
** name, store and request_id too, though nothing is stored here); prints
** the errors and returns -1 when bad. */
static int cli_load_spec(const cli_simulate_args *a, sim_spec *spec, spec_sim_request *rq)
{
    spec_errors err = {0};
    json_t *root = cli_load_json("simulate", a->path);
    if (!root) return -1;
    spec_status st = spec_parse_sim_request(root, &a->lim, spec, rq, &err);
    json_decref(root);
    if (st != SPEC_OK) cli_report_errors("simulate", &err);
    return st == SPEC_OK ? 0 : -1;
}

/* Print a JSON document on stdout with a newline (jtext.h, as the daemon). */
static int cli_print_json(json_t *doc)
{
    size_t len = 0;
    char *text = jtext_dumps(doc, &len);
    int rc = text && fwrite(text, 1, len, stdout) == len && fputc('\n', stdout) != EOF ? 0 : -1;
    free(text);
    json_decref(doc);
    return rc;
}

static int cli_write_result(const sim_spec *spec, const char *name, const sim_result *res, int csv)
{
    if (csv == 2) return render_sim_events_csv(spec, res, stdout);
    if (csv) return render_sim_csv(res, stdout);
    json_t *doc = render_sim_result(spec, res, 1);
    if (doc && name[0]) json_object_set_new(doc, "name", json_string(name));
    return cli_print_json(doc);
}

/* Whether the sensitivities' own run stopped early (said on stderr). */
static int cli_sensitivities_short(const sim_result *res)
{
    if (!res->n_sens || res->sens_status == ODE_SUCCESS) return 0;
    fprintf(stderr, "pendulumd simulate: the sensitivities stopped early: %s\n",
            ode_status_name(res->sens_status));
    return 1;
}

int cli_simulate(int argc, char **argv)
{
    cli_simulate_args a;
    sim_spec spec;
    sim_result res;
    spec_sim_request rq;
    sim_spec_default(&spec);
    if (cli_simulate_parse_args(argc, argv, &a) || cli_load_spec(&a, &spec, &rq)) {
        sim_spec_free(&spec);
        return 2;
    }
    if (sim_run(&spec, &res)) {
        fprintf(stderr, "pendulumd simulate: out of memory\n");
        sim_spec_free(&spec);
        return 1;
    }
    int rc = cli_write_result(&spec, rq.name, &res, a.csv);
    if (rc || fflush(stdout)) fprintf(stderr, "pendulumd simulate: error writing the result\n");
    /* a terminal event's stop is the run the spec asked for */
    int ended = res.status == ODE_SUCCESS || res.status == ODE_EVENT;
    if (!ended)
        fprintf(stderr, "pendulumd simulate: solver stopped early: %s\n",
                ode_status_name(res.status));
    int status = (rc || !ended) ? 1 : 0;
    if (cli_sensitivities_short(&res)) status = 1;
    sim_result_free(&res);
    sim_spec_free(&spec);
    return status;
}

/* ---- sweep ------------------------------------------------------------- */

static void cli_sweep_usage(FILE *out)
{
    fputs("usage: pendulumd sweep [SPEC.json | -] [--format json|csv]\n"
          "  Runs every simulation of a sweep (the body of POST /v1/sweeps: \"base\",\n"
          "  \"vary\", \"mode\") on every core, validated and computed by the daemon's\n"
          "  own code, and writes its figures, one entry per run.\n"
          "  --format json   {\"n_runs\", \"mode\", \"grid\", \"columns\", \"nonfinite\",\n"
          "                  \"seconds\"} (default), the columns as GET /v1/sweeps/{id}\n"
          "  --format csv    one row per run, a header of the column names\n"
          "Exit status: 0 done (a run's own status is in its column), 1 out of\n"
          "memory or a write error, 2 invalid spec or usage.\n",
          out);
}

/* The sweep's document without the daemon's bookkeeping (id, times, job). */
static json_t *cli_sweep_document(const spec_sweep *sw, json_t *result)
{
    json_t *doc = json_pack("{s:I, s:s}", "n_runs", (json_int_t)sw->n_runs, "mode",
                            spec_sweep_modes[sw->mode]);
    if (doc && sw->mode == SPEC_SWEEP_GRID) json_object_set_new(doc, "grid", sweeps_grid(sw));
    if (doc) json_object_update(doc, result);
    return doc;
}

static int cli_cores(void); /* with train's helpers, below */

/* Compute sw and write it as JSON or CSV; 0, or 1 after a message. */
static int cli_sweep_write(const spec_sweep *sw, int csv)
{
    int stopped = 0;
    char *text = sweeps_run(sw, cli_cores(), 0, NULL, NULL, &stopped);
    json_t *result = text ? json_loads(text, 0, NULL) : NULL;
    free(text);
    if (!result) {
        fprintf(stderr, "pendulumd sweep: out of memory\n");
        return 1;
    }
    int rc = csv ? sweeps_columns_csv(json_object_get(result, "columns"), stdout)
                 : cli_print_json(cli_sweep_document(sw, result));
    json_decref(result);
    if (rc || fflush(stdout)) {
        fprintf(stderr, "pendulumd sweep: error writing the result\n");
        return 1;
    }
    return 0;
}

int cli_sweep(int argc, char **argv)
{
    const char *path = "-";
    int csv = 0;
    spec_limits lim;
    spec_sweep sw;
    spec_errors err = {0};
    spec_limits_default(&lim);
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            cli_sweep_usage(stdout);
            return 0;
        } else if (!strcmp(argv[i], "--format") && i + 1 < argc &&
                   (!strcmp(argv[i + 1], "json") || !strcmp(argv[i + 1], "csv"))) {
            csv = !strcmp(argv[++i], "csv");
        } else if (argv[i][0] == '-' && argv[i][1]) {
            fprintf(stderr, "pendulumd sweep: unexpected argument '%s'\n", argv[i]);
            cli_sweep_usage(stderr);
            return 2;
        } else {
            path = argv[i];
        }
    }
    json_t *root = cli_load_json("sweep", path);
    if (!root) return 2;
    memset(&sw, 0, sizeof sw);
    spec_status st = spec_parse_sweep(root, &lim, &sw, &err);
    json_decref(root);
    int rc = 2;
    if (st != SPEC_OK)
        cli_report_errors("sweep", &err);
    else
        rc = cli_sweep_write(&sw, csv);
    spec_sweep_free(&sw);
    return rc;
}

/* ---- files ------------------------------------------------------------- */

int cli_write_file(const char *path, const void *data, size_t len)
{
    char tmp[4096];
    const char *p = data;
    if (snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid()) >= (int)sizeof tmp) {
        errno = ENAMETOOLONG;
        return -1;
    }
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) return -1;
    while (len > 0) {
        ssize_t w = write(fd, p, len);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) goto fail;
        p += w;
        len -= (size_t)w;
    }
    if (fsync(fd)) goto fail;
    if (close(fd)) {
        fd = -1;
        goto fail;
    }
    if (rename(tmp, path) == 0) return 0;
    fd = -1;
fail:;
    int saved = errno;
    if (fd >= 0) close(fd);
    unlink(tmp);
    errno = saved;
    return -1;
}

/* ---- train ------------------------------------------------------------- */

typedef struct {
    const char *spec_path, *out_path, *checkpoint_path, *resume_path, *init_path;
    int threads;
    spec_limits lim;
} cli_train_args;

static void cli_train_usage(FILE *out)
{
    fputs("usage: pendulumd train SPEC.json|- --out MODEL.bin [--threads N]\n"
          "                       [--checkpoint FILE] [--resume FILE] [--init MODEL.bin]\n"
          "  Trains a PINN on the RK reference of the spec's simulation. The spec:\n"
          "  {\"simulation\": {...}, \"preset\": \"accurate\"|\"paper\", \"network\": {...},\n"
          "   \"training\": {...}} (fields override the preset: see below).\n"
          "  Progress goes to stderr, the JSON report (metrics, timing) to stdout.\n"
          "  --threads N        windows trained side by side, one BLAS thread each (a\n"
          "                     one-window run gives them to BLAS); default training.threads,\n"
          "                     else every core. The model does not depend on it.\n"
          "  --checkpoint FILE  save the training state at most every 30 s (asked every\n"
          "                     training.checkpoint_every epochs) and on SIGINT/SIGTERM\n"
          "  --resume FILE      continue from a checkpoint of the same spec\n"
          "  --init MODEL.bin   start from this model's weights (same architecture): a\n"
          "                     warm start, as \"init_from\" in the daemon\n"
          "Exit status: 0 trained, 1 training failed or was interrupted, 2 invalid input.\n",
          out);
}

/* A field's value of *c as the spec writes it. */
static void cli_field_value(const pinn_config_field *f, const pinn_config *c, char *buf,
                            size_t size)
{
    double v = pinn_config_field_get(c, f);
    if (f->kind == PINN_FIELD_BOOL)
        snprintf(buf, size, "%s", v != 0 ? "true" : "false");
    else
        snprintf(buf, size, f->kind == PINN_FIELD_REAL ? "%g" : "%.0f", v);
}

/* A field's bounds as an interval: "1..15", "(0, inf)", "[0, 1)". */
static void cli_field_bounds(const pinn_config_field *f, char *buf, size_t size)
{
    if (f->kind == PINN_FIELD_BOOL)
        snprintf(buf, size, "true|false");
    else if (f->kind != PINN_FIELD_REAL)
        snprintf(buf, size, "%.0f..%.0f", f->min, f->max);
    else
        snprintf(buf, size, "%c%g, %g%c", f->min_open || isinf(f->min) ? '(' : '[', f->min, f->max,
                 f->max_open || isinf(f->max) ? ')' : ']');
}

/* Every network.* and training.* field (core's table): bounds, defaults. */
static void cli_train_fields(FILE *out)
{
    size_t n;
    const pinn_config_field *fields = pinn_config_fields(&n);
    pinn_config acc, paper;
    pinn_config_preset("accurate", &acc);
    pinn_config_preset("paper", &paper);
    fputs("Fields (bounds; default with the accurate / paper preset):\n", out);
    for (size_t i = 0; i < n; i++) {
        const pinn_config_field *f = &fields[i];
        char name[64], bounds[48], a[32], p[32];
        snprintf(name, sizeof name, "%s.%s", f->section, f->name);
        cli_field_bounds(f, bounds, sizeof bounds);
        cli_field_value(f, &acc, a, sizeof a);
        cli_field_value(f, &paper, p, sizeof p);
        fprintf(out, "  %-27s %-20s %8s / %-8s %s\n", name, bounds, a, p, f->what);
    }
}

static int cli_train_parse_args(int argc, char **argv, cli_train_args *a)
{
    memset(a, 0, sizeof *a);
    spec_limits_default(&a->lim);
    for (int i = 1; i < argc && argv[i]; i++) {
        const char *arg = argv[i], *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(arg, "--help") || !strcmp(arg, "-h")) {
            cli_train_usage(stdout);
            cli_train_fields(stdout);
            exit(0);
        } else if (!strcmp(arg, "--out") && val) {
            a->out_path = argv[++i];
        } else if (!strcmp(arg, "--checkpoint") && val) {
            a->checkpoint_path = argv[++i];
        } else if (!strcmp(arg, "--resume") && val) {
            a->resume_path = argv[++i];
        } else if (!strcmp(arg, "--init") && val) {
            a->init_path = argv[++i];
        } else if (!strcmp(arg, "--threads") && val) {
            long n;
            if (cli_parse_count(argv[++i], 1, PINN_MAX_THREADS, &n)) {
                fprintf(stderr, "pendulumd train: --threads must be an integer from 1 to %d\n",
                        PINN_MAX_THREADS);
                return -1;
            }
            a->threads = (int)n;
        } else if ((arg[0] == '-' && arg[1] != '\0') || a->spec_path) {
            fprintf(stderr, "pendulumd train: unexpected argument '%s'\n", arg);
            cli_train_usage(stderr);
            return -1;
        } else {
            a->spec_path = arg;
        }
    }
    if (!a->spec_path || !a->out_path) {
        fprintf(stderr, "pendulumd train: %s is required\n", a->spec_path ? "--out" : "SPEC");
        cli_train_usage(stderr);
        return -1;
    }
    return 0;
}

static double cli_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* Online CPUs (at least 1). */
static int cli_cores(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n > 0 ? (int)(n > 256 ? 256 : n) : 1;
}

/* Progress and checkpoint state of one `train` run. */
typedef struct {
    double start, last_print, last_checkpoint;
    long work0; /* work done at the first report, when start was taken */
    int started;
    const char *checkpoint_path;
    const atomic_int *stop;
} cli_train_watch;

/* Checkpoint files are written at most this often (and always on a stop). */
#define CLI_CHECKPOINT_SECONDS 30.0

/* A line at most every second and at every phase end: the window that
** reported, and the whole run's pace (windows may train side by side, so
** the rate and ETA are over all of them). */
static int cli_train_progress(const pinn_progress *p, void *ctx)
{
    cli_train_watch *w = ctx;
    double now = cli_now();
    if (!w->started) { /* the pace is measured from the first report (after a resume
                          the run starts past 0) */
        w->started = 1;
        w->work0 = p->work_done;
        w->start = now;
    }
    int last = p->epoch >= p->epochs_total;
    if (!last && now - w->last_print < 1.0) return 0;
    w->last_print = now;
    double dt = now - w->start;
    double rate = dt > 0 ? (double)(p->work_done - w->work0) / dt : 0.0;
    double eta = rate > 0 ? (double)(p->work_total - p->work_done) / rate : 0.0;
    fprintf(stderr,
            "event=progress phase=%s window=%d/%d epoch=%ld/%ld loss=%.4e data=%.4e "
            "physics=%.4e ic=%.4e lr=%.3g work=%ld/%ld windows_in_training=%d epochs_per_s=%.1f "
            "eta_s=%.0f\n",
            pinn_phase_name(p->phase), p->window + 1, p->n_windows, p->epoch, p->epochs_total,
            p->loss, p->loss_data, p->loss_physics, p->loss_ic, p->lr, p->work_done, p->work_total,
            p->in_training, rate, eta);
    return 0;
}

/* Due every CLI_CHECKPOINT_SECONDS, and at once on a stop. */
static int cli_train_checkpoint_due(const pinn_progress *p, void *ctx)
{
    (void)p;
    const cli_train_watch *w = ctx;
    int stopping = w->stop && atomic_load(w->stop);
    return w->checkpoint_path &&
           (stopping || cli_now() - w->last_checkpoint >= CLI_CHECKPOINT_SECONDS);
}

static int cli_train_checkpoint(const unsigned char *state, size_t len, const pinn_progress *p,
                                void *ctx)
{
    cli_train_watch *w = ctx;
    if (!w->checkpoint_path) return 0;
    w->last_checkpoint = cli_now();
    if (cli_write_file(w->checkpoint_path, state, len)) {
        fprintf(stderr, "event=checkpoint_failed path=%s error=\"%s\"\n", w->checkpoint_path,
                strerror(errno));
        return 0; /* a failed checkpoint must not end the training */
    }
    fprintf(stderr, "event=checkpoint path=%s bytes=%zu phase=%s epoch=%ld work=%ld/%ld\n",
            w->checkpoint_path, len, pinn_phase_name(p->phase), p->epoch, p->work_done,
            p->work_total);
    return 0;
}

/* pinn_hooks.parallel on a thread team. */
static void cli_train_parallel(void *ctx, int n, pinn_task_fn task, void *arg)
{
    team_run(ctx, n, task, arg);
}

/* The RK reference of the spec, and a grid twice as fine for evaluation. */
static int cli_train_reference(const sim_spec *spec, sim_result *ref, sim_result *fine)
{
    sim_spec f = *spec;
    f.t_eval = NULL;
    f.n_points = 2 * spec->n_points - 1;
    if (sim_run(spec, ref)) return -1;
    if (ref->status != ODE_SUCCESS) {
        fprintf(stderr, "pendulumd train: the reference simulation failed: %s\n",
                ode_status_name(ref->status));
        sim_result_free(ref);
        return -1;
    }
    if (sim_run(&f, fine) || fine->status != ODE_SUCCESS) {
        sim_result_free(ref);
        return -1;
    }
    return 0;
}

static json_t *cli_train_report(const spec_training *spec, const cli_train_args *a,
                                const pinn_report *rep, const pinn_metrics *m, size_t n_eval,
                                size_t bytes)
{
    json_t *doc = json_object();
    json_object_set_new(doc, "status", json_string("succeeded"));
    json_object_set_new(doc, "model", json_string(a->out_path));
    json_object_set_new(doc, "model_bytes", json_integer((json_int_t)bytes));
    json_object_set_new(doc, "metrics", render_pinn_metrics(m));
    json_object_set_new(doc, "metrics_grid",
                        json_pack("{s:I, s:s}", "n_points", (json_int_t)n_eval, "note",
                                  "RK reference on a grid twice as fine as the training data"));
    json_object_set_new(doc, "timing", render_pinn_timing(rep));
    json_object_set_new(doc, "final_loss",
                        json_pack("{s:f, s:f, s:f, s:f}", "total", rep->last.loss, "data",
                                  rep->last.loss_data, "physics", rep->last.loss_physics, "ic",
                                  rep->last.loss_ic));
    json_object_set_new(doc, "spec", spec_training_to_json(spec));
    return doc;
}

/* The model file of --init into *m; PINN_EINVAL with why filled. */
static pinn_status cli_train_init(const char *path, pinn_model **m, char *why, size_t size)
{
    char *buf = NULL, msg[256];
    size_t len = 0;
    if (cli_slurp("train", path, &buf, &len)) {
        snprintf(why, size, "cannot read --init %s", path);
        return PINN_EINVAL;
    }
    model_status ms = model_load((const unsigned char *)buf, len, m, msg, sizeof msg);
    free(buf);
    if (ms == MODEL_OK) return PINN_OK;
    snprintf(why, size, "--init %s is not a usable model file: %s", path, msg);
    return PINN_EINVAL;
}

/* The model file of a run: the model and what it is (model_io.h): the
** spec's preset, case and epochs and the metrics met; not the training
** time, so that the same run writes the same bytes. */
static model_status cli_train_save(const spec_training *spec, const pinn_metrics *met,
                                   const pinn_model *model, unsigned char **blob, size_t *len)
{
    model_info info;
    spec_training_model_info(spec, &info);
    info.metrics = *met;
    info.known |= MODEL_INFO_METRICS;
    return model_save_info(model, &info, blob, len);
}

/* Train, evaluate and save; returns the exit status. */
static int cli_train_run(const cli_train_args *a, const spec_training *spec, int threads,
                         const atomic_int *stop)
{
    sim_result ref, fine;
    unsigned char *resume = NULL, *blob = NULL;
    size_t resume_len = 0, blob_len = 0;
    char why[512] = "";
    pinn_model *model = NULL;
    pinn_report rep;
    pinn_metrics met;
    int status = 1;
    if (a->resume_path && cli_slurp("train", a->resume_path, (char **)&resume, &resume_len))
        return 2;
    if (cli_train_reference(&spec->simulation, &ref, &fine)) {
        free(resume);
        return 1;
    }
    const sim_spec *s = &spec->simulation;
    pinn_data data = {s->params, s->t0, s->t1, {s->y0[0], s->y0[1], s->y0[2], s->y0[3]},
                      ref.n,     ref.t, ref.y};
    cli_train_watch watch = {cli_now(), 0.0, cli_now(), 0, 0, a->checkpoint_path, stop};
    pinn_config cfg = spec->config;
    /* The due hook decides by time; the trainer asks every 100 epochs. */
    if (a->checkpoint_path && cfg.checkpoint_every == 0) cfg.checkpoint_every = 100;
    team *tm = cfg.windows > 1 && threads > 1 ? team_new(threads - 1, 0) : NULL;
    cfg.threads = tm ? team_size(tm) : 1;
    pinn_hooks hooks = {.progress = cli_train_progress,
                        .progress_ctx = &watch,
                        .checkpoint = cli_train_checkpoint,
                        .checkpoint_ctx = &watch,
                        .checkpoint_due = cli_train_checkpoint_due,
                        .cancel = stop,
                        .parallel = tm ? cli_train_parallel : NULL,
                        .parallel_ctx = tm};
    pinn_model *init = NULL;
    pinn_status st = a->init_path ? cli_train_init(a->init_path, &init, why, sizeof why) : PINN_OK;
    if (st == PINN_OK)
        st = pinn_train_from(&data, &cfg, &hooks, init, resume, resume_len, &model, &rep, why,
                             sizeof why);
    pinn_model_free(init);
    team_free(tm);
    if (st != PINN_OK) {
        fprintf(stderr, "pendulumd train: training %s: %s\n",
                st == PINN_CANCELLED ? "interrupted" : "failed",
                why[0] ? why : pinn_status_name(st));
    } else if (pinn_evaluate(model, fine.t, fine.y, fine.n, &met) ||
               cli_train_save(spec, &met, model, &blob, &blob_len) != MODEL_OK) {
        fprintf(stderr, "pendulumd train: out of memory\n");
    } else if (cli_write_file(a->out_path, blob, blob_len)) {
        fprintf(stderr, "pendulumd train: cannot write %s: %s\n", a->out_path, strerror(errno));
    } else {
        status = cli_print_json(cli_train_report(spec, a, &rep, &met, fine.n, blob_len)) ? 1 : 0;
    }
    free(blob);
    free(resume);
    pinn_model_free(model);
    sim_result_free(&ref);
    sim_result_free(&fine);
    return status;
}

int cli_train(int argc, char **argv, const atomic_int *stop)
{
    cli_train_args a;
    spec_training spec;
    spec_errors err = {0};
    if (cli_train_parse_args(argc, argv, &a)) return 2;
    json_t *root = cli_load_json("train", a.spec_path);
    if (!root) return 2;
    spec_status st = spec_parse_training(root, &a.lim, 0, &spec, &err);
    json_decref(root);
    if (st == SPEC_OK && spec.init_from[0]) {
        spec_errors_add(&err, "init_from",
                        "init_from names a stored model of the daemon; offline, give the model "
                        "file with --init");
        st = SPEC_INVALID;
    }
    if (st != SPEC_OK) {
        cli_report_errors("train", &err);
        spec_training_free(&spec);
        return 2;
    }
    /* Windows side by side, one BLAS thread each; a one-window run gives
    ** the threads to BLAS. 0 (the accurate preset's) means every core. */
    int threads = a.threads ? a.threads : spec.config.threads;
    if (threads <= 0) threads = cli_cores();
    if (threads > PINN_MAX_THREADS) threads = PINN_MAX_THREADS;
    openblas_set_num_threads(spec.config.windows > 1 ? 1 : threads);
    int status = cli_train_run(&a, &spec, threads, stop);
    spec_training_free(&spec);
    return status;
}

/* ---- predict ----------------------------------------------------------- */

static void cli_predict_usage(FILE *out)
{
    fputs("usage: pendulumd predict --model MODEL.bin [--format json|csv] [--max-points N]\n"
          "  Reads {\"t\": [...]} or {\"t_span\": [a, b], \"n_points\": N} on stdin and\n"
          "  writes the model's state columns t, x, theta, v, omega (as simulate does).\n"
          "  A time outside the model's trained span is refused (exit 2) unless the\n"
          "  request says \"extrapolate\": true; then each point is flagged.\n",
          out);
}

static pinn_model *cli_load_model(const char *path)
{
    char *buf = NULL, why[512] = "";
    size_t len = 0;
    pinn_model *m = NULL;
    if (cli_slurp("predict", path, &buf, &len)) return NULL;
    model_status st = model_load((const unsigned char *)buf, len, &m, why, sizeof why);
    free(buf);
    if (st != MODEL_OK)
        fprintf(stderr, "pendulumd predict: %s is not a usable model: %s\n", path,
                why[0] ? why : model_status_name(st));
    return m;
}

/* The trajectory document, and with extrapolate its "span" and
** "extrapolated" flags (as the daemon's reply), or CSV. */
static int cli_predict_output(const pinn_model *m, const spec_predict *req,
                              const unsigned char *flags, int csv)
{
    double *y = malloc((req->n ? req->n : 1) * PENDULUM_DIM * sizeof *y);
    const unsigned char *fl = req->extrapolate ? flags : NULL;
    int rc = -1;
    if (!y || pinn_predict(m, req->t, req->n, y, NULL) != 0) {
        free(y);
        return -1;
    }
    if (csv) {
        rc = render_prediction_csv(req->t, y, req->n, fl, stdout);
    } else {
        json_t *doc = render_trajectory(req->t, y, req->n), *list = json_array();
        for (size_t k = 0; fl && list && k < req->n; k++)
            json_array_append_new(list, json_boolean(fl[k]));
        if (doc)
            json_object_set_new(
                doc, "span",
                json_pack("[f, f]", m->windows[0].t_start, m->windows[m->n_windows - 1].t_end));
        if (doc && fl)
            json_object_set_new(doc, "extrapolated", list);
        else
            json_decref(list);
        rc = cli_print_json(doc);
    }
    free(y);
    return rc;
}

/* The span rule (spec_check_predict_span) on req; 0, or -1 after the
** errors are reported (exit status 2). flags receives a flag per point. */
static int cli_predict_span(const pinn_model *m, const spec_predict *req, unsigned char *flags)
{
    spec_errors err = {0};
    if (spec_check_predict_span(req->t, req->n, req->extrapolate, m->windows[0].t_start,
                                m->windows[m->n_windows - 1].t_end, 0, "t", flags, &err) == SPEC_OK)
        return 0;
    cli_report_errors("predict", &err);
    return -1;
}

int cli_predict(int argc, char **argv)
{
    const char *model_path = NULL;
    int csv = 0;
    long n;
    spec_limits lim;
    spec_errors err = {0};
    spec_predict req;
    spec_limits_default(&lim);
    for (int i = 1; i < argc && argv[i]; i++) {
        const char *arg = argv[i], *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(arg, "--help") || !strcmp(arg, "-h")) {
            cli_predict_usage(stdout);
            return 0;
        } else if (!strcmp(arg, "--model") && val) {
            model_path = argv[++i];
        } else if (!strcmp(arg, "--format") && val &&
                   (!strcmp(val, "json") || !strcmp(val, "csv"))) {
            csv = !strcmp(argv[++i], "csv");
        } else if (!strcmp(arg, "--max-points") && val &&
                   !cli_parse_count(val, 1, 100000000L, &n)) {
            lim.max_points = (size_t)n;
            i++;
        } else {
            fprintf(stderr, "pendulumd predict: unexpected argument '%s'\n", arg);
            cli_predict_usage(stderr);
            return 2;
        }
    }
    if (!model_path) {
        fprintf(stderr, "pendulumd predict: --model is required\n");
        return 2;
    }
    pinn_model *m = cli_load_model(model_path);
    if (!m) return 2;
    json_t *root = cli_load_json("predict", "-");
    spec_status st = root ? spec_parse_predict(root, &lim, &req, &err) : SPEC_MALFORMED;
    json_decref(root);
    int status = 2;
    unsigned char *flags = st == SPEC_OK ? malloc(req.n ? req.n : 1) : NULL;
    if (st == SPEC_OK && !flags)
        status = 1;
    else if (st == SPEC_OK && !cli_predict_span(m, &req, flags))
        status = cli_predict_output(m, &req, flags, csv) ? 1 : 0;
    else if (st != SPEC_OK && root)
        cli_report_errors("predict", &err);
    if (st == SPEC_OK || root) spec_predict_free(&req);
    free(flags);
    pinn_model_free(m);
    return status;
}

/* ---- fit --------------------------------------------------------------- */

static void cli_fit_usage(FILE *out)
{
    fputs("usage: pendulumd fit SPEC.json|- [--residuals] [--max-points N] [--model FILE]\n"
          "  Fits parameters and start states to a measured run, offline: by least squares,\n"
          "  or with \"method\": \"pinn\" by a PINN ensemble (its members on 2 threads).\n"
          "  SPEC is the body of POST /v1/fits with the data inline: \"dataset\" is the body\n"
          "  of POST /v1/datasets, or the path of a CSV file (header t and any of x, theta,\n"
          "  v, omega; an empty field is a missing sample) or of such a JSON file.\n"
          "  Prints the fit's result document (as GET /v1/fits/{id} shows it).\n"
          "  --residuals     add the residual arrays (model - data)\n"
          "  --max-points N  refuse data with more than N samples (100000)\n"
          "  --model FILE    (pinn) write the fit's model file, for `pendulumd predict`\n"
          "Exit status: 0 fitted, 1 the fit failed (the document says why), 2 invalid input.\n",
          out);
}

/* The dataset named by path: JSON when it ends in .json, else CSV. */
static int cli_fit_read_dataset(const char *path, const spec_limits *lim, spec_dataset *d)
{
    char *buf = NULL;
    size_t len = 0, n = strlen(path);
    spec_errors err = {0};
    spec_status st = SPEC_MALFORMED;
    memset(d, 0, sizeof *d);
    if (cli_slurp("fit", path, &buf, &len)) return -1;
    if (n > 5 && !strcmp(path + n - 5, ".json")) {
        json_t *root = spec_load(buf, len, &err);
        if (root) st = spec_parse_dataset(root, lim, d, &err);
        json_decref(root);
    } else {
        st = spec_parse_dataset_csv(buf, len, NULL, NULL, lim, d, &err);
    }
    free(buf);
    if (st != SPEC_OK) cli_report_errors("fit", &err);
    return st == SPEC_OK ? 0 : -1;
}

/* The request and its one run; prints why and returns -1 when invalid. */
static int cli_fit_load(const char *path, const spec_limits *lim, spec_fit *f)
{
    spec_errors err = {0};
    json_t *root = cli_load_json("fit", path);
    if (!root) return -1;
    spec_status st = spec_parse_fit(root, lim, 1, f, &err);
    json_decref(root);
    if (st == SPEC_OK && !f->has_dataset && !f->dataset_path[0])
        spec_errors_add(&err, "dataset_id",
                        "dataset_id and dataset_ids are only accepted by the daemon; "
                        "give the data as \"dataset\""),
            st = SPEC_INVALID;
    if (st == SPEC_OK && f->dataset_path[0] &&
        cli_fit_read_dataset(f->dataset_path, lim, &f->dataset))
        return -1;
    f->has_dataset = 1;
    const spec_dataset *ds = &f->dataset;
    if (st == SPEC_OK) st = spec_fit_check_data(f, &ds, "dataset", &err);
    if (st != SPEC_OK) cli_report_errors("fit", &err);
    return st == SPEC_OK ? 0 : -1;
}

/* What either route gives the command line: the documents, or why not. */
typedef struct cli_fit_out {
    json_t *result, *residuals; /* borrowed from the route's outcome */
    int ok;
    const char *error;
} cli_fit_out;

static void cli_fit_print_parallel(void *ctx, int n, pinn_task_fn task, void *arg)
{
    team_run(ctx, n, task, arg);
}

/* The PINN route on 2 threads; the model file into model_path if given. */
static int cli_fit_pinn(const spec_fit *f, const char *model_path, fits_pinn_outcome *o,
                        cli_fit_out *out)
{
    const spec_dataset *ds = &f->dataset;
    team *tm = f->pinn.seeds > 1 ? team_new(1, 0) : NULL;
    pinn_inv_hooks h = {.parallel = tm ? cli_fit_print_parallel : NULL, .parallel_ctx = tm};
    fits_solve_pinn(f, &ds, &h, o);
    team_free(tm);
    *out = (cli_fit_out){o->result, o->residuals, o->ok, o->error};
    if (!o->ok || !model_path) return 0;
    unsigned char *buf = NULL;
    size_t len = 0;
    FILE *fp = model_save(o->res.model, &buf, &len) == MODEL_OK ? fopen(model_path, "wb") : NULL;
    int bad = !fp || fwrite(buf, 1, len, fp) != len;
    if (fp && fclose(fp)) bad = 1;
    free(buf);
    if (bad) fprintf(stderr, "pendulumd fit: cannot write the model to %s\n", model_path);
    return bad ? -1 : 0;
}

int cli_fit(int argc, char **argv)
{
    const char *path = NULL, *model_path = NULL;
    int residuals = 0;
    long n;
    spec_limits lim;
    spec_fit f;
    fits_outcome o;
    fits_pinn_outcome po;
    cli_fit_out out;
    spec_limits_default(&lim);
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            cli_fit_usage(stdout);
            return 0;
        } else if (!strcmp(argv[i], "--residuals")) {
            residuals = 1;
        } else if (!strcmp(argv[i], "--max-points") && i + 1 < argc &&
                   !cli_parse_count(argv[i + 1], 1, 100000000L, &n)) {
            lim.max_points = (size_t)n, i++;
        } else if (!strcmp(argv[i], "--model") && i + 1 < argc) {
            model_path = argv[++i];
        } else if ((argv[i][0] == '-' && argv[i][1]) || path) {
            fprintf(stderr, "pendulumd fit: unexpected argument '%s'\n", argv[i]);
            cli_fit_usage(stderr);
            return 2;
        } else {
            path = argv[i];
        }
    }
    if (cli_fit_load(path ? path : "-", &lim, &f)) {
        spec_fit_free(&f);
        return 2;
    }
    const spec_dataset *ds = &f.dataset;
    memset(&o, 0, sizeof o);
    memset(&po, 0, sizeof po);
    int wrote = 0;
    if (f.method == SPEC_FIT_PINN) {
        wrote = cli_fit_pinn(&f, model_path, &po, &out);
    } else {
        fits_solve(&f, &ds, NULL, &o);
        out = (cli_fit_out){o.result, o.residuals, o.ok, o.error};
    }
    json_t *doc = out.ok ? json_pack("{s:s}", "status", "succeeded")
                         : json_pack("{s:s, s:s}", "status", "failed", "error", out.error);
    if (out.ok) json_object_update(doc, out.result);
    if (out.ok && f.method == SPEC_FIT_PINN) json_object_set_new(doc, "model_id", json_null());
    if (out.ok && residuals) json_object_set(doc, "residuals", out.residuals);
    int rc = cli_print_json(doc);
    if (!out.ok) fprintf(stderr, "pendulumd fit: %s\n", out.error);
    int ok = out.ok && wrote == 0;
    fits_outcome_free(&o);
    fits_pinn_outcome_free(&po);
    spec_fit_free(&f);
    return rc || !ok ? 1 : 0;
}
