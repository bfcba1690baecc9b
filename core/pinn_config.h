/*
** pinn_config.h: what a training run is given: its hyper-parameters (with
** the two presets and their validation) and the reference trajectory, and
** the hashes that tie a checkpoint to both.
**
** Part of the PINN trainer (pinn.h is the umbrella header). The config is
** a plain struct of numbers so that server/spec.c can fill and report it
** field by field; everything that reads it trusts pinn_config_validate.
*/
#ifndef PINN_CONFIG_H
#define PINN_CONFIG_H

#include <stddef.h>
#include <stdint.h>

#include "pendulum.h"

#define PINN_MAX_FREQ    16 /* time-feature frequencies (2 modes x harmonics) */
#define PINN_MAX_WINDOWS 64

typedef enum { PINN_PRETRAIN = 0, PINN_PHYSICS = 1, PINN_LBFGS = 2, PINN_N_PHASES = 3 } pinn_phase;

/* "pretrain", "physics", "lbfgs"; "?" otherwise. */
const char *pinn_phase_name(pinn_phase p);

typedef enum {
    PINN_OK = 0,
    PINN_CANCELLED, /* the cancel flag was set, or a hook returned non-zero */
    PINN_EINVAL,    /* bad data or config (see the error message) */
    PINN_ENOMEM,
    PINN_EDIVERGED, /* the loss became NaN / Inf */
    PINN_EBADRESUME /* the resume buffer is corrupt or from another data/config */
} pinn_status;

/* "ok", "cancelled", "invalid", "no_memory", "diverged", "bad_resume". */
const char *pinn_status_name(pinn_status s);

/* Every hyper-parameter of a training run. Field names follow the training
** spec of `pendulumd train` and POST /v1/models (network.* and training.*,
** see README.md and docs/API.md); the bounds noted here are the field
** table's (pinn_config_fields), which is what is enforced. */
typedef struct pinn_config {
    /* network.* */
    int hidden_layers; /* >= 1, hidden layers + 1 <= MLP_MAX_LAYERS */
    int width;         /* units per hidden layer, >= 1 */
    int time_features; /* harmonics per normal mode: inputs tau plus sin/cos(k w_m t),
                          k = 1..time_features, m = both modes; 0 = tau only */
    /* training.* */
    long pretrain_epochs;  /* AdamW epochs on L_data, >= 0 */
    long physics_epochs;   /* AdamW epochs on the total, >= 0 */
    long lbfgs_iterations; /* L-BFGS iterations on the total, >= 0 */
    double lr;             /* AdamW learning rate of the pretrain phase, > 0 */
    double physics_lr;     /* AdamW learning rate of the physics phase, > 0 */
    double lr_decay;       /* lr at the end of each AdamW phase / lr at its start,
                              exponential in between; 1 = constant, (0, 1] */
    double weight_decay;   /* AdamW decoupled weight decay, >= 0 */
    double beta1, beta2;   /* AdamW moments, [0, 1) */
    double adam_eps;       /* AdamW epsilon, > 0 */
    double lambda_data;    /* >= 0 */
    double lambda_physics; /* >= 0 */
    double lambda_ic;      /* >= 0 (ignored with hard_ic) */
    int n_collocation;     /* collocation points per window, >= 1 */
    int hard_ic;           /* 0/1: output transform that satisfies the IC exactly */
    int windows;           /* time windows, 1..PINN_MAX_WINDOWS */
    int residual_scaling;  /* 0/1: physics residual scaled per component by the RMS
                              of f over the reference data instead of s_y */
    int grad_balance;      /* 0/1: in the physics phase, rescale lambda_physics so that
                              its gradient norm matches the data term's (moving average) */
    int lbfgs_history;     /* L-BFGS memory m, 1..1000 */
    uint64_t seed;         /* initialisation and collocation sampling */
    int threads;           /* windows trained side by side (pinn_hooks.parallel), or the
                              BLAS threads the caller gives a one-window run; 0: as
                              many as the caller has (pinn_train itself takes 0 as 1).
                              The model does not depend on it. */
    long progress_every;   /* progress hook every K epochs/iterations (0: phase ends only) */
    long checkpoint_every; /* checkpoint hook every K epochs/iterations (0: never,
                              except on cancellation) */
} pinn_config;

/* ---- the field table: every limit of a training config, in one place */

typedef enum {
    PINN_FIELD_INT,  /* int */
    PINN_FIELD_LONG, /* long */
    PINN_FIELD_REAL, /* double, always finite */
    PINN_FIELD_BOOL, /* int, 0 or 1 */
    PINN_FIELD_U64   /* uint64_t, at most 2^53 - 1 so that JSON keeps it exact */
} pinn_field_kind;

