-- 0005_sim_sensitivities.sql: the sensitivities of a simulation
-- (server/store.c).
--
-- A simulation whose spec names sensitivities keeps them, as part of its
-- result, in one BLOB of little-endian float64 values (NULL without),
-- laid out by api_simulations.c: the status of their run, its nfev,
-- naccept and nreject, then 4 columns of n_points values per quantity in
-- the spec's order (dx/dq, dtheta/dq, dv/dq, domega/dq). Recomputing them
-- on a read could differ from what the POST returned; storing them cannot.
ALTER TABLE simulations ADD COLUMN sensitivities BLOB;
