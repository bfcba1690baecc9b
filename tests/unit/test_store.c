/*
** test_store.c: server/store.c against a real SQLite file in a temporary
** folder: migrations (fresh, from every older version, a newer database
** refused), idempotent inserts, cascading deletes, the job queue (claim,
** requeue, cancel, finish), checkpoints, history, a fit's own seq, and a
** bind that fails for real (a connection's length limit lowered below a
** BLOB's size).
** SQLite itself is never mocked; the tests open the file directly only to
** build old databases and to look at what the store cannot show.
*/
#include <math.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "store.h"
#include "unit.h"

#define TEST_N 16 /* points per test trajectory: 128-byte BLOBs */

/* ---- a database file in a fresh temporary folder ---- */

typedef struct tmpdb {
    char dir[256];
    char path[400];
} tmpdb;

/* A new folder; path = folder/sub (sub may hold folders not made yet). */
static int tmpdb_make(tmpdb *t, const char *sub)
{
    const char *tmp = getenv("TMPDIR");
    snprintf(t->dir, sizeof t->dir, "%s/pendulumd-store-XXXXXX", tmp && *tmp ? tmp : "/tmp");
    if (!mkdtemp(t->dir)) return -1;
    snprintf(t->path, sizeof t->path, "%s/%s", t->dir, sub);
    return 0;
}

/* The file, its WAL and shared-memory files, and the folders up to dir. */
static void tmpdb_remove(const tmpdb *t)
{
    static const char *const suffix[] = {"", "-wal", "-shm", "-journal"};
    char p[420];
    for (size_t i = 0; i < sizeof suffix / sizeof suffix[0]; i++) {
        snprintf(p, sizeof p, "%s%s", t->path, suffix[i]);
        (void)unlink(p);
    }
    snprintf(p, sizeof p, "%s", t->path);
    for (char *slash; (slash = strrchr(p, '/')) != NULL;) {
        *slash = '\0';
        (void)rmdir(p);
        if (strlen(p) <= strlen(t->dir)) break;
    }
}

/* A migrated store on a new file; NULL (nothing left behind) on failure. */
static store *test_open(tmpdb *t)
{
    char err[256];
    if (tmpdb_make(t, "store.db")) return NULL;
    store *s = store_open(t->path, err, sizeof err);
    if (s && store_migrate(s, NULL, NULL, err, sizeof err)) {
        store_close(s);
        s = NULL;
    }
    if (!s) tmpdb_remove(t);
    return s;
}

static void test_close(store *s, const tmpdb *t)
{
    store_close(s);
    tmpdb_remove(t);
}

/* Build the file as a binary that knew only migrations 1..k would have
** left it, with user_version set to version (k, or more for "newer"). */
static int test_build_db(const char *path, int k, int version)
{
    sqlite3 *db = NULL;
    char sql[64];
    int rc = sqlite3_open(path, &db);
    for (int n = 1; n <= k && rc == SQLITE_OK; n++)
        rc = sqlite3_exec(db, (const char *)store_migration(n)->data, NULL, NULL, NULL);
    snprintf(sql, sizeof sql, "PRAGMA user_version = %d", version);
    if (rc == SQLITE_OK) rc = sqlite3_exec(db, sql, NULL, NULL, NULL);
    if (sqlite3_close(db) != SQLITE_OK) rc = SQLITE_ERROR;
    return rc == SQLITE_OK ? 0 : -1;
}

/* The integer that sql (one row, one column; ?1 = arg unless NULL) gives
** on the file itself, or -1. */
static long long test_peek(const char *path, const char *sql, const char *arg)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    long long v = -1;
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK &&
        sqlite3_prepare_v2(db, sql, -1, &st, NULL) == SQLITE_OK &&
        (!arg || sqlite3_bind_text(st, 1, arg, -1, SQLITE_STATIC) == SQLITE_OK) &&
        sqlite3_step(st) == SQLITE_ROW)
        v = sqlite3_column_int64(st, 0);
    if (sqlite3_finalize(st) != SQLITE_OK) v = -1;
    if (sqlite3_close(db) != SQLITE_OK) v = -1;
    return v;
}

/* ---- fixtures ---- */

/* A simulation row whose strings and arrays live here. */
typedef struct test_sim {
    store_sim row;
    double t[TEST_N], y[4 * TEST_N], e[TEST_N];
    char spec[512], stats[64];
} test_sim;

