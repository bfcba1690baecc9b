/*
** unit_main.c: runs every registered test (or those whose name contains
** FILTER), prints "ok NAME" / "FAIL NAME: why", then "N passed, N failed".
** Exit status 1 on any failure, 2 on a bad command line.
**
**   unit_tests [--claim DIR] [FILTER]
**
** --claim DIR shares the list between processes started side by side with
** the same empty DIR: a process runs a test only if it is the first to
** create DIR/INDEX (O_EXCL), so each test runs exactly once and a process
** that finishes early takes the next one. `make memcheck` runs one valgrind
** per core this way: valgrind interprets a program on one core, and the
** tests' costs under it differ by a factor of 1000 (a fixed split would leave
** one core idle behind the slowest test).
*/
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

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

typedef struct {
    const char *filter; /* NULL: every test */
    const char *claim;  /* NULL: run every test; else the shared claim folder */
} unit_args;

/* 0 on success; -1 (after a message on stderr) on a bad command line. */
static int unit_parse_args(int argc, char **argv, unit_args *a)
{
    a->filter = NULL;
    a->claim = NULL;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--claim") == 0 && i + 1 < argc) {
            a->claim = argv[++i];
        } else if (!a->filter && argv[i][0] != '-') {
            a->filter = argv[i];
        } else {
            fprintf(stderr, "usage: unit_tests [--claim DIR] [FILTER]\n");
            return -1;
        }
    }
    return 0;
}

/* 1 when this process is the first to claim test `index` in folder `dir`,
** 0 when another one was, -1 (after a message) when the folder is unusable. */
static int unit_claim(const char *dir, int index)
{
    char path[4096];
    int n = snprintf(path, sizeof path, "%s/%d", dir, index);
    if (n < 0 || (size_t)n >= sizeof path) return -1;
    int fd = open(path, O_WRONLY | O_CREAT | O_EXCL, 0600);
    if (fd >= 0) return close(fd) == 0 ? 1 : -1;
    if (errno == EEXIST) return 0;
    fprintf(stderr, "unit: cannot claim %s: %s\n", path, strerror(errno));
    return -1;
}

int main(int argc, char **argv)
{
    unit_args args;
    if (unit_parse_args(argc, argv, &args)) return 2;
    int passed = 0, failed = 0;
    for (int i = 0; i < registry.count; i++) {
        if (args.filter && !strstr(registry.name[i], args.filter)) continue;
        if (args.claim) {
            int claimed = unit_claim(args.claim, i);
            if (claimed < 0) return 2;
            if (!claimed) continue;
        }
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
