-- 0008_sweep_tags_version_marks.sql: tags and notes on sweeps, and version
-- numbers that are never handed out twice (server/store.c).
--
-- Sweeps carry tags and notes as the other resources do since 0007.
--
-- A deleted version keeps its number taken, as MLflow's registry does (it
-- marks a deleted version instead of freeing its number): "name@3" names
-- one training for as long as the name lives, so a link, a notebook or a
-- log that says name@3 never comes to mean another model. The newest
-- number a name has used is kept here when a version is deleted; the
-- next version is one past the larger of it and the versions that
-- remain. When the last version of a name goes, the name goes with it
-- (as deleting a registered model in MLflow does), and a new model of
-- that name starts again at 1.
ALTER TABLE sweeps ADD COLUMN tags TEXT NOT NULL DEFAULT '[]';
ALTER TABLE sweeps ADD COLUMN notes TEXT;

CREATE TABLE model_version_marks (
    name TEXT PRIMARY KEY,
    last INTEGER NOT NULL
) WITHOUT ROWID;

CREATE TRIGGER models_version_mark AFTER DELETE ON models WHEN old.name IS NOT NULL
BEGIN
    INSERT INTO model_version_marks (name, last) VALUES (old.name, old.version)
        ON CONFLICT (name) DO UPDATE SET last = max(last, excluded.last);
    DELETE FROM model_version_marks
        WHERE name = old.name AND NOT EXISTS (SELECT 1 FROM models WHERE name = old.name);
END;
