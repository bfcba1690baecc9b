/*
** pinninv_driver.c: the C side of pinninv_grad.py. Reads a fit problem
** (tests/fitref/fit_input.h's format), a joint vector (one number a line)
** and the config as FIELD=VALUE words, and prints the loss of member 0
** of core/pinn_inv.h at that vector:
**
**   total T
**   terms DATA PHYSICS CONTINUITY IC
**   grad G0 G1 ...
**
** usage: pinninv_driver PROBLEM.txt VECTOR.txt [FIELD=VALUE ...]
*/
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../fitref/fit_input.h"
#include "pinn_inv.h"

static int set_field(pinn_inv_config *c, const char *arg)
{
    size_t nf;
    const pinn_config_field *f = pinn_inv_fields(&nf);
    const char *eq = strchr(arg, '=');
    for (size_t i = 0; eq && i < nf; i++)
        if (strlen(f[i].name) == (size_t)(eq - arg) &&
            !strncmp(f[i].name, arg, (size_t)(eq - arg))) {
            pinn_inv_field_set(c, &f[i], atof(eq + 1));
            return 0;
        }
    return -1;
}

int main(int argc, char **argv)
{
    fitin in;
    pinn_inv_config cfg;
    char err[256];
    if (argc < 3) return fprintf(stderr, "usage: pinninv_driver PROBLEM VECTOR [F=V...]\n"), 2;
    FILE *f = fopen(argv[1], "r");
    if (!f || fitin_read(f, &in)) return fprintf(stderr, "bad problem %s\n", argv[1]), 2;
    fclose(f);
    fitin_select(&in, 0);
    pinn_inv_config_default(&cfg);
    for (int i = 3; i < argc; i++)
        if (set_field(&cfg, argv[i])) return fprintf(stderr, "bad field %s\n", argv[i]), 2;
    pinn_inv *v = pinn_inv_new(&in.pb, &cfg, 0, err, sizeof err);
    if (!v) return fprintf(stderr, "pinn_inv_new: %s\n", err), 1;
    size_t n = pinn_inv_size(v);
    double *x = pinn_inv_vector(v), *g = malloc(n * sizeof *g), total, terms[4];
    if (!(f = fopen(argv[2], "r")) || !g) return 1;
    for (size_t i = 0; i < n; i++)
        if (fscanf(f, "%lf", &x[i]) != 1)
            return fprintf(stderr, "vector: %zu values needed\n", n), 1;
    fclose(f);
    if (pinn_inv_loss(v, x, &total, terms, g)) return fprintf(stderr, "non-finite loss\n"), 1;
    printf("total %.17g\nterms %.17g %.17g %.17g %.17g\ngrad", total, terms[0], terms[1], terms[2],
           terms[3]);
    for (size_t i = 0; i < n; i++) printf(" %.17g", g[i]);
    printf("\n");
    free(g);
    pinn_inv_free(v);
    fitin_free(&in);
    return 0;
}
