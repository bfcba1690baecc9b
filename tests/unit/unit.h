/*
** unit.h: the unit-test harness. A test is `TEST(name) { ... }` in any
** tests/unit/test_*.c file; it registers itself before main() runs, so
** adding a file adds its tests. CHECK* macros record a failure and return
** from the test. The runner (unit_main.c) prints one line per test and the
** closing line "N passed, N failed".
*/
#ifndef UNIT_H
#define UNIT_H

#include <math.h>

typedef void (*unit_fn)(void);

void unit_register(const char *name, unit_fn fn);
void unit_fail(const char *file, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Number of failures recorded in the current test so far. */
int unit_failures(void);

#define TEST(name)                                                                                 \
    static void name(void);                                                                        \
    __attribute__((constructor)) static void name##_register(void) { unit_register(#name, name); } \
    static void name(void)

#define CHECK(cond)                                                                                \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            unit_fail(__FILE__, __LINE__, "CHECK(%s)", #cond);                                     \
            return;                                                                                \
        }                                                                                          \
    } while (0)

#define CHECK_MSG(cond, ...)                                                                       \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            unit_fail(__FILE__, __LINE__, __VA_ARGS__);                                            \
            return;                                                                                \
        }                                                                                          \
    } while (0)

/* |a - b| <= tol, reporting both values. */
#define CHECK_NEAR(a, b, tol)                                                                      \
    do {                                                                                           \
        double unit_a_ = (a), unit_b_ = (b), unit_t_ = (tol);                                      \
        if (!(fabs(unit_a_ - unit_b_) <= unit_t_)) {                                               \
            unit_fail(__FILE__, __LINE__, "%s = %.17g, %s = %.17g, |diff| %.3g > %.3g", #a,        \
                      unit_a_, #b, unit_b_, fabs(unit_a_ - unit_b_), unit_t_);                     \
            return;                                                                                \
        }                                                                                          \
    } while (0)

#endif
