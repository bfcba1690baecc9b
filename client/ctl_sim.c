/*
** ctl_sim.c: simulate and cases (see ctl_sim.h).
**
** A simulation spec is built in layers, later ones winning: the standard
** setup (or a spec file, or a standard case), then the flags in
** command-line order. The server validates the result; the client only
** makes sure each flag's text is a number where a number is meant.
*/
#include "ctl_sim.h"

#include <stdio.h>
#include <string.h>

#include "ctl_render.h"
#include "ctl_spec.h"

const ctl_flag ctl_sim_spec_flags[] = {
    {"case", CTL_STR, NULL, "NAME", "start from a standard case (case1..case5, see 'cases')"},
    {"x0", CTL_REAL, "y0[0]", "M", "initial cart position x"},
    {"theta0", CTL_REAL, "y0[1]", "RAD", "initial angle theta"},
    {"v0", CTL_REAL, "y0[2]", "M/S", "initial cart velocity v"},
    {"omega0", CTL_REAL, "y0[3]", "RAD/S", "initial angular velocity omega"},
    {"t-end", CTL_REAL, "t_span[1]", "S", "end of the time span (from 0)"},
    {"n-points", CTL_INT, "n_points", "N", "output times, evenly spaced"},
    {"method", CTL_STR, "method", "NAME", "dopri5, rkf45 or dop853"},
    {"rtol", CTL_REAL, "rtol", "R", "relative tolerance"},
    {"atol", CTL_REAL, "atol", "A", "absolute tolerance (all components)"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

int ctl_sim_flags_given(const ctl_args *a)
{
    for (const ctl_flag *f = ctl_sim_spec_flags; f->name; f++)
        if (ctl_args_get(a, f->name)) return 1;
    return 0;
}

/* The standard setup at rest: the cases' parameters, span and grid, y0 = 0,
** so that `simulate --theta0 0.3` means what it says. */
static json_t *ctl_sim_default(void)
{
    json_t *spec = ctl_case_spec("case1");
    if (spec) json_object_set_new(spec, "y0", json_pack("[f, f, f, f]", 0.0, 0.0, 0.0, 0.0));
    return spec;
}

json_t *ctl_sim_base(ctl *c, const ctl_args *a, const char *path)
{
    char err[512];
    const char *name = ctl_args_get(a, "case");
    json_t *spec;
    if (path && name) {
        ctl_cmd_usage_error(c, "give a spec file or --case, not both");
        return NULL;
    }
    if (path)
        spec = ctl_spec_load(path, err, sizeof err);
    else
        spec = name ? ctl_case_spec(name) : ctl_sim_default();
    if (!spec) {
        if (path)
            ctl_cmd_usage_error(c, "%s", err);
        else
            ctl_cmd_usage_error(c, "no standard case '%s' (case1..case5)", name);
        return NULL;
    }
    return spec;
}

/* ---- simulate ---------------------------------------------------------------- */

static int ctl_sim_simulate_run(ctl *c, const ctl_args *a)
{
    char err[256];
    if (a->npos > 1) return ctl_cmd_usage_error(c, "at most one spec file");
    json_t *spec = ctl_sim_base(c, a, a->npos ? a->pos[0] : NULL);
    if (!spec) return CTL_EUSAGE;
    if (ctl_args_apply(a, NULL, spec, err, sizeof err)) {
        json_decref(spec);
        return ctl_cmd_usage_error(c, "%s", err);
    }
    /* Ask for what will be printed: CSV, the full document, or a summary
    ** (events are in the full document only: their summary needs it). */
    int full = c->json || json_object_get(spec, "events");
    const char *path = c->csv ? "/v1/simulations?format=csv"
                       : full ? "/v1/simulations"
                              : "/v1/simulations?fields=summary";
    ctl_response res;
    int rc = ctl_cmd_call(c, "POST", path, spec, &res);
    json_decref(spec);
    return rc ? rc : ctl_cmd_print(c, &res, ctl_render_sim);
}

/* The simulate table: the spec flags are appended by main (see
** pendulumctl.c), these are the ones only simulate has. */
static const ctl_flag ctl_sim_simulate_flags[] = {
    {"set", CTL_SET, NULL, "PATH=VALUE", "any spec field, e.g. params.c_x=0.1 or max_step=0.01"},
    {"request-id", CTL_STR, "request_id", "ID",
     "idempotency key: a retry returns the first result"},
    {"csv", CTL_BOOL, NULL, "", "the trajectory as CSV (t,x,theta,v,omega,energy)"},
    {NULL, CTL_BOOL, NULL, NULL, NULL},
};

const ctl_command ctl_sim_simulate = {"simulate",
                                      "[SPEC.json|-]",
                                      "run RK45 on the server and store the result",
                                      ctl_sim_simulate_flags,
                                      ctl_sim_spec_flags,
                                      ctl_sim_simulate_run};

/* ---- cases ------------------------------------------------------------------- */

static int ctl_sim_cases_run(ctl *c, const ctl_args *a)
{
    static const char *const head[] = {"NAME", "X0", "THETA0", "V0", "OMEGA0", "NOTE"};
    char v[4][32];
    size_t n;
    if (a->npos) return ctl_cmd_usage_error(c, "no arguments expected");
    if (c->json) {
        json_t *doc = ctl_cases_json();
        json_dumpf(doc, stdout, JSON_COMPACT | JSON_REAL_PRECISION(17));
        fputc('\n', stdout);
        json_decref(doc);
        return doc ? CTL_OK : CTL_EFAIL;
    }
    const ctl_case *cs = ctl_cases(&n);
    ctl_table t;
    if (ctl_table_init(&t, 6, head)) return CTL_EFAIL;
    for (size_t i = 0; i < n; i++) {
        for (int k = 0; k < 4; k++) snprintf(v[k], sizeof v[k], "%g", cs[i].y0[k]);
        const char *row[6] = {cs[i].name, v[0], v[1], v[2], v[3], cs[i].note};
        ctl_table_row(&t, row);
    }
    ctl_table_print(&t, stdout);
    ctl_table_free(&t);
    puts("parameters: M=1 m=0.5 l=1 k1=5 k2=5 g=9.81, no damping or forcing; t in [0, 10], "
         "1001 points");
    return CTL_OK;
}

static const ctl_flag ctl_sim_no_flags[] = {{NULL, CTL_BOOL, NULL, NULL, NULL}};

const ctl_command ctl_sim_cases = {
    "cases",          "",   "the standard cases compiled into pendulumctl",
    ctl_sim_no_flags, NULL, ctl_sim_cases_run};
