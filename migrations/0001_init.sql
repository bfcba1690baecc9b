-- 0001_init.sql: the first schema of pendulumd's store (server/store.c).
--
-- Applied by the daemon at start-up inside one transaction; the schema
-- version lives in PRAGMA user_version (set by the daemon, not here).
-- Public ids are text ("sim_...", "mdl_...", "job_..."); seq gives the
-- insertion order that lists and the job queue follow.
-- Trajectories are little-endian float64 arrays in BLOB columns, one per
-- component; specs, stats, metrics and progress are JSON text.

CREATE TABLE simulations (
    seq         INTEGER PRIMARY KEY,
    id          TEXT NOT NULL UNIQUE,
    created_at  TEXT NOT NULL,
    request_id  TEXT UNIQUE,
    spec        TEXT NOT NULL,          -- JSON: the spec with every default filled in
    status      INTEGER NOT NULL,       -- ode_status
    n_points    INTEGER NOT NULL,
    stats       TEXT NOT NULL,          -- JSON: nfev, naccept, nreject
    energy      BLOB NOT NULL,          -- 3 x float64: initial, final, max_rel_drift
    seconds     REAL NOT NULL,
    t           BLOB NOT NULL,          -- n_points x float64 each
    x           BLOB NOT NULL,
    theta       BLOB NOT NULL,
    v           BLOB NOT NULL,
    omega       BLOB NOT NULL,
    energy_values BLOB NOT NULL
);

CREATE TABLE models (
    seq           INTEGER PRIMARY KEY,
    id            TEXT NOT NULL UNIQUE,
    name          TEXT UNIQUE,
    created_at    TEXT NOT NULL,
    updated_at    TEXT NOT NULL,
    request_id    TEXT UNIQUE,
    simulation_id TEXT REFERENCES simulations(id) ON DELETE RESTRICT,
    spec          TEXT NOT NULL,        -- JSON: the training spec as submitted
    status        TEXT NOT NULL CHECK (status IN ('queued','running','succeeded','failed','cancelled')),
    normalisation TEXT,                 -- JSON: t and state means and scales
    weights       BLOB,                 -- the model file (core/model_io.h format)
    metrics       TEXT,                 -- JSON: per component, against the reference
    timings       TEXT,                 -- JSON: per phase
    error         TEXT
);
CREATE INDEX models_status ON models(status, seq);

CREATE TABLE jobs (
    seq          INTEGER PRIMARY KEY,
    id           TEXT NOT NULL UNIQUE,
    model_id     TEXT NOT NULL UNIQUE REFERENCES models(id) ON DELETE CASCADE,
    state        TEXT NOT NULL CHECK (state IN ('queued','running','succeeded','failed','cancelled')),
    progress     TEXT NOT NULL DEFAULT '{}',   -- JSON: phase, epoch, epochs_total, ...
    losses       TEXT,                         -- JSON: the latest loss terms
    error        TEXT,
    cancel       INTEGER NOT NULL DEFAULT 0,   -- cancellation requested
    attempts     INTEGER NOT NULL DEFAULT 0,   -- starts, counting resumes
    created_at   TEXT NOT NULL,
    started_at   TEXT,
    finished_at  TEXT,
    checkpoint   BLOB,                         -- core training state (pinn checkpoint)
    checkpoint_epoch INTEGER,
    checkpoint_at TEXT
);
CREATE INDEX jobs_state ON jobs(state, seq);

CREATE TABLE history (
    model_id     TEXT NOT NULL REFERENCES models(id) ON DELETE CASCADE,
    win          INTEGER NOT NULL,             -- time window (0-based)
    phase        INTEGER NOT NULL,             -- 0 pretrain, 1 physics, 2 lbfgs
    epoch        INTEGER NOT NULL,             -- epoch (iteration) within the phase
    loss         REAL,                         -- NULL when not finite
    loss_data    REAL,
    loss_physics REAL,
    loss_ic      REAL,
    lr           REAL,
    PRIMARY KEY (model_id, win, phase, epoch)
) WITHOUT ROWID;
