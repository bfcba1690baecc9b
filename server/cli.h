/*
** cli.h: the offline subcommands of `pendulumd` (no daemon, no database).
**
** `simulate` reads a spec from a file or stdin and writes the result to
** stdout; `train` fits a PINN to a simulation and writes a model file;
** `predict` evaluates a model file. It goes through the same spec parser and renderer as
** POST /v1/simulations, so offline and served results are identical.
** Each function takes the subcommand's argv (argv[0] is the subcommand
** name) and returns the process exit status:
**   0 success, 1 the computation failed (the result says why),
**   2 usage error or invalid input (message on stderr).
*/
#ifndef CLI_H
#define CLI_H

#include <stddef.h>
#include <stdio.h>

#include <stdatomic.h>

int cli_simulate(int argc, char **argv);

/* `pendulumd sweep SPEC.json|- [--format json|csv]`: the body of POST
** /v1/sweeps, validated by spec_parse_sweep and computed by sweeps_run on
** every core; the columns on stdout. */
int cli_sweep(int argc, char **argv);

/* `pendulumd train SPEC.json|- --out MODEL.bin [--threads N]
** [--checkpoint FILE] [--resume FILE]`: RK reference, PINN training with
** progress on stderr, the model file, and a JSON report on stdout. *stop
** (set by main's SIGINT/SIGTERM handler) cancels training; with
** --checkpoint the state is saved first, so --resume continues later. */
int cli_train(int argc, char **argv, const atomic_int *stop);

/* `pendulumd predict --model MODEL.bin [--format json|csv]`: reads
** {"t": [...]} or {"t_span": [a, b], "n_points": N} on stdin. */
int cli_predict(int argc, char **argv);

/* `pendulumd fit SPEC.json|- [--residuals] [--max-points N]`: the fit
** request with its data inline ("dataset": the dataset body, or a CSV or
** JSON file's path), fitted offline; prints the result document of
** GET /v1/fits/{id} (fits.h). */
int cli_fit(int argc, char **argv);

/* Write len bytes to path atomically (a temporary file, fsync, rename).
** Returns 0, or -1 with errno set. */
int cli_write_file(const char *path, const void *data, size_t len);

/* Read all of f (at most max bytes) into a new NUL-terminated buffer.
** Returns 0, -1 on a read error, -2 when f holds more than max bytes. */
int cli_read_all(FILE *f, size_t max, char **buf, size_t *len);

#endif