static void test_sim_init(test_sim *ts, const char *request_id)
{
    memset(ts, 0, sizeof *ts);
    for (int i = 0; i < TEST_N; i++) {
        ts->t[i] = 0.1 * i;
        for (int c = 0; c < 4; c++) ts->y[c * TEST_N + i] = sin(0.3 * i + c) / 3.0;
        ts->e[i] = 1.0 + 1e-12 * i;
    }
    ts->y[0] = -0.0;     /* the encoding keeps every bit */
    ts->e[1] = 4.9e-324; /* a subnormal */
    snprintf(ts->spec, sizeof ts->spec, "{\"t_span\":[0,1.5]}");
    snprintf(ts->stats, sizeof ts->stats, "{\"nfev\":7}");
    store_sim *r = &ts->row;
    r->spec_json = ts->spec;
    r->stats_json = ts->stats;
    r->status = 0;
    r->n = TEST_N;
    r->energy[0] = 1.25;
    r->energy[1] = 1.5;
    r->energy[2] = 1e-9;
    r->seconds = 0.125;
    r->t = ts->t;
    r->y = ts->y;
    r->e = ts->e;
    snprintf(r->request_id, sizeof r->request_id, "%s", request_id ? request_id : "");
}

/* store_model_create with a small spec; m keeps no pointer into here. */
static store_rc test_model_create(store *s, store_model *m, const char *name, const char *sim_id,
                                  const char *request_id, int *replay)
{
    char spec[] = "{\"preset\":\"test\"}";
    memset(m, 0, sizeof *m);
    snprintf(m->name, sizeof m->name, "%s", name ? name : "");
    snprintf(m->simulation_id, sizeof m->simulation_id, "%s", sim_id ? sim_id : "");
    snprintf(m->request_id, sizeof m->request_id, "%s", request_id ? request_id : "");
    m->spec_json = spec;
    store_rc r = store_model_create(s, m, replay);
    m->spec_json = NULL;
    return r;
}

/* The job counts in spec_model_states order. */
static int test_counts(store *s, long long counts[5])
{
    return store_job_counts(s, spec_model_states, counts, 5) == STORE_OK ? 0 : -1;
}

/* The status of model id ("" when it cannot be read). */
static void test_status(store *s, const char *id, char *status, char *job_state)
{
    store_model m;
    status[0] = job_state[0] = '\0';
    if (store_model_get(s, id, 0, &m) != STORE_OK) return;
    snprintf(status, STORE_STATE_MAX, "%s", m.status);
    snprintf(job_state, STORE_STATE_MAX, "%s", m.job_state);
    store_model_free(&m);
}

/* ---- migrations ---- */

TEST(store_migrate_fresh_creates_folder_and_schema)
{
    tmpdb t;
    char err[256];
    int from = -1, to = -1, latest = store_latest_version();
    int64_t n = -1;
    CHECK(latest >= 1);
    CHECK(tmpdb_make(&t, "a/b/store.db") == 0);
    store *s = store_open(t.path, err, sizeof err);
    CHECK_MSG(s != NULL, "%s", err);
    CHECK(store_ping(s) != 0); /* version 0: not ready */
    CHECK_MSG(store_migrate(s, &from, &to, err, sizeof err) == 0, "%s", err);
    CHECK(from == 0 && to == latest);
    CHECK(store_ping(s) == 0);
    CHECK(store_migrate(s, &from, &to, err, sizeof err) == 0); /* a no-op the second time */
    CHECK(from == latest && to == latest);
    store_close(s);
    s = store_open(t.path, err, sizeof err);
    CHECK(s != NULL);
    CHECK(store_ping(s) == 0); /* the version is in the file */
    CHECK(store_count(s, "simulations", &n) == STORE_OK && n == 0);
    test_close(s, &t);
}

TEST(store_migrate_upgrades_each_older_version)
{
    int latest = store_latest_version();
    for (int k = 0; k < latest; k++) {
        tmpdb t;
        char err[256];
        int from = -1, to = -1, replay = -1;
        test_sim ts;
        store_model m;
        CHECK(tmpdb_make(&t, "store.db") == 0);
        CHECK_MSG(test_build_db(t.path, k, k) == 0, "building a version %d database", k);
        store *s = store_open(t.path, err, sizeof err);
        CHECK_MSG(s != NULL, "%s", err);
        CHECK(store_ping(s) != 0);
        CHECK_MSG(store_migrate(s, &from, &to, err, sizeof err) == 0, "from %d: %s", k, err);
        CHECK_MSG(from == k && to == latest, "from %d: got %d -> %d", k, from, to);
        CHECK(store_ping(s) == 0);
        /* the upgraded schema takes a simulation and a model trained on it */
        test_sim_init(&ts, NULL);
        CHECK(store_sim_insert(s, &ts.row) == STORE_OK);
        CHECK(test_model_create(s, &m, "m", ts.row.id, NULL, &replay) == STORE_OK);
        test_close(s, &t);
    }
}

