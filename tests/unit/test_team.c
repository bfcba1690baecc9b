/*
** test_team.c: the thread team runs every task of a call exactly once,
** across calls of different sizes, with and without helper threads.
*/
#include <stdatomic.h>
#include <stddef.h>

#include "team.h"
#include "unit.h"

typedef struct {
    atomic_int hits[64];
    atomic_long sum;
} team_probe;

static void team_probe_task(void *arg, int i)
{
    team_probe *p = arg;
    atomic_fetch_add(&p->hits[i], 1);
    long s = 0;
    for (int k = 0; k < 2000; k++) s += (k ^ i) & 7; /* some work, so tasks overlap */
    atomic_fetch_add(&p->sum, s);
}

static int team_check(int helpers)
{
    team *t = team_new(helpers, 0);
    if (!t) return 0;
    int ok = team_size(t) == 1 + helpers;
    for (int round = 0; round < 200 && ok; round++) {
        int n = 1 + round % 64;
        team_probe p = {0};
        team_run(t, n, team_probe_task, &p);
        for (int i = 0; i < 64; i++) ok &= atomic_load(&p.hits[i]) == (i < n ? 1 : 0);
    }
    team_run(t, 0, team_probe_task, NULL); /* no tasks: returns at once */
    team_free(t);
    return ok;
}

TEST(team_every_task_once) { CHECK(team_check(0) && team_check(1) && team_check(3)); }
