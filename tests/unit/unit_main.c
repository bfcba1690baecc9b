/*
** unit_main.c: runs every registered test (or those whose name contains
** argv[1]), prints "ok NAME" / "FAIL NAME: why", then "N passed, N failed".
** Exit status 1 on any failure.
*/
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "unit.h"

#define UNIT_MAX 1024

typedef struct {
    const char *name[UNIT_MAX];
    unit_fn fn[UNIT_MAX];
    int count;
    int current_failures;
} unit_registry;

/* Registration happens in constructors, before main can pass a context. */
static unit_registry registry;

void unit_register(const char *name, unit_fn fn)
{
    if (registry.count >= UNIT_MAX) {
        fprintf(stderr, "unit: too many tests\n");
        exit(2);
    }
    registry.name[registry.count] = name;
    registry.fn[registry.count] = fn;
    registry.count++;
}

void unit_fail(const char *file, int line, const char *fmt, ...)
{
    va_list ap;
    registry.current_failures++;
    fprintf(stdout, "    %s:%d: ", file, line);
    va_start(ap, fmt);
    vfprintf(stdout, fmt, ap);
    va_end(ap);
    fputc('\n', stdout);
}

int unit_failures(void) { return registry.current_failures; }

int main(int argc, char **argv)
{
    const char *filter = argc > 1 ? argv[1] : NULL;
    int passed = 0, failed = 0;
    for (int i = 0; i < registry.count; i++) {
        if (filter && !strstr(registry.name[i], filter)) continue;
        struct timespec a, b;
        registry.current_failures = 0;
        clock_gettime(CLOCK_MONOTONIC, &a);
        registry.fn[i]();
        clock_gettime(CLOCK_MONOTONIC, &b);
        double ms = (double)(b.tv_sec - a.tv_sec) * 1e3 + (double)(b.tv_nsec - a.tv_nsec) / 1e6;
        if (registry.current_failures) {
            failed++;
            printf("FAIL %s\n", registry.name[i]);
        } else {
            passed++;
            printf("ok   %s (%.0f ms)\n", registry.name[i], ms);
        }
        fflush(stdout);
    }
    printf("unit: %d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