TEST(store_migrate_refuses_a_newer_database)
{
    tmpdb t;
    char err[256] = "";
    int from = -1, to = -1, latest = store_latest_version();
    CHECK(tmpdb_make(&t, "store.db") == 0);
    CHECK(test_build_db(t.path, latest, latest + 1) == 0);
    store *s = store_open(t.path, err, sizeof err);
    CHECK(s != NULL);
    CHECK(store_migrate(s, &from, &to, err, sizeof err) == -1);
    CHECK_MSG(strstr(err, "newer") != NULL, "err: %s", err);
    CHECK(from == latest + 1 && to == latest + 1);
    CHECK(store_ping(s) != 0);
    store_close(s);
    CHECK(test_peek(t.path, "PRAGMA user_version", NULL) == latest + 1); /* untouched */
    tmpdb_remove(&t);
}

/* ---- simulations ---- */

TEST(store_sim_insert_is_idempotent_by_request_id)
{
    tmpdb t;
    test_sim a, b, c;
    char id[STORE_ID_MAX];
    int64_t n = 0;
    store *s = test_open(&t);
    CHECK(s != NULL);
    test_sim_init(&a, "req-1");
    CHECK(store_sim_insert(s, &a.row) == STORE_OK);
    CHECK(a.row.seq > 0 && !strncmp(a.row.id, "sim_", 4) && a.row.created_at[0]);
    test_sim_init(&b, "req-1");
    CHECK(store_sim_insert(s, &b.row) == STORE_CONFLICT);
    CHECK(!strcmp(b.row.id, a.row.id)); /* the replay gets the first id */
    CHECK(store_count(s, "simulations", &n) == STORE_OK && n == 1);
    CHECK(store_sim_by_request(s, "req-1", id) == STORE_OK && !strcmp(id, a.row.id));
    CHECK(store_sim_by_request(s, "req-2", id) == STORE_NOT_FOUND);
    test_sim_init(&c, NULL); /* without a request id every insert is new */
    CHECK(store_sim_insert(s, &c.row) == STORE_OK);
    CHECK(store_sim_insert(s, &c.row) == STORE_OK);
    CHECK(store_count(s, "simulations", &n) == STORE_OK && n == 3);
    test_close(s, &t);
}

TEST(store_sim_round_trips_every_bit)
{
    tmpdb t;
    test_sim a;
    store_sim got;
    store *s = test_open(&t);
    CHECK(s != NULL);
    test_sim_init(&a, "req-rt");
    CHECK(store_sim_insert(s, &a.row) == STORE_OK);
    CHECK(store_sim_get(s, a.row.id, 1, &got) == STORE_OK);
    int same = got.n == TEST_N && got.seq == a.row.seq && !strcmp(got.id, a.row.id) &&
               !strcmp(got.created_at, a.row.created_at) && !strcmp(got.request_id, "req-rt") &&
               !strcmp(got.spec_json, a.spec) && !strcmp(got.stats_json, a.stats) &&
               got.seconds == a.row.seconds &&
               !memcmp(got.energy, a.row.energy, sizeof got.energy) &&
               !memcmp(got.t, a.t, sizeof a.t) && !memcmp(got.y, a.y, sizeof a.y) &&
               !memcmp(got.e, a.e, sizeof a.e);
    store_sim_free(&got);
    CHECK(same);
    CHECK(store_sim_get(s, a.row.id, 0, &got) == STORE_OK);
    same = got.t == NULL && got.y == NULL && got.e == NULL && got.n == TEST_N;
    store_sim_free(&got);
    CHECK(same);
    CHECK(store_sim_get(s, "sim_none", 1, &got) == STORE_NOT_FOUND);
    test_close(s, &t);
}

