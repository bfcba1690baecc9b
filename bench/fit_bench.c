/*
** fit_bench.c: the measuring half of `make bench`'s fit section.
**
** Reads the problem bench/fit_scipy.py wrote (the format of
** tests/fitref/fit_input.h), fits its first dataset with fit_solve from the
** same start values again and again (at least MIN_REPEATS times and
** MIN_SECONDS in all) and prints one line:
**
**   median_s S repeats R status STATUS iterations I nfev F cost C
**
** usage: fit_bench PROBLEM.txt
** Exit status: 0, or 1 when the problem is unreadable or a fit fails.
*/
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "../tests/fitref/fit_input.h"

#define MIN_REPEATS 11
#define MAX_REPEATS 1001
#define MIN_SECONDS 1.0

/* Seconds since *t0 on the monotonic clock. */
static double elapsed(const struct timespec *t0)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)(t.tv_sec - t0->tv_sec) + 1e-9 * (double)(t.tv_nsec - t0->tv_nsec);
}

/* The median of v[0..n) (n >= 1), sorting v in place (insertion: n is small). */
static double median(double *v, int n)
{
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && v[j] < v[j - 1]; j--) {
            double tmp = v[j];
            v[j] = v[j - 1], v[j - 1] = tmp;
        }
    return v[n / 2];
}

int main(int argc, char **argv)
{
    static double times[MAX_REPEATS];
    fitin in;
    FILE *f = argc == 2 ? fopen(argv[1], "r") : NULL;
    if (!f) return fprintf(stderr, "usage: fit_bench PROBLEM.txt\n"), 2;
    int bad = fitin_read(f, &in);
    fclose(f);
    if (bad) return fprintf(stderr, "fit_bench: %s: unreadable problem\n", argv[1]), 1;
    fitin_select(&in, 0);
    fit_result r = {0};
    int n = 0;
    double total = 0.0;
    while (n < MAX_REPEATS && (n < MIN_REPEATS || total < MIN_SECONDS)) {
        fit_result_free(&r);
        struct timespec t0;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        fit_solve(&in.pb, NULL, NULL, &r);
        times[n] = elapsed(&t0);
        total += times[n++];
        if (r.status != FIT_SUCCESS) break;
    }
    printf("median_s %.6g repeats %d status %s iterations %d nfev %d cost %.17g\n", median(times, n), n,
           fit_status_name(r.status), r.iterations, r.nfev, r.cost);
    int status = r.status == FIT_SUCCESS ? 0 : 1;
    fit_result_free(&r);
    fitin_free(&in);
    return status;
}
