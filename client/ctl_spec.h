/*
** ctl_spec.h: request bodies for pendulumctl: the standard cases, spec
** files, and setting one value by path.
**
** The five standard cases of data/cases.json are compiled in, because an
** installed pendulumctl has no data/ folder next to it; tests/ctl checks
** that `pendulumctl cases --json` still matches the file. The client does
** no validation of its own: the server's spec.c is the one judge, and its
** field errors are what the user sees.
*/
#ifndef CTL_SPEC_H
#define CTL_SPEC_H

#include <stddef.h>

#include <jansson.h>

typedef struct {
    const char *name, *note;
    double y0[4]; /* x [m], theta [rad], v [m/s], omega [rad/s] */
} ctl_case;

/* The standard cases, and how many there are. */
const ctl_case *ctl_cases(size_t *n);

/* A new simulation spec (params, y0, t_span, n_points) for the case called
** name, or NULL when there is none (or out of memory). Caller owns it. */
json_t *ctl_case_spec(const char *name);

/* All cases as {"params", "t_span", "n_points", "cases": [...]}, the shape
** of data/cases.json without its description. Caller owns it. */
json_t *ctl_cases_json(void);

/* Parse the JSON object in file path ("-": standard input). Returns a new
** reference, or NULL after writing why to err. */
json_t *ctl_spec_load(const char *path, char *err, size_t errlen);

/* Set the value at path in root, creating objects on the way: "a.b.c"
** names object members, "y0[1]" an array element (the array must exist and
** be long enough). A y0 given as {x, theta, v, omega} is turned into the
** array form first, so that y0[i] always works. Steals val. Returns 0, or
** -1 (val released) when the path does not fit the document. */
int ctl_spec_set(json_t *root, const char *path, json_t *val);

#endif