TEST(store_lists_page_newest_first)
{
    tmpdb t;
    test_sim a;
    store_sim page[2];
    store_model mp[3], m;
    int64_t seq[5], before = 0;
    int count = -1, more = -1, replay, got = 0;
    store *s = test_open(&t);
    CHECK(s != NULL);
    for (int i = 0; i < 5; i++) {
        test_sim_init(&a, NULL);
        CHECK(store_sim_insert(s, &a.row) == STORE_OK);
        seq[i] = a.row.seq;
    }
    do { /* pages of 2: 5 4 | 3 2 | 1 */
        CHECK(store_sim_list(s, before, 2, page, &count, &more) == STORE_OK);
        CHECK(count == (got < 4 ? 2 : 1) && more == (got < 4));
        for (int i = 0; i < count; i++) {
            int ok = page[i].seq == seq[4 - got] && page[i].t == NULL && page[i].spec_json;
            before = page[i].seq;
            store_sim_free(&page[i]);
            got++;
            CHECK(ok);
        }
    } while (more);
    CHECK(got == 5);
    CHECK(store_sim_list(s, 0, 0, page, &count, &more) == STORE_OK && count == 0 && more == 1);
    /* models: the same pages, with a status filter */
    for (int i = 0; i < 3; i++)
        CHECK(test_model_create(s, &m, NULL, NULL, NULL, &replay) == STORE_OK);
    store_job job;
    CHECK(store_job_claim(s, &job) == STORE_OK); /* the oldest is running now */
    store_job_free(&job);
    CHECK(store_model_list(s, NULL, 0, 3, mp, &count, &more) == STORE_OK);
    CHECK(count == 3 && more == 0);
    int newest_first = mp[0].seq > mp[1].seq && mp[1].seq > mp[2].seq && !mp[2].weights;
    int oldest_running = !strcmp(mp[2].status, "running");
    for (int i = 0; i < count; i++) store_model_free(&mp[i]);
    CHECK(newest_first && oldest_running);
    CHECK(store_model_list(s, "queued", 0, 1, mp, &count, &more) == STORE_OK);
    CHECK(count == 1 && more == 1);
    before = mp[0].seq;
    store_model_free(&mp[0]);
    CHECK(store_model_list(s, "queued", before, 3, mp, &count, &more) == STORE_OK);
    CHECK(count == 1 && more == 0);
    store_model_free(&mp[0]);
    CHECK(store_model_list(s, "running", 0, 3, mp, &count, &more) == STORE_OK && count == 1);
    store_model_free(&mp[0]);
    CHECK(store_model_list(s, "failed", 0, 3, mp, &count, &more) == STORE_OK && count == 0);
    test_close(s, &t);
}

TEST(store_sim_delete_cascades_only_when_asked)
{
    tmpdb t;
    test_sim a;
    store_sim got;
    store_model m, m2, gm;
    char ids[4][STORE_ID_MAX];
    long long counts[5];
    int64_t n = 0;
    int replay, count = 0;
    store_history_row h[2] = {{0, 0, 1, 1.0, 0.5, 0.25, 0.125, 1e-3},
                              {0, 1, 2, 0.5, 0.25, 0.125, 0.0625, 1e-3}};
    store_history_row *rows = NULL;
    size_t nrows = 9;
    store *s = test_open(&t);
    CHECK(s != NULL);
    test_sim_init(&a, NULL);
    CHECK(store_sim_insert(s, &a.row) == STORE_OK);
    CHECK(test_model_create(s, &m, "on-sim", a.row.id, NULL, &replay) == STORE_OK);
    CHECK(test_model_create(s, &m2, "inline", NULL, NULL, &replay) == STORE_OK);
    CHECK(store_history_add(s, m.id, h, 2) == STORE_OK);
    CHECK(store_sim_models(s, a.row.id, ids, 4, &count) == STORE_OK);
    CHECK(count == 1 && !strcmp(ids[0], m.id));
    CHECK(store_sim_delete(s, a.row.id, 0) == STORE_CONFLICT);
    CHECK_MSG(strstr(store_errmsg(s), "1 model(s)") != NULL, "%s", store_errmsg(s));
    CHECK(store_sim_get(s, a.row.id, 0, &got) == STORE_OK); /* nothing deleted */
    store_sim_free(&got);
    CHECK(store_model_get(s, m.id, 0, &gm) == STORE_OK);
    store_model_free(&gm);
    CHECK(store_sim_delete(s, a.row.id, 1) == STORE_OK);
    CHECK(store_sim_get(s, a.row.id, 0, &got) == STORE_NOT_FOUND);
    CHECK(store_model_get(s, m.id, 0, &gm) == STORE_NOT_FOUND);
    CHECK(store_history_get(s, m.id, &rows, &nrows) == STORE_OK && nrows == 0);
    free(rows);
    CHECK(test_counts(s, counts) == 0 && counts[0] == 1); /* only the other model's job */
    CHECK(store_count(s, "models", &n) == STORE_OK && n == 1);
    CHECK(store_sim_delete(s, a.row.id, 1) == STORE_NOT_FOUND);
    CHECK(store_model_delete(s, m2.id) == STORE_OK);
    CHECK(store_model_delete(s, m2.id) == STORE_NOT_FOUND);
    CHECK(test_counts(s, counts) == 0 && counts[0] == 0);
    test_close(s, &t);
}

/* ---- models and jobs ---- */

