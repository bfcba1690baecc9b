-- 0007_versions_tags.sql: model versions and aliases; tags and notes on
-- simulations, models, datasets and fits (server/store.c).
--
-- A model name now names a line of versions: each version is its own row
-- (its own id, job, history and weights) with (name, version) unique.
-- SQLite cannot drop the UNIQUE constraint that 0001 put on models.name,
-- so the table is rebuilt, as SQLite's own procedure for schema changes
-- says: store_migrate runs the migrations with foreign keys off and checks
-- them (PRAGMA foreign_key_check) before it commits, so dropping the old
-- table neither cascades into jobs and history nor leaves a reference
-- dangling. Every existing model becomes version 1 of its name.
--
-- Aliases ("production") point at one version's row and go with it.
-- tags is a JSON array of short strings (validated by server/spec.c),
-- '[]' when none; notes is free text or NULL.

CREATE TABLE models_v7 (
    seq           INTEGER PRIMARY KEY,
    id            TEXT NOT NULL UNIQUE,
    name          TEXT,
    version       INTEGER NOT NULL DEFAULT 1,
    created_at    TEXT NOT NULL,
    updated_at    TEXT NOT NULL,
    request_id    TEXT UNIQUE,
    simulation_id TEXT REFERENCES simulations(id) ON DELETE RESTRICT,
    spec          TEXT NOT NULL,
    status        TEXT NOT NULL CHECK (status IN ('queued','running','succeeded','failed','cancelled')),
    normalisation TEXT,
    weights       BLOB,
    metrics       TEXT,
    timings       TEXT,
    error         TEXT,
    tags          TEXT NOT NULL DEFAULT '[]',
    notes         TEXT,
    UNIQUE (name, version)
);
INSERT INTO models_v7 (seq, id, name, version, created_at, updated_at, request_id, simulation_id,
                       spec, status, normalisation, weights, metrics, timings, error)
    SELECT seq, id, name, 1, created_at, updated_at, request_id, simulation_id,
           spec, status, normalisation, weights, metrics, timings, error FROM models;
DROP TABLE models;
ALTER TABLE models_v7 RENAME TO models;
CREATE INDEX models_status ON models(status, seq);

CREATE TABLE model_aliases (
    name     TEXT NOT NULL,
    alias    TEXT NOT NULL,
    model_id TEXT NOT NULL REFERENCES models(id) ON DELETE CASCADE,
    set_at   TEXT NOT NULL,
    PRIMARY KEY (name, alias)
) WITHOUT ROWID;
CREATE INDEX model_aliases_model ON model_aliases(model_id);

ALTER TABLE simulations ADD COLUMN tags TEXT NOT NULL DEFAULT '[]';
ALTER TABLE simulations ADD COLUMN notes TEXT;
ALTER TABLE datasets ADD COLUMN tags TEXT NOT NULL DEFAULT '[]';
ALTER TABLE fits ADD COLUMN tags TEXT NOT NULL DEFAULT '[]';
ALTER TABLE fits ADD COLUMN notes TEXT;
