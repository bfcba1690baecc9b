-- 0009_sim_names.sql: a simulation's name (server/spec.c validates it:
-- a model name's characters), NULL when it was given none. Lists filter
-- on it with ?name_prefix= (server/store.c's FILTER), newest first, so
-- the index serves the prefix scan of a name and the order of a page.
ALTER TABLE simulations ADD COLUMN name TEXT;
CREATE INDEX simulations_name ON simulations(name, seq);