TEST(store_model_create_is_idempotent_by_request_id)
{
    tmpdb t;
    store_model m1, m2;
    int64_t n = 0;
    int replay = -1;
    store *s = test_open(&t);
    CHECK(s != NULL);
    CHECK(test_model_create(s, &m1, "alpha", NULL, "r-1", &replay) == STORE_OK && replay == 0);
    CHECK(!strncmp(m1.id, "mdl_", 4) && !strncmp(m1.job_id, "job_", 4));
    CHECK(test_model_create(s, &m2, "other", NULL, "r-1", &replay) == STORE_CONFLICT);
    CHECK(replay == 1 && !strcmp(m2.id, m1.id));
    CHECK(test_model_create(s, &m2, "alpha", NULL, "r-2", &replay) == STORE_CONFLICT);
    CHECK(replay == 0); /* the name is taken */
    CHECK(test_model_create(s, &m2, "beta", "sim_none", NULL, &replay) == STORE_CONFLICT);
    CHECK(replay == 0); /* no such simulation */
    CHECK(store_count(s, "models", &n) == STORE_OK && n == 1);
    CHECK(store_model_get(s, "alpha", 0, &m2) == STORE_OK); /* by name */
    int same = !strcmp(m2.id, m1.id) && !strcmp(m2.status, "queued") &&
               !strcmp(m2.job_state, "queued") && !strcmp(m2.spec_json, "{\"preset\":\"test\"}") &&
               m2.checkpoint_epoch == -1 && m2.normalisation == NULL && m2.progress;
    store_model_free(&m2);
    CHECK(same);
    test_close(s, &t);
}

TEST(store_model_import_keeps_the_weights)
{
    tmpdb t;
    store_model m, got;
    unsigned char w[64];
    char spec[] = "{}", norm[] = "{\"t\":[0,1]}";
    int replay = -1;
    long long counts[5];
    store *s = test_open(&t);
    CHECK(s != NULL);
    for (size_t i = 0; i < sizeof w; i++) w[i] = (unsigned char)(i * 7);
    memset(&m, 0, sizeof m);
    snprintf(m.name, sizeof m.name, "imported");
    snprintf(m.request_id, sizeof m.request_id, "imp-1");
    m.spec_json = spec;
    m.normalisation = norm;
    m.weights = w;
    m.weights_len = sizeof w;
    CHECK(store_model_import(s, &m, &replay) == STORE_OK && replay == 0);
    CHECK(store_model_import(s, &m, &replay) == STORE_CONFLICT && replay == 1);
    CHECK(store_model_get(s, m.id, 1, &got) == STORE_OK);
    int same = !strcmp(got.status, "succeeded") && got.job_id[0] == '\0' &&
               got.weights_len == sizeof w && !memcmp(got.weights, w, sizeof w) &&
               !strcmp(got.normalisation, norm);
    store_model_free(&got);
    CHECK(same);
    CHECK(store_model_get(s, m.id, 0, &got) == STORE_OK);
    same = got.weights == NULL;
    store_model_free(&got);
    CHECK(same);
    CHECK(test_counts(s, counts) == 0 && counts[0] + counts[1] + counts[2] == 0); /* no job */
    test_close(s, &t);
}

TEST(store_job_claim_and_requeue)
{
    tmpdb t;
    store_model m1, m2;
    store_job j1, j2, j3;
    long long counts[5];
    char status[STORE_STATE_MAX], job_state[STORE_STATE_MAX];
    int replay, n = -1;
    store *s = test_open(&t);
    CHECK(s != NULL);
    CHECK(test_model_create(s, &m1, "one", NULL, NULL, &replay) == STORE_OK);
    CHECK(test_model_create(s, &m2, "two", NULL, NULL, &replay) == STORE_OK);
    CHECK(store_job_claim(s, &j1) == STORE_OK); /* the oldest first */
    int ok = !strcmp(j1.id, m1.job_id) && !strcmp(j1.model_id, m1.id) && j1.attempts == 1 &&
             j1.checkpoint == NULL && j1.checkpoint_epoch == -1 &&
             !strcmp(j1.spec_json, "{\"preset\":\"test\"}");
    store_job_free(&j1);
    CHECK(ok);
    test_status(s, m1.id, status, job_state);
    CHECK(!strcmp(status, "running") && !strcmp(job_state, "running"));
    CHECK(store_job_claim(s, &j2) == STORE_OK);
    ok = !strcmp(j2.model_id, m2.id);
    store_job_free(&j2);
    CHECK(ok);
    CHECK(store_job_claim(s, &j3) == STORE_NOT_FOUND && j3.spec_json == NULL);
    CHECK(store_job_requeue(s, m1.job_id) == STORE_OK);
    test_status(s, m1.id, status, job_state);
    CHECK(!strcmp(status, "queued") && !strcmp(job_state, "queued"));
    CHECK(test_counts(s, counts) == 0 && counts[0] == 1 && counts[1] == 1);
    CHECK(store_job_claim(s, &j1) == STORE_OK);
    ok = !strcmp(j1.model_id, m1.id) && j1.attempts == 2; /* a resume counts */
    store_job_free(&j1);
    CHECK(ok);
    CHECK(store_job_requeue_running(s, &n) == STORE_OK && n == 2); /* as after a crash */
    CHECK(test_counts(s, counts) == 0 && counts[0] == 2 && counts[1] == 0);
    test_status(s, m2.id, status, job_state);
    CHECK(!strcmp(status, "queued"));
    CHECK(store_job_requeue_running(s, &n) == STORE_OK && n == 0);
    test_close(s, &t);
}

