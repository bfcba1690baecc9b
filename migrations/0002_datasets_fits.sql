-- 0002_datasets_fits.sql: measured data and least-squares parameter fits
-- (server/store.c).
--
-- A dataset is one sensor log: its times and any of the four state
-- columns, little-endian float64 BLOBs of n_points values each (NaN marks a
-- missing sample; a column not measured is NULL), with the noise level
-- per column when known (JSON). A fit is a job of its own: its row is its
-- queue entry (state, cancel flag, attempts), its progress and, once done,
-- its result document and residuals (JSON text). fit_datasets lists the
-- runs of a fit in order; a dataset that a fit uses cannot be deleted
-- (ON DELETE RESTRICT) unless its fits go first.

CREATE TABLE datasets (
    seq         INTEGER PRIMARY KEY,
    id          TEXT NOT NULL UNIQUE,
    name        TEXT,
    created_at  TEXT NOT NULL,
    notes       TEXT,
    n_points    INTEGER NOT NULL,
    sigma       TEXT NOT NULL,          -- JSON: {"x": 0.001, ...} for the columns that have one
    t           BLOB NOT NULL,
    x           BLOB,
    theta       BLOB,
    v           BLOB,
    omega       BLOB
);

CREATE TABLE fits (
    seq           INTEGER PRIMARY KEY,
    id            TEXT NOT NULL UNIQUE,
    created_at    TEXT NOT NULL,
    updated_at    TEXT NOT NULL,
    spec          TEXT NOT NULL,        -- JSON: the fit request with its dataset_ids
    status        TEXT NOT NULL CHECK (status IN ('queued','running','succeeded','failed','cancelled')),
    progress      TEXT NOT NULL DEFAULT '{}',   -- JSON: iteration, cost
    result        TEXT,                 -- JSON: the result document
    residuals     TEXT,                 -- JSON: per run, per component
    simulation_id TEXT REFERENCES simulations(id) ON DELETE SET NULL,
    error         TEXT,
    cancel        INTEGER NOT NULL DEFAULT 0,
    attempts      INTEGER NOT NULL DEFAULT 0,
    started_at    TEXT,
    finished_at   TEXT
);
CREATE INDEX fits_status ON fits(status, seq);

CREATE TABLE fit_datasets (
    fit_id      TEXT NOT NULL REFERENCES fits(id) ON DELETE CASCADE,
    run         INTEGER NOT NULL,
    dataset_id  TEXT NOT NULL REFERENCES datasets(id) ON DELETE RESTRICT,
    PRIMARY KEY (fit_id, run)
) WITHOUT ROWID;
CREATE INDEX fit_datasets_dataset ON fit_datasets(dataset_id);
