/*
** test_store_exp.c: the store's versions, aliases, tags, notes and list
** filters against a real SQLite file, and the upgrade that introduced
** them (migration 0007 rebuilds the models table): a database of version
** 6 holding a model with its job, history and checkpoint comes through
** with every row intact and the model as version 1 of its name.
*/
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "store.h"
#include "unit.h"

/* A fresh file under TMPDIR (path[300]); the folder is removed by rm. */
static int exp_path(char *dir, char *path)
{
    const char *tmp = getenv("TMPDIR");
    snprintf(dir, 256, "%s/pendulumd-exp-XXXXXX", tmp && *tmp ? tmp : "/tmp");
    if (!mkdtemp(dir)) return -1;
    snprintf(path, 300, "%s/store.db", dir);
    return 0;
}

static void exp_remove(const char *dir, const char *path)
{
    static const char *const suffix[] = {"", "-wal", "-shm", "-journal"};
    char p[320];
    for (size_t i = 0; i < sizeof suffix / sizeof suffix[0]; i++) {
        snprintf(p, sizeof p, "%s%s", path, suffix[i]);
        (void)unlink(p);
    }
    (void)rmdir(dir);
}

/* The integer sql gives on the file (one row, one column), or -1. */
static long long exp_peek(const char *path, const char *sql)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    long long v = -1;
    if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK &&
        sqlite3_prepare_v2(db, sql, -1, &st, NULL) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW)
        v = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(db);
    return v;
}

static store *exp_open(const char *path)
{
    char err[256];
    store *s = store_open(path, err, sizeof err);
    if (s && store_migrate(s, NULL, NULL, err, sizeof err)) {
        store_close(s);
        return NULL;
    }
    return s;
}

static store_rc exp_model(store *s, store_model *m, const char *name, int next_version)
{
    char spec[] = "{\"preset\":\"test\"}";
    int replay = 0;
    memset(m, 0, sizeof *m);
    snprintf(m->name, sizeof m->name, "%s", name);
    m->spec_json = spec;
    store_rc r = next_version ? store_model_create_version(s, m, &replay)
                              : store_model_create(s, m, &replay);
    m->spec_json = NULL;
    return r;
}

/* A version 6 database (migrations 1..6) with a simulation, a model on it,
** its running job with a checkpoint, and two history rows. */
static int exp_build_v6(const char *path)
{
    sqlite3 *db = NULL;
    int rc = sqlite3_open(path, &db);
    for (int n = 1; n <= 6 && rc == SQLITE_OK; n++)
        rc = sqlite3_exec(db, (const char *)store_migration(n)->data, NULL, NULL, NULL);
    if (rc == SQLITE_OK)
        rc = sqlite3_exec(
            db,
            "INSERT INTO simulations (id, created_at, spec, status, n_points, stats, energy,"
            " seconds, t, x, theta, v, omega, energy_values) VALUES ('sim_1', 't', '{}', 0, 0,"
            " '{}', x'', 0, x'', x'', x'', x'', x'', x'');"
            "INSERT INTO models (id, name, created_at, updated_at, simulation_id, spec, status)"
            " VALUES ('mdl_old', 'legacy', 't0', 't0', 'sim_1', '{\"a\":1}', 'running');"
            "INSERT INTO jobs (id, model_id, state, created_at, checkpoint_epoch)"
            " VALUES ('job_old', 'mdl_old', 'running', 't0', 40);"
            "INSERT INTO checkpoints (job_id, state) VALUES ('job_old', x'0102');"
            "INSERT INTO history (model_id, win, phase, epoch, loss) VALUES"
            " ('mdl_old', 0, 0, 10, 1.5), ('mdl_old', 0, 0, 20, 1.25);"
            "PRAGMA user_version = 6;",
            NULL, NULL, NULL);
    sqlite3_close(db);
    return rc == SQLITE_OK ? 0 : -1;
}

