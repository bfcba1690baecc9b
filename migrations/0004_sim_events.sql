-- 0004_sim_events.sql: the events of a simulation (server/store.c).
--
-- A simulation whose spec names events keeps their occurrences in one
-- BLOB of little-endian float64 values (NULL without events), laid out by
-- api_simulations.c: the event count, the index of the terminal event that
-- stopped the run (-1: none), where the run ended, then per event its
-- occurrence count k, k times and k states of 4 values (x, theta, v, omega).
ALTER TABLE simulations ADD COLUMN events BLOB;
