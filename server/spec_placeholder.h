/*
** spec_placeholder.h: PLACEHOLDER for the training and prediction parsers
** that are being written in server/spec.c (same names, same contract).
** Deleted as soon as spec_parse_training lands in main.
*/
#ifndef SPEC_PLACEHOLDER_H
#define SPEC_PLACEHOLDER_H

#include "pinn.h"
#include "spec.h"

#define SPEC_NAME_MAX 128
#define SPEC_ID_MAX 64

typedef struct spec_training {
    int has_simulation;
    sim_spec simulation;
    char simulation_id[SPEC_ID_MAX + 1];
    char preset[32];
    pinn_config config;
    char name[SPEC_NAME_MAX + 1];
    char request_id[SPEC_REQUEST_ID_MAX + 1];
} spec_training;

spec_status spec_parse_training(const json_t *root, const spec_limits *lim,
                                int allow_simulation_id, spec_training *out, spec_errors *err);
void spec_training_free(spec_training *t);
json_t *spec_training_to_json(const spec_training *t);

typedef struct spec_predict {
    size_t n;
    double *t;
} spec_predict;

spec_status spec_parse_predict(const json_t *root, const spec_limits *lim, spec_predict *out,
                               spec_errors *err);
void spec_predict_free(spec_predict *p);

#endif