/* One pinn_config field as the training spec names it (network.NAME or
** training.NAME), with its bounds: a value v is valid when it lies between
** min and max, each bound included unless its *_open flag is set. An
** infinite bound means "no bound" (v must still be finite). Everything that
** checks, documents or parses a config field reads it from here:
** pinn_config_validate, server/spec.c, `pendulumd train --help-fields` and
** the unit test that holds server/openapi.json to it. */
typedef struct pinn_config_field {
    const char *section; /* "network" or "training" */
    const char *name;    /* as in pinn_config and in the spec */
    pinn_field_kind kind;
    size_t offset; /* offsetof(pinn_config, name) */
    double min, max;
    int min_open, max_open; /* 1: the bound itself is refused */
    const char *what;       /* a short description, for --help-fields */
} pinn_config_field;

#define PINN_MAX_EPOCHS  10000000L /* per phase, also the hook intervals */
#define PINN_MAX_THREADS 256

/* The table, in spec order (network.* first); *n receives its length.
** Static, read-only. */
const pinn_config_field *pinn_config_fields(size_t *n);

/* The field called name in section (NULL: any section), or NULL. */
const pinn_config_field *pinn_config_field_find(const char *section, const char *name);

/* Field f of *cfg as a double (bools and integers exactly: all are below
** 2^53), and the reverse (v must be valid for f: see
** pinn_config_field_check). */
double pinn_config_field_get(const pinn_config *cfg, const pinn_config_field *f);
void pinn_config_field_set(pinn_config *cfg, const pinn_config_field *f, double v);

/* The same on any struct whose table f belongs to (pinn_inv.h's too):
** base is the struct, f->offset a field of it. */
double pinn_field_get_at(const void *base, const pinn_config_field *f);
void pinn_field_set_at(void *base, const pinn_config_field *f, double v);

/* 1 when v is a valid value of f: finite, within the bounds, and whole for
** the integer kinds (0 or 1 for a bool); 0 otherwise. */
int pinn_config_field_ok(const pinn_config_field *f, double v);

/* The rule of f as the end of a sentence that starts with its name, e.g.
** "must be an integer from 1 to 15", "must be a finite number greater than
** 0", "must be in [0, 1)", into buf (always NUL-terminated). */
void pinn_config_field_rule(const pinn_config_field *f, char *buf, size_t size);

/* Names of the presets: "paper", "accurate"; NULL-terminated. */
extern const char *const pinn_preset_names[];

/* Fill *cfg with the named preset. Returns 0, or -1 for an unknown name
** (then *cfg is untouched). pinn_config_default is the "paper" preset. */
int pinn_config_preset(const char *name, pinn_config *cfg);
void pinn_config_default(pinn_config *cfg);

/* Check every field against the table, then the rules between fields (the
** loss weights must not all be 0). Returns NULL when *cfg is valid, else
** the field name (as in pinn_config) of the first bad one, with the
** constraint it breaks written into why[size] (if why is not NULL) as the
** end of a sentence: "must be an integer from 1 to 64". server/spec.c
** reports it. */
const char *pinn_config_validate(const pinn_config *cfg, char *why, size_t size);

/* The reference trajectory to train on (sim_result's layout). Borrowed:
** pinn_train copies what it keeps. */
typedef struct pinn_data {
    pendulum_params params;  /* the physics of the residual */
    double t0, t1;           /* span: collocation in [t0, t1], IC at t0 */
    double y0[PENDULUM_DIM]; /* initial state at t0 */
    size_t n;                /* samples, >= 2 */
    const double *t;         /* n increasing times in [t0, t1] */
    const double *y;         /* 4 columns of n: y[c * n + k] */
} pinn_data;

/* ---- for the other pinn_ files */

/* Epochs (iterations for PINN_LBFGS) that phase p runs under *cfg. */
long pinn_config_phase_epochs(const pinn_config *cfg, int p);

/* The time-feature frequencies of *cfg on the physics *p into freq
** (PINN_MAX_FREQ entries): k w_m for k = 1..time_features and both normal
** modes, a zero mode frequency (from a zero stiffness) skipped. Returns
** how many. */
int pinn_config_features(const pinn_config *cfg, const pendulum_params *p, double *freq);

/* NULL when *d can be trained on with the (valid) *cfg, else a static
** sentence saying what is wrong. */
const char *pinn_data_validate(const pinn_data *d, const pinn_config *cfg);

/* FNV-1a hashes that a checkpoint stores and a resume compares: of every
** config field that changes the computation (not the hook intervals nor
** the informational thread count), and of the reference data. */
uint64_t pinn_config_hash(const pinn_config *cfg);
uint64_t pinn_data_hash(const pinn_data *d);

#endif