TEST(store_migrate_0007_keeps_models_jobs_history)
{
    char dir[256], path[300];
    store_model m, v2;
    CHECK(store_latest_version() >= 7);
    CHECK(exp_path(dir, path) == 0);
    CHECK(exp_build_v6(path) == 0);
    store *s = exp_open(path);
    CHECK(s != NULL);
    CHECK(store_model_get(s, "legacy", 0, &m) == STORE_OK);
    CHECK(!strcmp(m.id, "mdl_old") && m.version == 1 && !strcmp(m.job_id, "job_old") &&
          m.checkpoint_epoch == 40 && !strcmp(m.simulation_id, "sim_1"));
    store_model_free(&m);
    CHECK(exp_peek(path, "SELECT count(*) FROM history WHERE model_id = 'mdl_old'") == 2);
    CHECK(exp_peek(path, "SELECT length(state) FROM checkpoints WHERE job_id = 'job_old'") == 2);
    CHECK(exp_peek(path, "PRAGMA foreign_keys") == 0); /* a fresh connection's default */
    /* references still hold: a job cannot point at a missing model */
    CHECK(exp_model(s, &v2, "legacy", 0) == STORE_CONFLICT); /* the name stays taken */
    CHECK(exp_model(s, &v2, "legacy", 1) == STORE_OK && v2.version == 2);
    CHECK(store_model_delete(s, "mdl_old") == STORE_OK); /* its job and history go with it */
    CHECK(exp_peek(path, "SELECT count(*) FROM jobs WHERE model_id = 'mdl_old'") == 0);
    CHECK(exp_peek(path, "SELECT count(*) FROM history WHERE model_id = 'mdl_old'") == 0);
    store_close(s);
    exp_remove(dir, path);
}

TEST(store_versions_and_aliases_resolve)
{
    char dir[256], path[300], id[STORE_ID_MAX], *json = NULL;
    store_model a, b, c, got, rows[4];
    store_alias al[4];
    int n = 0, more = 0;
    CHECK(exp_path(dir, path) == 0);
    store *s = exp_open(path);
    CHECK(s != NULL);
    CHECK(exp_model(s, &a, "m", 0) == STORE_OK && a.version == 1);
    CHECK(exp_model(s, &b, "m", 1) == STORE_OK && b.version == 2);
    CHECK(exp_model(s, &c, "none", 1) == STORE_NOT_FOUND);
    CHECK(store_model_resolve(s, "m", id) == STORE_OK && !strcmp(id, b.id)); /* none succeeded */
    store_job_outcome ok = {.state = "succeeded"};
    CHECK(store_job_finish(s, a.job_id, &ok) == STORE_OK);
    CHECK(store_model_resolve(s, "m", id) == STORE_OK && !strcmp(id, a.id)); /* newest succeeded */
    CHECK(store_model_resolve(s, "m@2", id) == STORE_OK && !strcmp(id, b.id));
    CHECK(store_model_resolve(s, "m@3", id) == STORE_NOT_FOUND);
    CHECK(store_model_resolve(s, a.id, id) == STORE_OK && !strcmp(id, a.id));
    CHECK(store_alias_set(s, "m", "prod", b.id) == STORE_OK);
    CHECK(store_model_resolve(s, "m@prod", id) == STORE_OK && !strcmp(id, b.id));
    CHECK(store_alias_set(s, "m", "prod", a.id) == STORE_OK); /* moved */
    CHECK(store_model_get(s, "m@prod", 0, &got) == STORE_OK && got.version == 1);
    store_model_free(&got);
    CHECK(store_model_aliases(s, a.id, &json) == STORE_OK && !strcmp(json, "[\"prod\"]"));
    free(json);
    CHECK(store_alias_list(s, "m", NULL, al, 4, &n) == STORE_OK && n == 1 && al[0].version == 1);
    CHECK(store_model_versions(s, "m", 0, 1, rows, &n, &more) == STORE_OK && n == 1 && more &&
          rows[0].version == 2);
    store_model_free(&rows[0]);
    CHECK(store_model_versions(s, "m", 2, 4, rows, &n, &more) == STORE_OK && n == 1 && !more &&
          rows[0].version == 1);
    store_model_free(&rows[0]);
    CHECK(store_model_delete(s, a.id) == STORE_OK); /* the alias goes with its version */
    CHECK(store_model_resolve(s, "m@prod", id) == STORE_NOT_FOUND);
    CHECK(store_alias_delete(s, "m", "prod") == STORE_NOT_FOUND);
    store_close(s);
    exp_remove(dir, path);
}