TEST(store_job_checkpoint_round_trip_and_finish)
{
    tmpdb t;
    store_model m, got;
    store_job j;
    unsigned char ck[300], ck2[10], w[40];
    char norm[] = "{\"n\":1}", met[] = "{\"rmse\":0.5}", tim[] = "{\"wall_seconds\":2.5}";
    int replay;
    store *s = test_open(&t);
    CHECK(s != NULL);
    for (size_t i = 0; i < sizeof ck; i++) ck[i] = (unsigned char)(i ^ 0x5a);
    memset(ck2, 0xee, sizeof ck2);
    memset(w, 0x11, sizeof w);
    CHECK(test_model_create(s, &m, "ck", NULL, NULL, &replay) == STORE_OK);
    CHECK(store_job_claim(s, &j) == STORE_OK);
    store_job_free(&j);
    CHECK(store_job_checkpoint(s, m.job_id, ck, sizeof ck, 42) == STORE_OK);
    CHECK(store_model_get(s, m.id, 0, &got) == STORE_OK);
    int ok = got.checkpoint_epoch == 42;
    store_model_free(&got);
    CHECK(ok);
    CHECK(store_job_requeue(s, m.job_id) == STORE_OK);
    CHECK(store_job_claim(s, &j) == STORE_OK);
    ok = j.checkpoint_len == sizeof ck && !memcmp(j.checkpoint, ck, sizeof ck) &&
         j.checkpoint_epoch == 42 && j.attempts == 2;
    store_job_free(&j);
    CHECK(ok);
    CHECK(store_job_checkpoint(s, m.job_id, ck2, sizeof ck2, 50) == STORE_OK); /* replaces */
    CHECK(store_job_requeue(s, m.job_id) == STORE_OK);
    CHECK(store_job_claim(s, &j) == STORE_OK);
    ok = j.checkpoint_len == sizeof ck2 && !memcmp(j.checkpoint, ck2, sizeof ck2) &&
         j.checkpoint_epoch == 50;
    store_job_free(&j);
    CHECK(ok);
    store_job_outcome o = {.state = "succeeded",
                           .weights = w,
                           .weights_len = sizeof w,
                           .normalisation = norm,
                           .metrics = met,
                           .timings = tim};
    CHECK(store_job_finish(s, m.job_id, &o) == STORE_OK);
    CHECK(store_model_get(s, m.id, 1, &got) == STORE_OK);
    ok = !strcmp(got.status, "succeeded") && !strcmp(got.job_state, "succeeded") &&
         got.weights_len == sizeof w && !memcmp(got.weights, w, sizeof w) &&
         !strcmp(got.normalisation, norm) && !strcmp(got.metrics, met) &&
         !strcmp(got.timings, tim) && got.error == NULL && got.finished_at[0];
    store_model_free(&got);
    CHECK(ok);
    CHECK(test_peek(t.path, "SELECT count(*) = 0 FROM checkpoints WHERE job_id = ?1", m.job_id) ==
          1);
    test_close(s, &t);
}

TEST(store_job_finish_failed_and_cancel)
{
    tmpdb t;
    store_model m1, m2, m3, got;
    store_job j;
    int replay, now = -1, cancel = -1;
    store *s = test_open(&t);
    CHECK(s != NULL);
    CHECK(test_model_create(s, &m1, "queued", NULL, NULL, &replay) == STORE_OK);
    CHECK(test_model_create(s, &m2, "running", NULL, NULL, &replay) == STORE_OK);
    CHECK(test_model_create(s, &m3, "failing", NULL, NULL, &replay) == STORE_OK);
    CHECK(store_job_cancel(s, m1.id, &now) == STORE_OK && now == 1); /* queued: at once */
    CHECK(store_model_get(s, m1.id, 0, &got) == STORE_OK);
    int ok = !strcmp(got.status, "cancelled") && !strcmp(got.job_state, "cancelled");
    store_model_free(&got);
    CHECK(ok);
    CHECK(store_job_claim(s, &j) == STORE_OK); /* m1's job is not queued any more */
    ok = !strcmp(j.model_id, m2.id);
    store_job_free(&j);
    CHECK(ok);
    CHECK(store_job_cancel_requested(s, m2.job_id, &cancel) == STORE_OK && cancel == 0);
    CHECK(store_job_cancel(s, m2.id, &now) == STORE_OK && now == 0); /* running: flagged */
    CHECK(store_job_cancel_requested(s, m2.job_id, &cancel) == STORE_OK && cancel == 1);
    store_job_outcome cancelled = {.state = "cancelled"};
    CHECK(store_job_finish(s, m2.job_id, &cancelled) == STORE_OK);
    CHECK(store_job_cancel(s, m2.id, &now) == STORE_CONFLICT); /* already ended */
    CHECK(store_job_cancel_requested(s, "job_none", &cancel) == STORE_NOT_FOUND && cancel == 0);
    CHECK(store_job_claim(s, &j) == STORE_OK);
    store_job_free(&j);
    store_job_outcome failed = {.state = "failed", .error = "training diverged"};
    CHECK(store_job_finish(s, m3.job_id, &failed) == STORE_OK);
    CHECK(store_model_get(s, m3.id, 1, &got) == STORE_OK);
    ok = !strcmp(got.status, "failed") && got.error && !strcmp(got.error, "training diverged") &&
         got.weights == NULL && got.metrics == NULL;
    store_model_free(&got);
    CHECK(ok);
    test_close(s, &t);
}

