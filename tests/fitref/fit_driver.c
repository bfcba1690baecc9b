/*
** fit_driver.c: fits every dataset of a tests/fitref problem file (format
** in fit_input.h) with fit_solve and prints one line per dataset:
**
**   fit K STATUS ITERATIONS NFEV COST CHI2_REDUCED RANK IDENTIFIABLE EST... SE...
**
** after a first line "names NAME..." (the free values in fit_result order).
** The estimates and standard errors are printed with 17 digits.
**
** usage: fit_driver PROBLEM.txt
*/
#include <stdio.h>

#include "fit_input.h"

static void print_fit(int k, const fit_result *r)
{
    printf("fit %d %s %d %d %.17g %.17g %d %d", k, fit_status_name(r->status), r->iterations,
           r->nfev, r->cost, r->chi2_reduced, r->rank, r->identifiable);
    for (int j = 0; j < r->n; j++) printf(" %.17g", r->estimate[j]);
    for (int j = 0; j < r->n; j++) printf(" %.17g", r->std_error[j]);
    printf("\n");
}

int main(int argc, char **argv)
{
    fitin in;
    FILE *f = argc == 2 ? fopen(argv[1], "r") : NULL;
    if (!f) {
        fprintf(stderr, "usage: fit_driver PROBLEM.txt\n");
        return 2;
    }
    int bad = fitin_read(f, &in);
    fclose(f);
    if (bad) {
        fprintf(stderr, "fit_driver: %s: unreadable problem\n", argv[1]);
        return 1;
    }
    int status = 0;
    for (int k = 0; k < in.d; k++) {
        fit_result r;
        fitin_select(&in, k);
        fit_solve(&in.pb, NULL, NULL, &r);
        if (k == 0) {
            printf("names");
            for (int j = 0; j < r.n; j++) printf(" %s", r.names ? r.names[j] : "?");
            printf("\n");
        }
        if (r.status == FIT_BAD_INPUT) fprintf(stderr, "fit_driver: %s\n", r.message), status = 1;
        print_fit(k, &r);
        fit_result_free(&r);
    }
    fitin_free(&in);
    return status;
}
