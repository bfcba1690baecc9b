/*
** fit_input.h: the plain-text fit problem shared by tests/fitref/fit_driver.c
** and bench/fit_bench.c (both read what tests/fitref/fitref.py and
** bench/fit_scipy.py write). One run, several noise draws of it:
**
**   params M m l k1 k2 g c_x c_theta F0 Omega   start values / fixed values
**   free K NAME...          K quantity names (sens_quantity_name: k1, y0.x, ...)
**   y0 X THETA V OMEGA      start state (start values of the free components)
**   sigma SX STHETA SV SOMEGA
**   absolute 0|1            curve_fit's absolute_sigma
**   t0 T0
**   times N T...            N strictly increasing times
**   observed C NAME...      the C observed components (x, theta, v, omega)
**   datasets D              then D blocks of N lines of C values (nan: missing)
**
** Header-only (static inline), so that each program compiles it once.
*/
#ifndef FIT_INPUT_H
#define FIT_INPUT_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fit.h"

typedef struct fitin {
    fit_problem pb;
    fit_run run;
    size_t n;            /* samples */
    int d;               /* datasets */
    int n_obs, comp[4];  /* observed components */
    double *t, *obs[4];  /* times; per observed component d * n values */
} fitin;

static inline int fitin_word(FILE *f, const char *want)
{
    char w[64];
    return fscanf(f, "%63s", w) == 1 && strcmp(w, want) == 0 ? 0 : -1;
}

static inline int fitin_nums(FILE *f, double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (fscanf(f, "%lf", &v[i]) != 1) return -1;
    return 0;
}

static inline int fitin_free_list(FILE *f, fitin *in)
{
    int k;
    char w[64];
    if (fitin_word(f, "free") || fscanf(f, "%d", &k) != 1) return -1;
    for (int i = 0; i < k; i++) {
        int q = fscanf(f, "%63s", w) == 1 ? sens_quantity_parse(w) : -1;
        if (q < 0) return -1;
        if (q < SENS_N_PARAMS) in->pb.param_free[q] = 1;
        else in->run.y0_free[q - SENS_Y0] = 1;
    }
    return 0;
}

static inline int fitin_observed(FILE *f, fitin *in)
{
    char w[64];
    if (fitin_word(f, "observed") || fscanf(f, "%d", &in->n_obs) != 1 || in->n_obs < 1 ||
        in->n_obs > 4)
        return -1;
    for (int i = 0; i < in->n_obs; i++) {
        char y0name[72];
        if (fscanf(f, "%63s", w) != 1) return -1;
        snprintf(y0name, sizeof y0name, "y0.%s", w); /* the state names, by way of sens */
        int q = sens_quantity_parse(y0name) - SENS_Y0;
        if (q < 0) return -1;
        in->comp[i] = q;
    }
    return 0;
}

static inline int fitin_head(FILE *f, fitin *in)
{
    double p[10], a, n;
    fit_problem_init(&in->pb);
    memset(&in->run, 0, sizeof in->run);
    if (fitin_word(f, "params") || fitin_nums(f, p, 10)) return -1;
    for (int j = 0; j < 10; j++) *pendulum_param_ref(&in->pb.params, j) = p[j];
    if (fitin_free_list(f, in) || fitin_word(f, "y0") || fitin_nums(f, in->run.y0, 4)) return -1;
    if (fitin_word(f, "sigma") || fitin_nums(f, in->pb.sigma, 4)) return -1;
    if (fitin_word(f, "absolute") || fitin_nums(f, &a, 1)) return -1;
    if (fitin_word(f, "t0") || fitin_nums(f, &in->run.t0, 1)) return -1;
    if (fitin_word(f, "times") || fitin_nums(f, &n, 1) || !(n >= 1 && n < 1e8)) return -1;
    in->pb.absolute_sigma = a != 0.0;
    in->n = (size_t)n;
    return 0;
}

/* Read the whole problem; 0 or -1. */
static inline int fitin_read(FILE *f, fitin *in)
{
    memset(in, 0, sizeof *in);
    if (fitin_head(f, in)) return -1;
    in->t = malloc(in->n * sizeof *in->t);
    if (!in->t || fitin_nums(f, in->t, in->n) || fitin_observed(f, in)) return -1;
    if (fitin_word(f, "datasets") || fscanf(f, "%d", &in->d) != 1 || in->d < 1) return -1;
    for (int c = 0; c < in->n_obs; c++)
        if (!(in->obs[c] = malloc((size_t)in->d * in->n * sizeof(double)))) return -1;
    for (size_t row = 0; row < (size_t)in->d * in->n; row++)
        for (int c = 0; c < in->n_obs; c++)
            if (fscanf(f, "%lf", &in->obs[c][row]) != 1) return -1;
    in->run.n = in->n;
    in->run.t = in->t;
    in->pb.runs = &in->run;
    in->pb.n_runs = 1;
    return 0;
}

/* Point the run at dataset k. */
static inline void fitin_select(fitin *in, int k)
{
    for (int c = 0; c < in->n_obs; c++) in->run.obs[in->comp[c]] = in->obs[c] + (size_t)k * in->n;
}

static inline void fitin_free(fitin *in)
{
    free(in->t);
    for (int c = 0; c < 4; c++) free(in->obs[c]);
}

#endif
