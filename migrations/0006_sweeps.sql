-- 0006_sweeps.sql: parameter sweeps (server/store.c).
--
-- A sweep: many runs of one base spec, reduced to columns of figures. A
-- small sweep is stored succeeded with its result at once; a large one is a
-- job whose row is its queue entry (state, cancel flag, attempts), as fits
-- are. The result is the columns document (JSON text); the runs'
-- trajectories are not stored: GET /v1/sweeps/{id}/runs/{i} recomputes one
-- from the spec.
CREATE TABLE sweeps (
    seq         INTEGER PRIMARY KEY,
    id          TEXT NOT NULL UNIQUE,
    created_at  TEXT NOT NULL,
    updated_at  TEXT NOT NULL,
    spec        TEXT NOT NULL,          -- JSON: the request, with the runs' max_steps
    status      TEXT NOT NULL CHECK (status IN ('queued','running','succeeded','failed','cancelled')),
    n_runs      INTEGER NOT NULL,
    progress    TEXT NOT NULL DEFAULT '{}',   -- JSON: runs_done, n_runs, fraction
    result      TEXT,                   -- JSON: {"columns": {...}, "nonfinite": N, "seconds": S}
    error       TEXT,
    cancel      INTEGER NOT NULL DEFAULT 0,
    attempts    INTEGER NOT NULL DEFAULT 0,
    started_at  TEXT,
    finished_at TEXT
);
CREATE INDEX sweeps_status ON sweeps(status, seq);