/* ---- history ---- */

TEST(store_history_round_trip)
{
    tmpdb t;
    store_model m;
    store_history_row in[300], *out = NULL;
    size_t n = 0;
    int replay;
    store *s = test_open(&t);
    CHECK(s != NULL);
    CHECK(test_model_create(s, &m, "h", NULL, NULL, &replay) == STORE_OK);
    for (int i = 0; i < 300; i++) { /* more than the first allocation of 256 */
        store_history_row r = {i / 100, 1, i % 100, 1.0 / (i + 1), 0.5, 0.25, 0.125, 1e-3};
        in[i] = r;
    }
    in[7].loss = (double)INFINITY;
    in[8].loss_ic = (double)NAN;
    CHECK(store_history_add(s, m.id, in + 150, 150) == STORE_OK); /* out of order */
    CHECK(store_history_add(s, m.id, in, 150) == STORE_OK);
    in[9].loss = 9.0; /* a retried epoch replaces its row */
    CHECK(store_history_add(s, m.id, in + 9, 1) == STORE_OK);
    CHECK(store_history_get(s, m.id, &out, &n) == STORE_OK);
    int ok = n == 300;
    for (size_t i = 0; ok && i < n; i++)
        ok = out[i].window == in[i].window && out[i].epoch == in[i].epoch &&
             (i == 7 ? isnan(out[i].loss) : out[i].loss == in[i].loss) &&
             (i == 8 ? isnan(out[i].loss_ic) : out[i].loss_ic == in[i].loss_ic) &&
             out[i].lr == in[i].lr;
    free(out);
    CHECK(ok);
    CHECK(store_history_get(s, "mdl_none", &out, &n) == STORE_OK && n == 0);
    free(out);
    test_close(s, &t);
}

/* ---- fits ---- */

/* A dataset of TEST_N points measuring x only; *d keeps no pointer here. */
static store_rc test_dataset_insert(store *s, store_dataset *d)
{
    double t[TEST_N], x[TEST_N];
    for (int i = 0; i < TEST_N; i++) {
        t[i] = 0.1 * i;
        x[i] = cos(0.2 * i);
    }
    memset(d, 0, sizeof *d);
    d->n = TEST_N;
    d->has[0] = 1;
    d->t = t;
    d->y[0] = x;
    store_rc r = store_dataset_insert(s, d);
    d->t = d->y[0] = NULL;
    return r;
}

/* The seq a fit's create reports is its own row's, as a read gives it back
** and as the list's cursor needs it: not the rowid of the run rows written
** after it, nor of the datasets written before. (With today's WITHOUT ROWID
** fit_datasets the old order gave the same number by luck; with a rowid
** table, as tried by hand, this test fails on it.) */
TEST(store_fit_create_reports_its_own_seq)
{
    tmpdb t;
    store_dataset d[3];
    char ids[3][STORE_ID_MAX];
    char spec[] = "{\"dataset_ids\":[]}";
    store *s = test_open(&t);
    CHECK(s != NULL);
    for (int i = 0; i < 3; i++) {
        CHECK(test_dataset_insert(s, &d[i]) == STORE_OK);
        snprintf(ids[i], sizeof ids[i], "%s", d[i].id);
    }
    for (int k = 1; k <= 3; k++) { /* fits of 1, 2 and 3 runs */
        store_fit f, got;
        memset(&f, 0, sizeof f);
        f.spec_json = spec;
        CHECK(store_fit_create(s, &f, (const char(*)[STORE_ID_MAX])ids, k) == STORE_OK);
        CHECK(store_fit_get(s, f.id, 0, &got) == STORE_OK);
        CHECK(got.seq == f.seq);
        CHECK(test_peek(t.path, "SELECT seq FROM fits WHERE id = ?1", f.id) == f.seq);
        store_fit_free(&got);
    }
    test_close(s, &t);
}

/* ---- every bind checked ---- */