/* A deleted version's number stays taken while its name has versions
** (migration 0008); the last one gone, the name starts again at 1. */
TEST(store_deleted_version_numbers_are_not_reused)
{
    char dir[256], path[300];
    store_model a, b, c, d, e;
    CHECK(exp_path(dir, path) == 0);
    store *s = exp_open(path);
    CHECK(s != NULL);
    CHECK(exp_model(s, &a, "m", 0) == STORE_OK && a.version == 1);
    CHECK(exp_model(s, &b, "m", 1) == STORE_OK && b.version == 2);
    CHECK(store_model_delete(s, b.id) == STORE_OK); /* the newest */
    CHECK(exp_model(s, &c, "m", 1) == STORE_OK && c.version == 3);
    CHECK(store_model_delete(s, a.id) == STORE_OK); /* an older one: no effect on the next */
    CHECK(exp_model(s, &d, "m", 1) == STORE_OK && d.version == 4);
    CHECK(store_model_delete(s, c.id) == STORE_OK && store_model_delete(s, d.id) == STORE_OK);
    CHECK(exp_model(s, &e, "m", 1) == STORE_NOT_FOUND); /* the name is gone */
    CHECK(exp_model(s, &e, "m", 0) == STORE_OK && e.version == 1);
    CHECK(exp_peek(path, "SELECT count(*) FROM model_version_marks") == 0);
    store_close(s);
    exp_remove(dir, path);
}

TEST(store_tags_notes_and_filters)
{
    char dir[256], path[300];
    store_model a, b, rows[4];
    store_meta meta;
    int n = 0, more = 0;
    CHECK(exp_path(dir, path) == 0);
    store *s = exp_open(path);
    CHECK(s != NULL);
    CHECK(exp_model(s, &a, "alpha-1", 0) == STORE_OK);
    CHECK(exp_model(s, &b, "beta-1", 0) == STORE_OK);
    CHECK(store_meta_get(s, STORE_T_MODEL, a.id, &meta) == STORE_OK && !strcmp(meta.tags, "[]") &&
          !meta.notes);
    store_meta_free(&meta);
    CHECK(store_meta_set(s, STORE_T_MODEL, a.id, "[\"x\",\"y\"]", 1, "n") == STORE_OK);
    CHECK(store_meta_set(s, STORE_T_MODEL, b.id, "[\"x\"]", 0, NULL) == STORE_OK);
    CHECK(store_meta_set(s, STORE_T_MODEL, "mdl_none", "[]", 0, NULL) == STORE_NOT_FOUND);
    CHECK(store_meta_set(s, STORE_T_MODEL, a.id, NULL, 0, NULL) == STORE_OK); /* keeps both */
    CHECK(store_meta_get(s, STORE_T_MODEL, a.id, &meta) == STORE_OK &&
          !strcmp(meta.tags, "[\"x\",\"y\"]") && meta.notes && !strcmp(meta.notes, "n"));
    store_meta_free(&meta);
    store_filter f = {"[\"x\"]", NULL, NULL, NULL, NULL, -1};
    CHECK(store_model_find(s, &f, 0, 4, rows, &n, &more) == STORE_OK && n == 2);
    for (int i = 0; i < n; i++) store_model_free(&rows[i]);
    f.tags = "[\"x\",\"y\"]";
    CHECK(store_model_find(s, &f, 0, 4, rows, &n, &more) == STORE_OK && n == 1 &&
          !strcmp(rows[0].id, a.id));
    store_model_free(&rows[0]);
    store_filter g = {NULL, NULL, NULL, "beta", "queued", -1};
    CHECK(store_model_find(s, &g, 0, 4, rows, &n, &more) == STORE_OK && n == 1 &&
          !strcmp(rows[0].id, b.id));
    store_model_free(&rows[0]);
    store_filter h = {NULL, b.created_at, NULL, NULL, NULL, -1}; /* exclusive */
    CHECK(store_model_find(s, &h, 0, 4, rows, &n, &more) == STORE_OK && n == 0);
    store_filter p = {"[\"x\"]", NULL, NULL, NULL, NULL, -1};
    CHECK(store_model_find(s, &p, 0, 1, rows, &n, &more) == STORE_OK && n == 1 && more &&
          !strcmp(rows[0].id, b.id));
    long long seq = rows[0].seq;
    store_model_free(&rows[0]);
    CHECK(store_model_find(s, &p, seq, 1, rows, &n, &more) == STORE_OK && n == 1 && !more &&
          !strcmp(rows[0].id, a.id));
    store_model_free(&rows[0]);
    store_close(s);
    exp_remove(dir, path);
}
