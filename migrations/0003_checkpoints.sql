-- Training checkpoints in a table of their own. A job's row is updated by
-- every progress write (about once a second), and SQLite writes a row whole,
-- overflow pages included: with the 20-40 MB training state in the row,
-- each progress update copied it. Here the state is written only when a
-- checkpoint is stored; the job keeps its epoch and time for the API.
CREATE TABLE checkpoints (
    job_id TEXT PRIMARY KEY REFERENCES jobs(id) ON DELETE CASCADE,
    state  BLOB NOT NULL
);
INSERT INTO checkpoints (job_id, state)
    SELECT id, checkpoint FROM jobs WHERE checkpoint IS NOT NULL;
ALTER TABLE jobs DROP COLUMN checkpoint;