TEST(store_bind_failure_is_reported)
{
    tmpdb t;
    test_sim a;
    store_model m;
    store_job j;
    unsigned char small[8] = {1, 2, 3, 4, 5, 6, 7, 8}, big[200] = {0};
    int64_t n = -1;
    int replay;
    store *s = test_open(&t);
    CHECK(s != NULL);
    int limit = store_limit_length(s, -1);
    CHECK(limit > 1000);
    CHECK(store_limit_length(s, 100) == limit); /* the trajectory BLOBs are 128 bytes */
    test_sim_init(&a, NULL);
    CHECK(store_sim_insert(s, &a.row) == STORE_ERROR);
    CHECK_MSG(strstr(store_errmsg(s), "parameter 10 ") && strstr(store_errmsg(s), "too big"), "%s",
              store_errmsg(s));
    memset(a.spec, 'x', 150); /* now the spec fails first, and is the one reported */
    CHECK(store_sim_insert(s, &a.row) == STORE_ERROR);
    CHECK_MSG(strstr(store_errmsg(s), "parameter 4 ") != NULL, "%s", store_errmsg(s));
    CHECK(store_limit_length(s, limit) == 100);
    CHECK(store_count(s, "simulations", &n) == STORE_OK && n == 0); /* nothing inserted */
    test_sim_init(&a, NULL);
    CHECK(store_sim_insert(s, &a.row) == STORE_OK); /* the same statement, usable again */
    /* a checkpoint too big for the connection: refused, the last one kept */
    CHECK(test_model_create(s, &m, "ck", NULL, NULL, &replay) == STORE_OK);
    CHECK(store_job_claim(s, &j) == STORE_OK);
    store_job_free(&j);
    CHECK(store_job_checkpoint(s, m.job_id, small, sizeof small, 1) == STORE_OK);
    store_limit_length(s, 100);
    CHECK(store_job_checkpoint(s, m.job_id, big, sizeof big, 2) == STORE_ERROR);
    CHECK_MSG(strstr(store_errmsg(s), "parameter 2 ") != NULL, "%s", store_errmsg(s));
    store_limit_length(s, limit);
    CHECK(store_job_requeue(s, m.job_id) == STORE_OK);
    CHECK(store_job_claim(s, &j) == STORE_OK);
    int kept = j.checkpoint_len == sizeof small && !memcmp(j.checkpoint, small, sizeof small) &&
               j.checkpoint_epoch == 1;
    store_job_free(&j);
    CHECK(kept);
    test_close(s, &t);
}

/* ---- the pool ---- */

TEST(store_pool_lends_distinct_connections)
{
    tmpdb t;
    char err[256];
    int64_t n = -1;
    store *s = test_open(&t);
    CHECK(s != NULL);
    store_close(s);
    store_pool *p = store_pool_open(t.path, 2, err, sizeof err);
    CHECK_MSG(p != NULL, "%s", err);
    store *a = store_pool_get(p), *b = store_pool_get(p);
    int ok = a && b && a != b && store_ping(a) == 0 && store_ping(b) == 0 &&
             store_count(b, "models", &n) == STORE_OK && n == 0;
    store_pool_put(p, a);
    store_pool_put(p, b);
    store_pool_close(p);
    tmpdb_remove(&t);
    CHECK(ok);
}

/* The energy blob holds 4 figures (balance_max_rel the 4th); a row stored
** before it holds 3, and reads with the 4th NaN, the others intact. */
TEST(store_sim_energy_of_older_rows_reads_three_figures)
{
    tmpdb t;
    test_sim a;
    store_sim got;
    store *s = test_open(&t);
    CHECK(s != NULL);
    test_sim_init(&a, NULL);
    a.row.energy[3] = 2.5e-10;
    CHECK(store_sim_insert(s, &a.row) == STORE_OK);
    CHECK(store_sim_get(s, a.row.id, 0, &got) == STORE_OK);
    CHECK(got.energy[3] == 2.5e-10 && got.energy[2] == a.row.energy[2]);
    store_sim_free(&got);
    sqlite3 *db = NULL;
    CHECK(sqlite3_open(t.path, &db) == SQLITE_OK);
    CHECK(sqlite3_exec(db, "UPDATE simulations SET energy = substr(energy, 1, 24)", NULL, NULL,
                       NULL) == SQLITE_OK);
    CHECK(sqlite3_close(db) == SQLITE_OK);
    CHECK(test_peek(t.path, "SELECT length(energy) FROM simulations", NULL) == 24);
    CHECK(store_sim_get(s, a.row.id, 0, &got) == STORE_OK);
    CHECK(isnan(got.energy[3]) && !memcmp(got.energy, a.row.energy, 3 * sizeof got.energy[0]));
    store_sim_free(&got);
    test_close(s, &t);
}
